#!/usr/bin/env python3
"""Fail if a public type of the library has no `# Examples` doctest.

Every top-level `pub struct`, `pub enum` and `pub trait` under src/ (the binary excepted)
must carry an `# Examples` section in its doc comment, in the style of parry and faer.
Public free functions are listed with `--functions` (the main ones have examples; small
accessors may not). Run from the repository root: `python3 scripts/check-examples.py`.
"""
import pathlib
import re
import sys

ITEM = re.compile(r"pub (struct|enum|trait|fn|const fn|unsafe fn) (\w+)")


def items():
    for path in sorted(pathlib.Path("src").rglob("*.rs")):
        if path.parts[1] == "bin":
            continue
        lines = path.read_text().splitlines()
        for i, line in enumerate(lines):
            m = ITEM.match(line)  # top level only: no indentation
            if not m:
                continue
            j, doc = i - 1, []
            while j >= 0:
                t = lines[j].lstrip()
                if t.startswith(("///", "#[")):
                    doc.append(lines[j])
                elif t.startswith(")]") or (t and not t.startswith("//") and lines[j].startswith(" ")):
                    pass  # inside an attribute that spans lines (`#[derive(\n ...\n)]`)
                else:
                    break
                j -= 1
            yield path, i + 1, m.group(1), m.group(2), any("# Examples" in d for d in doc)


def main():
    show_fns = "--functions" in sys.argv
    missing_types, missing_fns, total = [], [], 0
    for path, line, kind, name, has in items():
        total += 1
        if has:
            continue
        where = f"{path}:{line}: {kind} {name}"
        (missing_fns if "fn" in kind else missing_types).append(where)
    if show_fns:
        print("\n".join(missing_fns))
    print(f"{total} public items; {len(missing_types)} types and {len(missing_fns)} functions without # Examples")
    if missing_types:
        print("\n".join(missing_types))
        sys.exit(1)


if __name__ == "__main__":
    main()
