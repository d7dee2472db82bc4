#!/bin/sh
# liblitblit's exports, as the dynamic linker sees them (objdump -T):
#   - the soname is liblitblit.so.0;
#   - every exported symbol is versioned LITBLIT_0 or LITBLIT_PRIVATE
#     (src/lib/litblit.map), and starts with lb;
#   - LITBLIT_0 is exactly the functions include/litblit/*.h declare;
#   - LITBLIT_PRIVATE is exactly what litblit and litblitd import from
#     it: no internal symbol is exported that nothing uses;
#   - litblit and litblitd need liblitblit.so.0 and hold no copy of the
#     renderer (no core or io function defined in them).
# Fails naming each unexpected or missing symbol.
build=$(cd "$(dirname "${LITBLIT:?}")" && pwd)
src=${top_srcdir:?}
so=$build/.libs/liblitblit.so.0
command -v objdump >/dev/null 2>&1 || { echo "SKIP: no objdump (install binutils)"; exit 77; }
[ -f "$so" ] || { echo "not ok - $so: not built (configure --disable-shared?)"; exit 1; }
tmp=$(mktemp -d) || exit 1
trap 'rm -rf "$tmp"' EXIT
fail=0
ok() { echo "ok - $*"; }
bad() { echo "not ok - $*"; fail=1; }

# objdump -T: ADDR FLAGS SECTION SIZE VERSION NAME (VERSION in
# parentheses when the symbol is hidden behind a default version)
exports() {	# exports FILE: "VERSION NAME" of the defined symbols
	objdump -T "$1" | awk '$NF != "" && NF >= 6 && $0 !~ /\*UND\*/ &&
		$(NF-1) ~ /^\(?LITBLIT|^\(?[A-Z]/ { v = $(NF-1); gsub(/[()]/, "", v);
		if ($NF != v) print v, $NF }' | sort -u
}
imports() {	# imports FILE: "VERSION NAME" of what it takes from liblitblit
	objdump -T "$1" | awk '/\*UND\*/ && $(NF-1) ~ /LITBLIT/ {
		v = $(NF-1); gsub(/[()]/, "", v); print v, $NF }' | sort -u
}

soname=$(objdump -p "$so" | awk '$1 == "SONAME" { print $2 }')
[ "$soname" = liblitblit.so.0 ] && ok "soname $soname" || bad "soname '$soname', not liblitblit.so.0"

exports "$so" > "$tmp/exports"
awk '$1 != "LITBLIT_0" && $1 != "LITBLIT_PRIVATE"' "$tmp/exports" > "$tmp/stray"
if [ -s "$tmp/stray" ]; then
	bad "exports outside the two version nodes: $(tr '\n' ' ' < "$tmp/stray")"
else
	ok "every export is in LITBLIT_0 or LITBLIT_PRIVATE ($(wc -l < "$tmp/exports") symbols)"
fi
awk '$2 !~ /^lb/' "$tmp/exports" > "$tmp/prefix"
[ -s "$tmp/prefix" ] && bad "exports without the lb prefix: $(tr '\n' ' ' < "$tmp/prefix")" ||
	ok "every export starts with lb"

# the public API: what the headers declare
grep -hoE '\blb_[a-z0-9_]+\(' "$src"/include/litblit/*.h "$src"/include/litblit/version.h.in |
	tr -d '(' | sort -u > "$tmp/declared"
awk '$1 == "LITBLIT_0" { print $2 }' "$tmp/exports" | sort -u > "$tmp/public"
if cmp -s "$tmp/declared" "$tmp/public"; then
	ok "LITBLIT_0 is the $(wc -l < "$tmp/public") functions of include/litblit/"
else
	comm -13 "$tmp/declared" "$tmp/public" | sed 's/^/  exported, not declared: /'
	comm -23 "$tmp/declared" "$tmp/public" | sed 's/^/  declared, not exported: /'
	bad "LITBLIT_0 differs from the headers' functions"
fi

# the private node: what the programs import
for p in litblit litblitd; do
	f=$build/.libs/$p
	[ -f "$f" ] || { bad "$f: not built"; continue; }
	objdump -p "$f" | grep -q 'NEEDED *liblitblit\.so\.0' &&
		ok "$p needs liblitblit.so.0" || bad "$p does not link liblitblit.so.0"
	imports "$f" >> "$tmp/imports"
	# no second copy: the programs define none of the library's symbols
	nm --defined-only "$f" | awk '{ print $NF }' | sort -u > "$tmp/$p.defs"
	awk '{ print $2 }' "$tmp/exports" | sort -u | comm -12 - "$tmp/$p.defs" > "$tmp/$p.copy"
	[ -s "$tmp/$p.copy" ] && bad "$p defines the library's $(head -3 "$tmp/$p.copy" | tr '\n' ' ')..." ||
		ok "$p holds no copy of the library's code"
done
awk '$1 == "LITBLIT_PRIVATE" { print $2 }' "$tmp/exports" | sort -u > "$tmp/private"
awk '$1 == "LITBLIT_PRIVATE" { print $2 }' "$tmp/imports" | sort -u > "$tmp/used"
if cmp -s "$tmp/private" "$tmp/used"; then
	ok "LITBLIT_PRIVATE is the $(wc -l < "$tmp/used") symbols litblit and litblitd import"
else
	comm -23 "$tmp/private" "$tmp/used" | sed 's/^/  exported, used by neither program: /'
	comm -13 "$tmp/private" "$tmp/used" | sed 's/^/  imported, not private: /'
	bad "LITBLIT_PRIVATE differs from what the programs import (scripts/litblit-map.sh rewrites src/lib/litblit.map)"
fi
# the programs use the public API where it serves them (lb_version)
grep -q '^LITBLIT_0 ' "$tmp/imports" && ok "the programs import from LITBLIT_0 too" ||
	bad "neither program imports the public API"
exit $fail
