#!/bin/sh
# doc/library-api.md is what scripts/apidoc.py makes of the public headers'
# comments now, and it documents every function the headers declare.
src=${top_srcdir:?}
tmp=$(mktemp) || exit 1
trap 'rm -f "$tmp"' EXIT
fail=0
python3 "$src/scripts/apidoc.py" "$src" > "$tmp" || { echo "not ok - scripts/apidoc.py failed"; exit 1; }
if cmp -s "$tmp" "$src/doc/library-api.md"; then
	echo "ok - doc/library-api.md is up to date with include/litblit/"
else
	diff -u "$src/doc/library-api.md" "$tmp" | head -20 | sed 's/^/#   /'
	echo "not ok - doc/library-api.md is stale: run scripts/apidoc.py > doc/library-api.md"
	fail=1
fi
missing=$(grep -hoE '\blb_[a-z0-9_]+\(' "$src"/include/litblit/*.h "$src"/include/litblit/version.h.in |
	tr -d '(' | sort -u | while read -r f; do
		grep -q "\\b$f(" "$src/doc/library-api.md" || echo "$f"; done)
[ -z "$missing" ] && echo "ok - every public function has its entry" ||
	{ echo "not ok - not in doc/library-api.md: $missing"; fail=1; }
exit $fail
