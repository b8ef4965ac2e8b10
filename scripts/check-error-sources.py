#!/usr/bin/env python3
"""Fail if a thiserror variant prints its own source in its message.

An error that returns a cause from `source()` (a field marked `#[source]` or `#[from]`, or one
named `source`) must not also format it in `#[error(...)]`: every chain printer (anyhow's
`{:#}`, `ros::error_chain`) appends the sources, so the cause would be printed twice.
Run from the repository root: `python3 scripts/check-error-sources.py`.
"""
import pathlib
import re
import sys

bad = []
for path in sorted(pathlib.Path("src").rglob("*.rs")):
    lines = path.read_text().splitlines()
    i = 0
    while i < len(lines):
        m = re.match(r'\s*#\[error\((.*)\)\]\s*$', lines[i])
        if not m or m.group(1).startswith("transparent"):
            i += 1
            continue
        fmt = m.group(1)
        # the variant: from the attribute to its closing `}`/`)` at the same indent
        j = i + 1
        while j < len(lines) and lines[j].strip().startswith(("///", "#[")) and "#[error" not in lines[j]:
            j += 1
        head = lines[j] if j < len(lines) else ""
        body = [head]
        if head.rstrip().endswith("{"):
            k = j + 1
            while k < len(lines) and not re.match(r"\s*\},?\s*$", lines[k]):
                body.append(lines[k])
                k += 1
        text = "\n".join(body)
        sources = set()
        if "(" in head and not head.rstrip().endswith("{"):
            # tuple variant: positional fields
            inner = head[head.index("(") + 1 : head.rindex(")")] if ")" in head else ""
            for n, field in enumerate(re.split(r",\s*(?![^<]*>)", inner)):
                if "#[from]" in field or "#[source]" in field:
                    sources.add(str(n))
        else:
            prev = ""
            for line in body[1:]:
                s = line.strip()
                fm = re.match(r"(?:pub\s+)?(\w+)\s*:", s)
                if fm and not s.startswith("///"):
                    name = fm.group(1)
                    if name == "source" or "#[source]" in prev or "#[from]" in prev or "#[source]" in s or "#[from]" in s:
                        sources.add(name)
                if s.startswith("#["):
                    prev = s
                elif not s.startswith("///"):
                    prev = ""
        for name in sources:
            if re.search(r"\{\.?" + re.escape(name) + r"(:[^}]*)?\}", fmt) or re.search(r"\." + re.escape(name) + r"\b", fmt):
                bad.append(f"{path}:{i + 1}: the message formats `{name}`, which is also its source()")
        i = j + 1
if bad:
    print("\n".join(bad))
    print(f"{len(bad)} error variants print their source twice in a chain (see the docstring)", file=sys.stderr)
    sys.exit(1)
