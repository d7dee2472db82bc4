#!/bin/sh
# Write src/lib/litblit.map, liblitblit's version script, from a build
# tree: the node LITBLIT_0 holds the functions include/litblit/*.h
# declare; LITBLIT_PRIVATE the symbols of the core and io layers that
# litblit (src/cli) and litblitd (src/server) call, so that the two
# programs link the shared library rather than a copy of the layers;
# every other symbol is local. Run it after a change to the headers or to
# what the programs call (a link error "undefined reference to lb_..."
# in litblit or litblitd says so); tests/lib/test_symbols.sh fails while
# the map and the build disagree.
#
#   scripts/litblit-map.sh BUILD_DIR > src/lib/litblit.map
set -eu
build=${1:?usage: litblit-map.sh BUILD_DIR}
src=$(cd "$(dirname "$0")/.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# the public API: every function the installed headers declare
grep -hoE '\blb_[a-z0-9_]+\(' "$src"/include/litblit/*.h \
    "$src"/include/litblit/version.h.in | tr -d '(' | sort -u > "$tmp/public"
# what the layers define, and what the programs' own code needs
nm -g --defined-only "$build"/.libs/libcore.a "$build"/.libs/libio.a |
    awk 'NF == 3 && $2 ~ /[TDRB]/ { print $3 }' | sort -u > "$tmp/layers"
nm -u "$build"/src/cli/*.o "$build"/src/server/*.o "$build"/.libs/libserver.a \
    "$build"/.libs/libapi.a "$build"/.libs/libhttp.a \
    "$build"/.libs/libsched.a "$build"/.libs/libstore.a \
    "$build"/.libs/libsrvbase.a 2>/dev/null |
    awk '{ print $NF }' | grep '^lb' | sort -u > "$tmp/used"
comm -12 "$tmp/layers" "$tmp/used" | comm -23 - "$tmp/public" > "$tmp/private"

echo "/* liblitblit's exports: written by scripts/litblit-map.sh, checked by"
echo " * tests/lib/test_symbols.sh. LITBLIT_0 is the public API"
echo " * (include/litblit/); LITBLIT_PRIVATE is for litblit and litblitd only"
echo " * and changes with every release. */"
echo "LITBLIT_0 {"
echo "	global:"
sed 's/^/		/; s/$/;/' "$tmp/public"
echo "	local:"
echo "		*;"
echo "};"
echo
echo "LITBLIT_PRIVATE {"
echo "	global:"
sed 's/^/		/; s/$/;/' "$tmp/private"
echo "};"
