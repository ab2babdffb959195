#!/usr/bin/env python3
"""The README's column tables of the experiments, from their summary.json.

Usage: experiment_columns.py RESULTS_DIR
Prints per experiment a Markdown table | column | unit | meaning | of every
column of its CSV tables, each once (the form tests/check_experiments.py
reads back from the README); where tables give one column different
meanings, each is prefixed by its table.
"""
import json
import os
import sys

root = sys.argv[1]
order = ["redundancy", "load-deflection", "variable-stiffness", "reconfiguration", "workspace", "convergence", "solvers"]
for name in order:
    f = os.path.join(root, name, "summary.json")
    if not os.path.exists(f):
        continue
    s = json.load(open(f))
    columns = {}  # name -> (unit, {meaning: [tables]})
    for t in s["tables"]:
        for c in t["columns"]:
            unit, meanings = columns.setdefault(c["name"], (c["unit"], {}))
            if unit != c["unit"]:
                sys.exit(f"{name}: column {c['name']} has units {unit} and {c['unit']}")
            meanings.setdefault(c["meaning"], []).append(t["file"])
    files = ", ".join(f"`{t['file']}`" for t in s["tables"])
    print(f"<details><summary><code>{name}</code>: columns of {files}</summary>\n")
    print("| column | unit | meaning |")
    print("| --- | --- | --- |")
    for col, (unit, meanings) in columns.items():
        text = next(iter(meanings)) if len(meanings) == 1 else "; ".join(
            f"{', '.join(ts)}: {m}" for m, ts in meanings.items())
        print(f"| `{col}` | {unit} | {text.replace('|', '&#124;')} |")
    print("\n</details>\n")
