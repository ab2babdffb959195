#!/usr/bin/env python3
"""`ppcm experiment all` in its small configuration, as a user runs it.

Usage: check_experiments.py PPCM_BINARY README OUT_DIR

Runs `ppcm experiment all --quick --segments 10 --jobs 2 --out OUT_DIR`
(figures included) and fails (exit 1) when
  - it does not exit 0, or an experiment's summary.json says it did not run;
  - a figure an experiment promises is missing or empty, or a table file is;
  - a CSV column is not named in the README's "Experiments" section as
    `name` with its unit (the README is the columns' documentation);
  - a CSV header differs from the columns summary.json describes.
"""
import csv
import json
import os
import re
import shutil
import subprocess
import sys

ppcm, readme_file, out = sys.argv[1], sys.argv[2], sys.argv[3]
shutil.rmtree(out, ignore_errors=True)
r = subprocess.run([ppcm, "experiment", "all", "--quick", "--segments", "10", "--jobs", "2", "--out", out],
                   capture_output=True, text=True, timeout=1500)
print(r.stdout)
failures = []
if r.returncode != 0:
    failures.append(f"ppcm experiment all exited {r.returncode}: {r.stderr[-2000:]}")

readme = open(readme_file).read()
start = readme.find("\n## Experiments")
section = readme[start:readme.find("\n## ", start + 1)] if start >= 0 else ""
if not section:
    failures.append("README has no '## Experiments' section")
# Rows of the README's column tables: | `name` | unit | meaning |
documented = {m.group(1): m.group(2).strip() for m in re.finditer(r"^\| `([^`]+)` \| ([^|]*)\|", section, re.M)}

names = sorted(d for d in os.listdir(out) if os.path.isdir(os.path.join(out, d))) if os.path.isdir(out) else []
if len(names) != 7:
    failures.append(f"expected 7 experiment directories, found {names}")
for name in names:
    d = os.path.join(out, name)
    s = json.load(open(os.path.join(d, "summary.json")))
    if not s.get("ran"):
        failures.append(f"{name}: did not run: {s.get('message')}")
    for t in s.get("tables", []):
        f = os.path.join(d, t["file"])
        with open(f, newline="") as fh:
            header = next(csv.reader(fh))
        described = [c["name"] for c in t["columns"]]
        if header != described:
            failures.append(f"{name}/{t['file']}: header {header} differs from summary.json {described}")
        for c in t["columns"]:
            if c["name"] not in documented:
                failures.append(f"{name}/{t['file']}: column `{c['name']}` [{c['unit']}] is not in the README")
            elif documented[c["name"]] != c["unit"]:
                failures.append(f"{name}/{t['file']}: column `{c['name']}` has unit '{c['unit']}', "
                                f"the README says '{documented[c['name']]}'")
    pngs = [f for f in os.listdir(d) if f.endswith(".png")]
    if not pngs:
        failures.append(f"{name}: no figure")
    for f in pngs:
        if os.path.getsize(os.path.join(d, f)) < 1000:
            failures.append(f"{name}/{f}: empty figure")
for f in failures:
    print("FAIL: " + f)
print(f"experiments: {len(names)} checked, {len(failures)} failures")
sys.exit(1 if failures else 0)
