#!/usr/bin/env python3
"""Write liblitblit's API reference (doc/library-api.md) from the comments
of its public headers, include/litblit/*.h: each header's opening comment,
then each declaration (or group of declarations without a blank line
between them) with the comment above it.

    scripts/apidoc.py [SRCDIR] > doc/library-api.md

tests/lib/test_apidoc.sh fails while the file and the headers disagree.
"""

import os
import re
import sys

ORDER = ["litblit.h", "version.h.in", "report.h", "inputs.h", "settings.h",
         "renderer.h"]
SKIP = re.compile(r'^\s*(#\s*(ifndef|endif|include|ifdef)|#define LITBLIT(_[A-Z]+)*_H\b|'
                  r'extern "C"|}\s*$|\{\s*$)')


def comment_text(lines):
    """The text of a /* ... */ block, its markers and leading stars gone."""
    out = []
    for ln in lines:
        ln = ln.strip()
        ln = re.sub(r'^/\*+\s?', '', ln)
        ln = re.sub(r'\s*\*/$', '', ln)
        ln = re.sub(r'^\*\s?', '', ln)
        out.append(ln)
    text = "\n".join(out).strip("\n")
    # keep indented blocks (call lists) as code, join the rest into paragraphs
    paras, cur, code = [], [], []
    for ln in text.split("\n"):
        if ln.startswith("  ") and ln.strip():
            if cur:
                paras.append(" ".join(cur))
                cur = []
            code.append(ln)
            continue
        if code:
            paras.append("```\n" + "\n".join(c[2:] for c in code) + "\n```")
            code = []
        if ln.strip() == "":
            if cur:
                paras.append(" ".join(cur))
                cur = []
        else:
            cur.append(ln.strip())
    if code:
        paras.append("```\n" + "\n".join(c[2:] for c in code) + "\n```")
    if cur:
        paras.append(" ".join(cur))
    return "\n\n".join(paras)


def entries(path):
    """(opening comment, [(declaration, comment)]) of one header."""
    lines = open(path, encoding="utf-8").read().split("\n")
    i, head, items, pending = 0, None, [], None
    while i < len(lines):
        ln = lines[i]
        if ln.strip().startswith("/*"):
            block = [ln]
            while "*/" not in lines[i]:
                i += 1
                block.append(lines[i])
            i += 1
            text = comment_text(block)
            if head is None:
                head = text
            else:
                pending = text
            continue
        if ln.strip() == "" or SKIP.match(ln):
            if ln.strip() == "":
                pass
            i += 1
            continue
        # a declaration: to the blank line that ends its group
        decl = []
        while i < len(lines) and lines[i].strip() != "" and \
                not lines[i].strip().startswith("/*") and \
                not lines[i].startswith("#ifdef") and \
                not lines[i].startswith("#endif"):
            decl.append(lines[i].rstrip())
            i += 1
        items.append(("\n".join(decl), pending or ""))
        pending = None
    return head or "", items


def release(src):
    """AC_INIT's version, for version.h.in's placeholders."""
    text = open(os.path.join(src, "configure.ac"), encoding="utf-8").read()
    v = re.search(r"AC_INIT\(\[litblit\], \[([0-9.]+)\]", text).group(1)
    major, minor, patch = (int(x) for x in v.split("."))
    return v, str(major * 10000 + minor * 100 + patch)


def main():
    src = sys.argv[1] if len(sys.argv) > 1 else \
        os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    version, number = release(src)
    inc = os.path.join(src, "include", "litblit")
    out = ["# liblitblit API reference", "",
           "Written by `scripts/apidoc.py` from the comments of the public",
           "headers, `include/litblit/*.h`; edit those, not this file. How to",
           "build and link a program: [library.md](library.md).", ""]
    for name in ORDER:
        head, items = entries(os.path.join(inc, name))
        shown = name[:-3] if name.endswith(".in") else name
        out += ["## `<litblit/%s>`" % shown, "", head, ""]
        for decl, text in items:
            decl = decl.replace("@PACKAGE_VERSION@", version)
            decl = decl.replace("@LB_VERSION_NUMBER@", number)
            out += ["```c", decl, "```", ""]
            if text:
                out += [text, ""]
    sys.stdout.write("\n".join(out).rstrip("\n") + "\n")


if __name__ == "__main__":
    main()
