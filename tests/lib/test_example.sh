#!/bin/sh
# examples/render_one.c, built against the build tree's headers and shared
# library (make check builds it), renders the frame `litblit render` renders
# with the same light: the same pixels, sample for sample. Then its
# errors: a missing file and a bad angle, named, exit 1.
build=$(cd "$(dirname "${LITBLIT:?}")" && pwd)
ex=$build/examples/render_one
[ -x "$ex" ] || { echo "not ok - $ex: not built (make check builds it)"; exit 1; }
tmp=$(mktemp -d) || exit 1
trap 'rm -rf "$tmp"' EXIT
fail=0
ok() { echo "ok - $*"; }
bad() { echo "not ok - $*"; fail=1; }

"$LITBLIT" sample -o "$tmp/in" --size 160 >/dev/null || { bad "litblit sample"; exit 1; }
if "$ex" "$tmp/in/exemplar.png" "$tmp/in/normals.png" 20 -35 "$tmp/one.png" 2> "$tmp/err"; then
	ok "render_one wrote a frame"
else
	bad "render_one failed: $(cat "$tmp/err")"
fi
"$LITBLIT" render -e "$tmp/in/exemplar.png" -n "$tmp/in/normals.png" \
	--frames 1 --theta 20:20 --phi -35:-35 -o "$tmp/cli" --progress none >/dev/null 2> "$tmp/cerr" ||
	bad "litblit render failed: $(cat "$tmp/cerr")"
if out=$(python3 "${top_srcdir:?}/tests/pngdiff.py" "$tmp/one.png" "$tmp/cli/frame_0000.png"); then
	ok "the library's frame is litblit render's ($out)"
else
	bad "the library's frame differs from litblit render's: $out"
fi
# and the light went somewhere: another angle is another frame
"$ex" "$tmp/in/exemplar.png" "$tmp/in/normals.png" 0 30 "$tmp/two.png" 2>/dev/null
python3 "$top_srcdir/tests/pngdiff.py" "$tmp/one.png" "$tmp/two.png" >/dev/null &&
	bad "two lights gave the same frame" || ok "another light, another frame"

"$ex" "$tmp/in/exemplar.png" "$tmp/nope.png" 20 -35 "$tmp/x.png" 2> "$tmp/err"
rc=$?
if [ $rc -eq 1 ] && grep -q "error: .*nope.png" "$tmp/err"; then
	ok "a missing map: exit 1, named ($(cat "$tmp/err"))"
else
	bad "a missing map: exit $rc, '$(cat "$tmp/err")'"
fi
"$ex" "$tmp/in/exemplar.png" "$tmp/in/normals.png" 400 0 "$tmp/x.png" 2> "$tmp/err"
rc=$?
if [ $rc -eq 1 ] && grep -q "lighting.theta\[0\]: must be a number in -360..360" "$tmp/err"; then
	ok "a bad angle: exit 1, named"
else
	bad "a bad angle: exit $rc, '$(cat "$tmp/err")'"
fi
exit $fail
