#!/usr/bin/env python3
"""Copy the Python client (clients/python/litblit_client/client.py) into the
Blender add-on (etc/blender/litblit_blender.py), between its marker lines,
as the string the add-on runs when litblit_client is not installed.

    scripts/vendor_client.py           write the copy
    scripts/vendor_client.py --check   exit 1 when the copy differs

Paths are from the source tree's top (this script's parent folder), or
--top DIR. Edit client.py, never the copy: run this script afterwards
(tests/blender/test_vendored.py fails while they differ).
"""

import argparse
import os
import sys

BEGIN = "# >>> vendored litblit_client: scripts/vendor_client.py writes this"
END = "# <<< vendored litblit_client"
CLIENT = os.path.join("clients", "python", "litblit_client", "client.py")
ADDON = os.path.join("etc", "blender", "litblit_blender.py")


def block(source):
    """The lines between the markers: the client's source as a raw
    string."""
    if "'''" in source or source.endswith("\\"):
        raise SystemExit("vendor_client: %s holds ''' or ends in a "
                         "backslash: it cannot be a raw string" % CLIENT)
    return ("# (a copy of %s, run by _load_client() when the package is not\n"
            "# installed; edit that file, then run the script)\n"
            "_VENDORED_CLIENT = r'''%s'''\n" % (CLIENT, source))


def split(addon):
    """(before, between, after) the marker lines of the add-on's text."""
    b = addon.find(BEGIN + "\n")
    e = addon.find(END + "\n")
    if b < 0 or e < b or addon.count(BEGIN) != 1 or addon.count(END) != 1:
        raise SystemExit("vendor_client: %s needs one line %r and after it "
                         "one line %r" % (ADDON, BEGIN, END))
    b += len(BEGIN) + 1
    return addon[:b], addon[b:e], addon[e:]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true",
                    help="only check that the copy is the client's")
    ap.add_argument("--top", default=os.path.join(
        os.path.dirname(os.path.abspath(__file__)), ".."),
        help="the source tree's top")
    a = ap.parse_args(argv)
    with open(os.path.join(a.top, CLIENT), encoding="utf-8") as f:
        want = block(f.read())
    path = os.path.join(a.top, ADDON)
    with open(path, encoding="utf-8") as f:
        before, have, after = split(f.read())
    if have == want:
        return 0
    if a.check:
        hl, wl = have.splitlines(), want.splitlines()
        first = next((i for i, (x, y) in enumerate(zip(hl, wl)) if x != y),
                     min(len(hl), len(wl)))
        print("%s: the vendored litblit_client differs from %s (first at "
              "line %d of the copy: %r, the client's %r): run "
              "scripts/vendor_client.py" % (
                  ADDON, CLIENT, first + 1,
                  hl[first] if first < len(hl) else None,
                  wl[first] if first < len(wl) else None), file=sys.stderr)
        return 1
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(before + want + after)
    os.replace(tmp, path)
    print("wrote the vendored litblit_client into %s" % ADDON)
    return 0


if __name__ == "__main__":
    sys.exit(main())
