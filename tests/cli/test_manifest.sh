#!/bin/sh
# Frames know their job (issue 22, point 2): `litblit render` records the
# job's fingerprint in DIR/litblit.json; a render into a folder of another
# job's frames, or of frames with no manifest, is refused with exit 2
# naming the folder and --overwrite, and leaves the frames as they were;
# the same job (another range, thread count, layer list, fps, name, or the
# same input bytes under another path) still skips its frames; --overwrite
# re-renders and takes the folder over; renders of two jobs started at once
# on one empty folder never both go on; `encode` takes the render's fps.
# Run by `make check` with $LITBLIT set; skipped (77) only when there is
# no binary to test.

if [ -z "$LITBLIT" ] || [ ! -x "$LITBLIT" ]; then
	echo "skip: \$LITBLIT is not set to the litblit binary"
	exit 77
fi

. "${top_srcdir:-$(cd "$(dirname "$0")/../.." && pwd)}/tests/cli/harness.sh"

T=$(mktemp -d "${TMPDIR:-/tmp}/litblit-manifest.XXXXXX") || exit 1
trap 'rm -rf "$T"' EXIT
cd "$T" || exit 1

# same_pngs DIR1 DIR2: the same frame files, byte for byte
same_pngs() {
	[ -n "$(cd "$1" 2>/dev/null && ls *.png 2>/dev/null)" ] || {
		echo "#   no frames in $1"; return 1; }
	[ "$(cd "$1" && ls *.png)" = "$(cd "$2" && ls *.png)" ] || {
		echo "#   $1 and $2 hold other files"; return 1; }
	for f in $(cd "$1" && ls *.png); do
		cmp -s "$1/$f" "$2/$f" || { echo "#   $1/$f and $2/$f differ"; return 1; }
	done
}
fingerprint() {
	sed -n 's/.*"fingerprint": "\(sha256:[0-9a-f]*\)".*/\1/p' "$1/litblit.json"
}

"$LITBLIT" sample -o s --size 48 >/dev/null 2>&1 || { echo "Bail out! litblit sample failed"; exit 1; }
# job b: another exemplar (the normal map is a valid RGBA picture too)
cp s/exemplar.png a.png
cp s/normals.png b.png
mkdir -p elsewhere && cp s/exemplar.png elsewhere/a-copy.png

# ---- the issue's case ----------------------------------------------------------
run render -e a.png -n s/normals.png --frames 6 -o fr --progress none
check "job a renders 6 frames and writes fr/litblit.json" \
	test "$rc" = 0 -a -s fr/frame_0005.png -a -s fr/litblit.json
check "the manifest holds a sha256 fingerprint and the fps" \
	sh -c "test \$(printf %s '$(fingerprint fr)' | wc -c) = 71 && grep -q '\"fps\": 24' fr/litblit.json"
cp -r fr keep
expect 2 "output folder 'fr': its frames belong to another job (exemplar differs); give --overwrite" \
	"job b (another exemplar, --phi 60:90) into job a's folder is refused" \
	render -e b.png -n s/normals.png --phi 60:90 -o fr --frames 6 --progress none
check "... nothing rendered or skipped, job a's manifest untouched" \
	sh -c "! grep -q skipped '$T/err' && ! grep -q Saved '$T/out' &&
		cmp -s keep/litblit.json fr/litblit.json"
check "... job a's frames are byte for byte what they were" same_pngs keep fr
expect 2 "its frames belong to another job (lighting.phi differs)" \
	"only the light differs: the message names lighting.phi" \
	render -e a.png -n s/normals.png --phi 60:90 -o fr --frames 6
expect 2 "its frames belong to another job (frames differs)" \
	"another frame count is another job" \
	render -e a.png -n s/normals.png --frames 7 -o fr
expect 2 "its frames belong to another job (params.k differs)" \
	"another k is another job" \
	render -e a.png -n s/normals.png --frames 6 --k 10 -o fr

# ---- the same job is still skipped -------------------------------------------------
run render -e a.png -n s/normals.png --frames 6 -o fr --progress plain
check "the same job again: exit 0, all 6 skipped" \
	test "$rc" = 0 -a "$(grep -c '^Skipped: ' out)" = 6
expect 2 "its frames belong to another job (output.bit_depth differs)" \
	"16-bit frames are another job" \
	render -e a.png -n s/normals.png --frames 6 --bit-depth 16 -o fr
run render -e elsewhere/a-copy.png -n s/normals.png --frames 6 -o fr \
	--range 2-3 --threads 1 --name other --fps 12 --compression 9 --progress plain
check "same input bytes under another path; a range, threads, name, fps, compression: the same job (2 skipped)" \
	test "$rc" = 0 -a "$(grep -c '^Skipped: ' out)" = 2
check "... and the manifest now says 12 fps, same fingerprint" \
	sh -c "grep -q '\"fps\": 12' fr/litblit.json && test '$(fingerprint fr)' = '$(fingerprint keep)'"
run render -e a.png -n s/normals.png --frames 6 -o fr --layers final,base --progress plain
check "an extra layer is the same job: exit 0, each frame re-rendered for its base layer" \
	test "$rc" = 0 -a "$(grep -c '^Saved: ' out)" = 6 -a -s fr/base_0005.png
rm fr/base_*.png
check "... the final frames are byte-identical to before" same_pngs keep fr

# ---- chunks on different runs agree -----------------------------------------
run render -e a.png -n s/normals.png --frames 6 -o chunks --range 0-2 --progress none
run render -e a.png -n s/normals.png --frames 6 -o chunks --range 3-5 --progress none --threads 1
check "two chunks of the job into one folder: exit 0, the full render's manifest" \
	sh -c "test $rc = 0 && cmp -s chunks/litblit.json keep/litblit.json"
