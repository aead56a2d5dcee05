#!/usr/bin/env python3
"""Config keys and the fields they set share their names.

Every `ConfigSchema::add("group.key", &object.field, ...)` in the C++ sources
must bind a field named after its key: the key's last part ("key"), or the
key's parts from some point on joined by '_' ("group_key"), so that a reader
finds the field of a key, and the key of a field, at first guess. Run by the
suite (test option_names); it names every key whose field is named otherwise.
"""
import pathlib
import re
import sys

root = pathlib.Path(__file__).resolve().parents[2]
pattern = re.compile(r'\.add\(\s*"([\w.]+)",\s*&([\w.()>-]+)')
checked, bad = 0, []
for path in sorted(p for d in ("libs", "services", "common") for ext in ("cpp", "h") for p in root.glob(f"{d}/**/*.{ext}")):
    text = path.read_text()
    for m in pattern.finditer(text):
        key, field = m.groups()
        parts = key.split(".")
        name = re.split(r"\.|->", field)[-1].replace("()", "")
        checked += 1
        if name != parts[-1] and not any(name == "_".join(parts[i:]) for i in range(len(parts))):
            line = text.count("\n", 0, m.start()) + 1
            bad.append(f"{path.relative_to(root)}:{line}: key {key} sets field {field}")
if checked < 200:
    sys.exit(f"option_names: only {checked} option declarations found; is the pattern still right?")
if bad:
    print(f"option_names: {len(bad)} of {checked} keys set a field of another name:", *bad, sep="\n  ")
    sys.exit(1)
print(f"option_names: {checked} keys, each setting the field of its name")
