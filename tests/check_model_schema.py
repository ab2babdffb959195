#!/usr/bin/env python3
"""docs/model.schema.json against the model parser and writer (core/src/model_json.cpp).

Usage: check_model_schema.py PPCM_BINARY SCHEMA_FILE

Checks, each of which fails the test (exit 1) when the two drift apart:
  1. `ppcm model` (links as one object) and `ppcm model --model F` of a model
     with three different strips (links as a list) are valid by the schema.
  2. The schema's properties, followed recursively through $ref, oneOf,
     allOf and items, are exactly the key paths that ppcm writes.
  3. Mutated models (every key deleted, an unknown key at every level, every
     value replaced by values of other types and edge values, hand-written
     cases): the schema accepts exactly those the parser accepts, with
     `ppcm model --model F` as the parser (exit 0 accepts, exit 2 refuses).
     The rules JSON Schema cannot state (limits min < max, strip stiffness
     and rail direction norm within double range) are recognised by
     inexpressible_violation() and listed as KNOWN_GAPS: the parser must
     refuse those and the schema accept them, so that a change on either
     side is noticed too.
"""
import atexit
import concurrent.futures
import copy
import json
import os
import shutil
import subprocess
import sys
import tempfile

try:
    import jsonschema
except ImportError:
    print("FAIL: the python3 module jsonschema is missing (Debian: python3-jsonschema, "
          "in scripts/install-deps.sh)")
    sys.exit(1)

ppcm, schema_file = sys.argv[1], sys.argv[2]
with open(schema_file) as f:
    schema = json.load(f)
jsonschema.Draft202012Validator.check_schema(schema)
validator = jsonschema.Draft202012Validator(schema)
failures = []
tmp = tempfile.mkdtemp(prefix="ppcm_schema_")
atexit.register(shutil.rmtree, tmp, True)


def fail(message):
    failures.append(message)
    print("FAIL: " + message)


def run_ppcm(args):
    return subprocess.run([ppcm] + args, capture_output=True, text=True, timeout=60)


def parser_verdict(doc, text=None, name="model"):
    """True when ppcm reads the model, False when it refuses it (exit 2)."""
    fd, path = tempfile.mkstemp(suffix=".json", dir=tmp)
    with os.fdopen(fd, "w") as f:
        f.write(text if text is not None else json.dumps(doc))
    r = run_ppcm(["model", "--model", path])
    if r.returncode not in (0, 2):
        raise SystemExit("ppcm model --model exited %d: %s" % (r.returncode, r.stderr))
    os.remove(path)
    return r.returncode == 0, r.stderr.strip()


def schema_verdict(doc):
    return validator.is_valid(doc)


# --- 1. what ppcm writes is valid ------------------------------------------
r = run_ppcm(["model"])
if r.returncode != 0:
    raise SystemExit("ppcm model exited %d: %s" % (r.returncode, r.stderr))
default = json.loads(r.stdout)
if not isinstance(default.get("links"), dict):
    fail("ppcm model was expected to write links as one object")

different = copy.deepcopy(default)
strip = default["links"]
different["links"] = [dict(strip), dict(strip, length=0.3), dict(strip, thickness=0.0004)]
path = os.path.join(tmp, "three.json")
with open(path, "w") as f:
    json.dump(different, f)
r = run_ppcm(["model", "--model", path])
if r.returncode != 0:
    raise SystemExit("ppcm model --model (three strips) exited %d: %s" % (r.returncode, r.stderr))
written_three = json.loads(r.stdout)
if not isinstance(written_three.get("links"), list):
    fail("ppcm model --model with three different strips was expected to write links as a list")

for name, doc in [("ppcm model", default), ("ppcm model --model three-strips", written_three)]:
    for e in validator.iter_errors(doc):
        fail("%s output is invalid by the schema at %s: %s" % (name, "/".join(map(str, e.path)), e.message))
r = run_ppcm(["model", "--axial-compliance", "--segments", "7"])
if not schema_verdict(json.loads(r.stdout)):
    fail("ppcm model --axial-compliance --segments 7 output is invalid by the schema")