check "... the chunks' frames are the full render's" same_pngs keep chunks

# ---- encode uses the render's fps --------------------------------------------------
run render -e a.png -n s/normals.png --frames 6 --fps 12 -o f12 --progress none
run encode f12 -o f12.webp
check "render --fps 12, then encode DIR: 12 fps" \
	sh -c "test $rc = 0 && grep -qF '6 frames, 48x48 at 12 fps' '$T/out'"

# ---- --overwrite takes the folder over ------------------------------------------
run render -e b.png -n s/normals.png --phi 60:90 --frames 6 -o fresh-b --progress none
run render -e b.png -n s/normals.png --phi 60:90 --frames 6 -o fr --overwrite --progress plain
check "job b with --overwrite: exit 0, 6 frames rendered" \
	test "$rc" = 0 -a "$(grep -c '^Saved: ' out)" = 6
check "... the folder is job b's: the manifest of a fresh render of b" \
	cmp -s fr/litblit.json fresh-b/litblit.json
check "... frames byte-identical to a fresh render of job b" same_pngs fr fresh-b
# a job of fewer frames takes over a folder of more: none of the old stays
run render -e a.png -n s/normals.png --frames 6 -o fewer --progress none
run render -e b.png -n s/normals.png --phi 60:90 --frames 3 -o fewer --overwrite --progress none
check "... a 3-frame job over a 6-frame one's: the old frames 3-5 are gone" \
	sh -c "test $rc = 0 && test ! -e fewer/frame_0003.png && test ! -e fewer/frame_0005.png && test -e fewer/frame_0002.png"
run render -e b.png -n s/normals.png --phi 60:90 --frames 3 -o fresh-b3 --progress none
check "... and its 3 frames are a fresh render's" same_pngs fewer fresh-b3
run encode fewer -o fewer.webp
check "... encode then makes 3 frames, not 6" \
	sh -c "test $rc = 0 && grep -qF '3 frames' '$T/out'"
run render -e b.png -n s/normals.png --phi 60:90 --frames 6 -o fr --progress plain
check "... and job b then skips them" test "$rc" = 0 -a "$(grep -c '^Skipped: ' out)" = 6

# ---- frames without a manifest (an older litblit, or it was removed) ---------------
rm fr/litblit.json
expect 2 "output folder 'fr': it holds frames (frame_" \
	"frames without litblit.json are refused, even for the same job" \
	render -e b.png -n s/normals.png --phi 60:90 --frames 6 -o fr
check "... the message names litblit.json and --overwrite" \
	sh -c "grep -q 'no litblit.json saying which job they belong to.*--overwrite' '$T/err'"
run render -e b.png -n s/normals.png --phi 60:90 --frames 6 -o fr --overwrite --progress none
check "... --overwrite renders them and writes the manifest again" \
	sh -c "test $rc = 0 && cmp -s fr/litblit.json fresh-b/litblit.json"
echo '{"not": "a manifest"}' >fr/litblit.json
expect 2 "its litblit.json is not a litblit frames manifest" \
	"a litblit.json that is no manifest is refused" \
	render -e b.png -n s/normals.png --phi 60:90 --frames 6 -o fr
mkdir other && : >other/notes.txt
run render -e a.png -n s/normals.png --frames 2 -o other --progress none
check "a folder with other files but no frames is fine" \
	test "$rc" = 0 -a -s other/litblit.json -a -e other/notes.txt

# ---- two jobs racing on an empty folder: never both ---------------------------------
both=0 none=0 wrong=0
for round in 1 2 3 4 5; do
	d=race$round
	pa= pb=
	for i in 1 2; do
		"$LITBLIT" render -e a.png -n s/normals.png --frames 6 -o $d --progress none --threads 1 2>/dev/null &
		pa="$pa $!"
		"$LITBLIT" render -e b.png -n s/normals.png --phi 60:90 --frames 6 -o $d --progress none --threads 1 2>/dev/null &
		pb="$pb $!"
	done
	sa=0 sb=0
	for p in $pa; do wait "$p" && sa=$((sa + 1)); done
	for p in $pb; do wait "$p" && sb=$((sb + 1)); done
	if [ $sa -gt 0 ] && [ $sb -gt 0 ]; then both=$((both + 1)); fi
	if [ $sa = 0 ] && [ $sb = 0 ]; then none=$((none + 1)); fi
	# the folder is the winner's, whole
	if [ $sa -gt 0 ]; then same_pngs keep $d >/dev/null || wrong=$((wrong + 1)); fi
	if [ $sb -gt 0 ]; then same_pngs fresh-b $d >/dev/null || wrong=$((wrong + 1)); fi
done
check "5 races of 2+2 renders of two jobs on an empty folder: one job wins each ($both both, $none neither)" \
	test $both = 0 -a $none = 0
check "... and the folder holds exactly the winner's frames ($wrong wrong)" test $wrong = 0

# ---- one job's chunks starting at once on an empty folder: all go on -----------
pids=
for r in 0-1 2-3 4-5 0-5; do
	"$LITBLIT" render -e a.png -n s/normals.png --frames 6 -o together --range $r \
		--progress none --threads 1 2>>together.err &
	pids="$pids $!"
done
ok4=0
for p in $pids; do wait "$p" && ok4=$((ok4 + 1)); done
check "4 chunks of one job started at once on an empty folder: all exit 0 ($ok4)" \
	sh -c "test $ok4 = 4 && cmp -s together/litblit.json keep/litblit.json"
check "... the folder holds the full render's frames" same_pngs keep together

echo "1..$n"
if [ "$failed" -ne 0 ]; then
	echo "# $failed of $n checks failed"
	exit 1
fi
