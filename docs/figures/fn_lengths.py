#!/usr/bin/env python3
"""The longest functions and files of the crates' `src/` trees (docs/architecture.md, "Sizes").

    python3 docs/figures/fn_lengths.py [N]      # from the repository root; N rows (default 10)

A function's length is counted from its `fn` line to the closing brace at the `fn` line's
indentation (rustfmt's layout), doc comments excluded; a file's is its line count.
"""
import glob
import re
import sys

FN = re.compile(r'^(\s*)(pub(\([^)]*\))?\s+)?(const\s+)?(async\s+)?(unsafe\s+)?fn\s+(\w+)')


def functions(path):
    """(lines, path, first line, name) of every function with a body in `path`."""
    lines = open(path, encoding="utf-8").read().split("\n")
    out, i = [], 0
    while i < len(lines):
        m = FN.match(lines[i])
        if m:
            indent = len(m.group(1))
            j = i
            while j < len(lines) and not lines[j].rstrip().endswith(("{", ";")):
                j += 1
            if j < len(lines) and lines[j].rstrip().endswith("{"):
                k = j + 1
                while k < len(lines) and not (
                    lines[k].startswith(" " * indent + "}")
                    and len(lines[k]) - len(lines[k].lstrip()) == indent
                ):
                    k += 1
                out.append((k - i + 1, path, i + 1, m.group(7)))
        i += 1
    return out


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 10
    files = sorted(glob.glob("crates/**/src/**/*.rs", recursive=True))
    fns = sorted(f for p in files for f in functions(p))
    print("longest functions (lines, file:line, name):")
    for length, p, line, name in fns[-n:][::-1]:
        print(f"  {length:4d}  {p}:{line}  {name}")
    sizes = sorted((sum(1 for _ in open(p, encoding="utf-8")), p) for p in files)
    print("largest files (lines):")
    for length, p in sizes[-n:][::-1]:
        print(f"  {length:4d}  {p}")


if __name__ == "__main__":
    main()