# --- 2. the schema's properties are exactly the keys written --------------
def resolve(node):
    while isinstance(node, dict) and "$ref" in node:
        ref = node["$ref"]
        assert ref.startswith("#/"), ref
        target = schema
        for part in ref[2:].split("/"):
            target = target[part]
        merged = dict(target)
        merged.update({k: v for k, v in node.items() if k != "$ref"})
        node = merged
    return node


def schema_paths(node, prefix, out):
    node = resolve(node)
    if not isinstance(node, dict):
        return
    for key in ("oneOf", "anyOf", "allOf"):
        for branch in node.get(key, []):
            schema_paths(branch, prefix, out)
    for name, sub in node.get("properties", {}).items():
        p = prefix + ("." if prefix else "") + name
        out.add(p)
        schema_paths(sub, p, out)
    items = node.get("items")
    if isinstance(items, dict):
        schema_paths(items, prefix + "[]", out)
    for sub in node.get("prefixItems", []):
        schema_paths(sub, prefix + "[]", out)


def written_paths(doc, prefix, out):
    if isinstance(doc, dict):
        for name, sub in doc.items():
            p = prefix + ("." if prefix else "") + name
            out.add(p)
            written_paths(sub, p, out)
    elif isinstance(doc, list):
        for sub in doc:
            written_paths(sub, prefix + "[]", out)


in_schema, written = set(), set()
schema_paths(schema, "", in_schema)
written_paths(default, "", written)
written_paths(written_three, "", written)
for p in sorted(in_schema - written):
    fail("the schema has the property '%s', which ppcm does not write" % p)
for p in sorted(written - in_schema):
    fail("ppcm writes the key '%s', which the schema does not have" % p)


