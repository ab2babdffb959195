#!/usr/bin/env python3
"""docs/cli.md against `ppcm --help` and `ppcm SUBCOMMAND --help`.

Usage: check_cli_doc.py PPCM_BINARY CLI_MD

For the top level and every subcommand that `ppcm --help` lists, the doc
must have a section headed "## `ppcm NAME`" (the top level: "## `ppcm`")
with an options table: a Markdown table whose header's first cell is
"option". Each row's first cell holds one or more code spans such as
`--inputs Q1,PSI1,Q2,PSI2,Q3,PSI3` or `-h`, `--help`; the second cell is
the default. The check fails (exit 1) when
  - a subcommand of the tool has no section, or a section names a
    subcommand that the tool does not have;
  - an option or positional that --help lists is missing from the table of
    that command's section, or the table documents one that --help does not
    list;
  - the value name differs (`--solver NAME` in the doc, `--solver NAME` in
    --help; a flag has none);
  - the default that --help shows (`=newton`) is not in the default cell, or
    a REQUIRED option's default cell does not say "required".

A section may carry the marker <!-- cli-doc-check: pending --> (the
subcommand is being added): it is accepted while the tool does not have
the subcommand, and fails once it has it, until the marker is removed and
the section documents the subcommand.
"""
import re
import subprocess
import sys

PENDING = "<!-- cli-doc-check: pending -->"

ppcm, doc_file = sys.argv[1], sys.argv[2]
failures = []


def fail(message):
    failures.append(message)
    print("FAIL: " + message)


def help_text(args):
    r = subprocess.run([ppcm] + args + ["--help"], capture_output=True, text=True, timeout=60)
    if r.returncode != 0:
        raise SystemExit("ppcm %s --help exited %d: %s" % (" ".join(args), r.returncode, r.stderr))
    return r.stdout


def help_sections(text):
    """{'Options': [lines], 'Subcommands': [...], 'Positionals': [...]} of a CLI11 help."""
    sections, current = {}, None
    for line in text.splitlines():
        m = re.match(r"^([A-Z][A-Za-z ]*):$", line)
        if m:
            current = m.group(1)
            sections[current] = []
        elif not line.strip():
            current = None
        elif current:
            sections[current].append(line)
    return sections


def help_entries(lines, positional=False):
    """{name: (value_name, default, required)} from the option lines of a CLI11 help.

    The first column ends at the first run of two spaces (or the line's end when
    the name is too long for the column and the description follows below)."""
    entries = {}
    for line in lines:
        if not line.startswith("  ") or line.startswith("   "):
            continue  # a continued description
        column = re.split(r"\s{2,}", line.strip())[0]
        words = column.split()
        names = words[0].split(",")
        rest = words[1:]
        required = "REQUIRED" in rest
        rest = [w for w in rest if w != "REQUIRED"]
        value, default = "", None
        if rest:
            value = rest[0]
            if "=" in value:
                value, default = value.split("=", 1)
        for name in names:
            if positional or name.startswith("-"):
                entries[name] = (value, default, required)
    return entries


def tool_entries(args):
    s = help_sections(help_text(args))
    entries = help_entries(s.get("Options", []))
    entries.update(help_entries(s.get("Positionals", []), positional=True))
    return entries


def doc_sections(text):
    """{command ('' for the top level): section text} of the doc."""
    sections = {}
    parts = re.split(r"^## ", text, flags=re.M)
    for part in parts[1:]:
        heading = part.splitlines()[0]
        m = re.match(r"^`ppcm(?: ([a-z][a-z-]*))?`", heading)
        if m:
            name = m.group(1) or ""
            if name in sections:
                fail("docs/cli.md has two sections for 'ppcm %s'" % name)
            sections[name] = part
    return sections


def cells(row):
    return [c.strip() for c in row.strip().strip("|").split("|")]


def doc_entries(section, command):
    """{name: (value_name, default_cell)} from the options table of a section."""
    entries, in_table, tables = {}, False, 0
    for line in section.splitlines():
        if not line.startswith("|"):
            in_table = False
            continue
        c = cells(line)
        if not in_table:
            if c and c[0].lower() == "option":
                in_table, tables = True, tables + 1
            continue
        if set(c[0]) <= set("-: "):
            continue  # the |---| row
        spans = re.findall(r"`([^`]+)`", c[0])
        if not spans:
            fail("%s: the options row '%s' has no `option` in its first cell" % (command, line.strip()))
        for span in spans:
            words = span.split()
            name = words[0]
            value = words[1] if len(words) > 1 else ""
            if name in entries:
                fail("%s: %s is documented twice" % (command, name))
            entries[name] = (value, c[1] if len(c) > 1 else "")
    if tables != 1:
        fail("%s: its section has %d options tables (a table whose header starts with | option |), "
             "not 1" % (command, tables))
    return entries


with open(doc_file) as f:
    doc = doc_sections(f.read())

top = help_sections(help_text([]))
commands = [""] + [re.split(r"\s{2,}", line.strip())[0] for line in top.get("Subcommands", [])]
if len(commands) < 2:
    fail("ppcm --help lists no subcommands")

for name in sorted(set(doc) - set(commands)):
    if PENDING in doc[name]:
        print("pending: ppcm %s is not in this build yet; its section is marked pending" % name)
    else:
        fail("docs/cli.md documents 'ppcm %s', which ppcm --help does not list" % name)

checked = 0
for command in commands:
    label = ("ppcm " + command).strip()
    if command not in doc:
        fail("%s is in the tool but has no section '## `%s`' in docs/cli.md" % (label, label))
        continue
    if PENDING in doc[command]:
        fail("%s is in the tool now: document it and remove the pending marker from its section" % label)
        continue
    tool = tool_entries([command] if command else [])
    documented = doc_entries(doc[command], label)
    for name in sorted(set(tool) - set(documented)):
        fail("%s --help lists %s, which its section of docs/cli.md does not document" % (label, name))
    for name in sorted(set(documented) - set(tool)):
        fail("docs/cli.md documents %s for %s, which its --help does not list" % (name, label))
    for name in sorted(set(tool) & set(documented)):
        value, default, required = tool[name]
        doc_value, doc_default = documented[name]
        if value != doc_value:
            fail("%s %s: --help names its value '%s', docs/cli.md '%s'" % (label, name, value, doc_value))
        if default is not None and default not in doc_default:
            fail("%s %s: --help shows the default '%s', docs/cli.md's default cell is '%s'" % (
                label, name, default, doc_default))
        if required and "required" not in doc_default.lower():
            fail("%s %s is required; docs/cli.md's default cell should say so (it is '%s')" % (
                label, name, doc_default))
        checked += 1

print("cli doc: %d commands, %d options checked against --help" % (len(commands), checked))
if failures:
    print("%d failure(s)" % len(failures))
    sys.exit(1)
print("cli doc: OK")
