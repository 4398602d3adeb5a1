#!/usr/bin/env python3
"""Writes parameter files from a tool's --print-params output (the declarations' text).

usage: scripts/params-split.py PRINTED.ini OUT.ini HEADER_TEXT [--include FILE] SECTION...

Keeps the SECTIONs' blocks of PRINTED.ini, in order, under a header comment and optional
@include lines. Used to refresh params/*.ini after a declaration changed (scripts/params-refresh).
"""
import sys


def blocks(text):
    out, name, cur = {}, None, []
    for line in text.splitlines(keepends=True):
        if line.startswith("["):
            if name is not None:
                out[name] = "".join(cur).rstrip("\n") + "\n"
            name, cur = line.strip()[1:-1], [line]
        elif name is not None:
            cur.append(line)
    if name is not None:
        out[name] = "".join(cur).rstrip("\n") + "\n"
    return out


def main(argv):
    printed, out, header = argv[1], argv[2], argv[3]
    rest = argv[4:]
    includes = []
    while rest and rest[0] == "--include":
        includes.append(rest[1])
        rest = rest[2:]
    b = blocks(open(printed).read())
    missing = [s for s in rest if s not in b]
    if missing:
        sys.exit("params-split: %s has no section %s" % (printed, ", ".join(missing)))
    text = "".join("# " + h + "\n" for h in header.split("\n"))
    text += "".join("@include " + i + "\n" for i in includes)
    text += "\n" + "\n".join(b[s] for s in rest)
    open(out, "w").write(text)


if __name__ == "__main__":
    main(sys.argv)