# --- 3. the schema refuses what the parser refuses ------------------------
def leaves_and_nodes(doc, path=()):
    """Every (path, value) below the root: objects, arrays and leaves."""
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield path + (k,), v
            yield from leaves_and_nodes(v, path + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield path + (i,), v
            yield from leaves_and_nodes(v, path + (i,))


def with_value(doc, path, value):
    d = copy.deepcopy(doc)
    node = d
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value
    return d


def without(doc, path):
    d = copy.deepcopy(doc)
    node = d
    for p in path[:-1]:
        node = node[p]
    del node[path[-1]]
    return d


def show(path):
    return "".join("[%d]" % p if isinstance(p, int) else "." + p for p in path).lstrip(".") or "(root)"


cases = []  # (description, document or None, text or None)


def mutations(base, base_name, under=()):
    """Every node below `under` deleted, and replaced by values of other types and edge values."""
    out = [(base_name + ": as written", base, None)]
    for path, value in leaves_and_nodes(base):
        if path[:len(under)] != under:
            continue
        where = "%s: %s" % (base_name, show(path))
        out.append((where + " deleted", without(base, path), None))
        if isinstance(value, dict):
            others = [None, "x", [], dict(value, extra=1)]
        elif isinstance(value, list):
            others = [None, "x", {}, [], value[:-1], value + [value[-1]]]
        elif isinstance(value, bool):
            others = [None, "x", 0, not value]
        else:
            others = [None, "x", True, [], 0, -1, 2.5, 1e308]
        for r in others:
            out.append((where + " = " + json.dumps(r), with_value(base, path, r), None))
    return out


cases += mutations(default, "default")
cases += mutations(written_three, "three strips", under=("links",))
cases.append(("an unknown key at the root", dict(default, extra=1), None))

# Hand-written cases a user might write.
cases += [
    ("links as a list of 2", with_value(default, ("links",), [strip, strip]), None),
    ("links as a list of 4", with_value(default, ("links",), [strip] * 4), None),
    ("rails: 2 entries", with_value(default, ("rails",), default["rails"][:2]), None),
    ("rail direction [0, 0]", with_value(default, ("rails", 1, "direction"), [0, 0]), None),
    ("rail direction [0.0, -0.0]", None,
     json.dumps(default).replace('"direction": [1.0, 0.0]', '"direction": [0.0, -0.0]', 1)),
    ("rail direction [0, 3] (scaled when read)", with_value(default, ("rails", 0, "direction"), [0, 3]), None),
    ("segments 0", with_value(default, ("discretization", "segments"), 0), None),
    ("segments 1", with_value(default, ("discretization", "segments"), 1), None),
    ("segments 5000", with_value(default, ("discretization", "segments"), 5000), None),
    ("segments \"20\"", with_value(default, ("discretization", "segments"), "20"), None),
    ("segments 1e12", with_value(default, ("discretization", "segments"), 1e12), None),
    ("axial_compliance missing", without(default, ("discretization", "axial_compliance")), None),
    ("axial_compliance \"yes\"", with_value(default, ("discretization", "axial_compliance"), "yes"), None),
    ("axial_compliance 1", with_value(default, ("discretization", "axial_compliance"), 1), None),
    ("youngs_modulus 0", with_value(default, ("links", "youngs_modulus"), 0), None),
    ("negative width", with_value(default, ("links", "width"), -0.01), None),
    ("wheel_radius 0", with_value(default, ("drive", "wheel_radius"), 0), None),
    ("clamp_angles of 2", with_value(default, ("platform", "clamp_angles"), [0, 0]), None),
    ("attachment of 3 numbers", with_value(default, ("platform", "attachments", 0), [0, 0, 0]), None),
    ("a model that is a list", [default], None),
    ("a model that is a number", 3, None),
]

# What JSON Schema cannot say: the parser refuses these, the schema accepts them.
KNOWN_GAPS = [
    ("prismatic limits with min > max", with_value(default, ("limits", "prismatic"), [0.2, -0.2])),
    ("revolute limits with min = max", with_value(default, ("limits", "revolute"), [1, 1])),
    ("thickness 1e200: EI overflows", with_value(default, ("links", "thickness"), 1e200)),
    ("youngs_modulus 1e-320: EI vanishes", with_value(default, ("links", "youngs_modulus"), 1e-320)),
]


def inexpressible_violation(doc):
    """Which rule outside JSON Schema an otherwise valid model breaks, if any."""
    for key in ("prismatic", "revolute"):
        lo, hi = doc["limits"][key]
        if not lo < hi:
            return "limits.%s min < max" % key
    strips = doc["links"] if isinstance(doc["links"], list) else [doc["links"]]
    for s in strips:
        if not all(s[k] > 0 for k in ("length", "width", "thickness", "youngs_modulus")):
            continue  # > 0 is the schema's to check
        finest = s["length"] / 5000
        try:
            ei = s["youngs_modulus"] * s["width"] * s["thickness"] ** 3 / 12
            ea = s["youngs_modulus"] * s["width"] * s["thickness"]
            per_length = (ei / finest, ea / finest)
        except (OverflowError, ZeroDivisionError):
            return "strip stiffness overflow"
        if not (ei > 0 and ea > 0 and all(abs(v) < float("inf") for v in per_length)):
            return "strip stiffness overflow or underflow"
    return None


# One document once; the parser runs in a few processes at a time.
unique, seen = [], set()
for description, doc, text in cases:
    if text is not None:
        doc = json.loads(text)
    key = text if text is not None else json.dumps(doc, sort_keys=True)
    if key not in seen:
        seen.add(key)
        unique.append((description, doc, text))
with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
    verdicts = list(pool.map(lambda c: parser_verdict(c[1], c[2], c[0]), unique))

checked = refused = gaps = 0
for (description, doc, text), (by_parser, message) in zip(unique, verdicts):
    by_schema = schema_verdict(doc)
    checked += 1
    refused += not by_parser
    if by_schema and not by_parser and inexpressible_violation(doc):
        gaps += 1  # a rule the schema only describes
        continue
    if by_parser != by_schema:
        fail("%s: the parser %s it (%s), the schema %s it" % (
            description, "accepts" if by_parser else "refuses", message or "exit 0",
            "accepts" if by_schema else "refuses"))

for description, doc in KNOWN_GAPS:
    by_parser, message = parser_verdict(doc, None, description)
    if by_parser:
        fail("known gap '%s': the parser now accepts it; remove it from KNOWN_GAPS" % description)
    if not schema_verdict(doc):
        fail("known gap '%s': the schema now refuses it; remove it from KNOWN_GAPS" % description)
    if not inexpressible_violation(doc):
        fail("known gap '%s' is not recognised by inexpressible_violation()" % description)

print("model schema: %d models compared with the parser (%d refused by it, %d of them for a rule the "
      "schema only describes), %d schema paths" % (checked, refused, gaps, len(in_schema)))
if failures:
    print("%d failure(s)" % len(failures))
    sys.exit(1)
print("model schema: OK")
