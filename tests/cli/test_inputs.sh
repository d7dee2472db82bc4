#!/bin/sh
# What litblit says about inputs that are not what they claim (issue 22):
# a sequence whose maps differ in size (exit 2, naming the first that
# differs), an exemplar and a normal map swapped, a photograph as the map,
# exemplars that are not square or whose painted area is no disc (each a
# warning naming the file, exit 0), and premultiplied normal maps, which
# render as their straight versions (guide.alpha, --map-alpha). Its inputs
# come from `litblit sample`, tests/cli/inputs_gen.py and, when present,
# ffmpeg. Skipped (77) when there is no binary to test or no python3.

if [ -z "$LITBLIT" ] || [ ! -x "$LITBLIT" ]; then
	echo "skip: \$LITBLIT is not set to the litblit binary"
	exit 77
fi
if ! command -v python3 >/dev/null 2>&1; then
	echo "skip: no python3 to make the inputs"
	exit 77
fi

top=${top_srcdir:-$(cd "$(dirname "$0")/../.." && pwd)}
. "$top/tests/cli/harness.sh"
GEN="$top/tests/cli/inputs_gen.py"

T=$(mktemp -d "${TMPDIR:-/tmp}/litblit-inputs.XXXXXX") || exit 1
trap 'rm -rf "$T"' EXIT
cd "$T" || exit 1

# same A B: the frames differ by at most 1/255 on average.
same() {
	python3 "$GEN" meandiff "$1" "$2" >/dev/null
}

gen() {
	python3 "$GEN" "$@" >/dev/null || { echo "# inputs_gen.py $* failed"; exit 1; }
}

# no_warning DESCRIPTION: the last run said no "warning:".
no_warning() {
	if [ "$rc" = 0 ] && ! grep -q "warning:" "$T/err"; then
		pass "$1"
	else
		echo "#   exit $rc"
		fail "$1"
	fi
}

# warns STRING DESCRIPTION: the last run exited 0 with a warning line that
# holds STRING (a fixed string).
warns() {
	if [ "$rc" = 0 ] && grep "warning:" "$T/err" | grep -qF -- "$1"; then
		pass "$2"
	else
		echo "#   exit $rc, wanted 0 and a warning with \"$1\""
		fail "$2"
	fi
}

"$LITBLIT" sample -o big --size 96 --frames 3 >/dev/null 2>&1 &&
	"$LITBLIT" sample -o small --size 64 --frames 3 >/dev/null 2>&1 ||
	{ echo "# litblit sample failed"; exit 1; }

# --- a sequence whose maps differ in size --------------------------------
mkdir seq
cp big/exemplar.png big/normals_000.png big/normals_002.png seq/
cp small/normals_001.png seq/
printf '{"exemplar": "exemplar.png", "normals": ["normals_000.png", "normals_001.png", "normals_002.png"]}\n' >seq/job.json
expect 2 "normals[1]: 'seq/normals_001.png' is 64x64, but normals[0] ('seq/normals_000.png') is 96x96: the maps of a sequence must share one size" \
	"a sequence of 96, 64, 96 px maps is refused naming the first that differs and both sizes" \
	render seq/job.json -o seq/out --progress none
check "... and no frame is written" test ! -e seq/out/frame_0000.png
expect 2 "normals[1]: 'seq/normals_001.png' is 64x64" \
	"... also when the range starts past map 0 (compared with map 0)" \
	render seq/job.json -o seq/out --progress none --range 1-2
cp big/normals_001.png seq/
run render seq/job.json -o seq/out --progress none
check "the same sequence with maps of one size renders (exit 0)" \
	test "$rc" = 0 -a -e seq/out/frame_0002.png

# --- good inputs: no warning ---------------------------------------------
run render big/job.json -o good --progress none
no_warning "the built-in sample renders without a warning"

# --- exemplar and normal map swapped -------------------------------------
cat >swap.json <<EOF
{"exemplar": "big/normals.png", "normals": "big/exemplar.png", "frames": 1}
EOF
run render swap.json -o swap --progress none
warns "warning: big/normals.png: it looks like a normal map: 100 % of its painted pixels are unit normals" \
	"a normal map given as the exemplar: a warning naming it (are they swapped?)"
warns "warning: big/exemplar.png: 7" \
	"an exemplar given as the normal map: a warning naming it"
warns "of its covered pixels decode to vectors whose length is off 1 by more than 0.1" \
	"... saying its vectors are not unit length"
check "... and it still renders" test -e swap/frame_0000.png

# --- a photograph as the normal map --------------------------------------
gen noise photo.png 96 96
printf '{"exemplar": "big/exemplar.png", "normals": "photo.png", "frames": 1}\n' >photo.json
run render photo.json -o photo --progress none
warns "warning: photo.png: 9" "a photograph-like image as the map: a warning naming it"
warns "of its covered pixels decode to vectors whose length is off 1 by more than 0.1 (a normal map has unit normals, at most 20 % off): it looks like a photograph or an exemplar, not a normal map" \
	"... saying what it looks like and what was expected"
if command -v ffmpeg >/dev/null 2>&1 &&
	ffmpeg -v error -y -f lavfi -i testsrc2=size=96x96 -frames:v 1 ff.png; then
	printf '{"exemplar": "big/exemplar.png", "normals": "ff.png", "frames": 1}\n' >ff.json
	run render ff.json -o ff --progress none
	warns "warning: ff.png: 99 % of its covered pixels decode to vectors whose length is off 1" \
		"ffmpeg's test picture as the map: a warning naming it"
else
	pass "# SKIP no ffmpeg: ffmpeg's test picture as the map"
fi

# --- exemplars that are no lit sphere ------------------------------------
gen disc wide.png 128 96
printf '{"exemplar": "wide.png", "normals": "big/normals.png", "frames": 1}\n' >wide.json
run render wide.json -o wide --progress none
warns "warning: wide.png: it is 128x96: a lit sphere is square" \
	"a 128x96 exemplar: a warning that a lit sphere is square"
gen square square.png 96
printf '{"exemplar": "square.png", "normals": "big/normals.png", "frames": 1}\n' >square.json
run render square.json -o square --progress none
warns "warning: square.png: its painted area (alpha above 0.5) is not the inscribed disc: 100 % of the disc and 100 % of the pixels outside it are painted" \
	"a square exemplar painted to its corners: a warning that its painted area is no disc"

# --- premultiplied normal maps -------------------------------------------
gen sphere straight.png 96 straight
gen sphere premul.png 96 premultiplied
for m in straight premul; do
	printf '{"exemplar": "big/exemplar.png", "normals": "%s.png", "frames": 1}\n' $m >$m.json
done
run render straight.json -o st --progress none
run render premul.json -o pm --progress none
no_warning "a premultiplied map renders without a warning"
d=$(python3 "$GEN" meandiff st/frame_0000.png pm/frame_0000.png)
check "a premultiplied map renders as its straight version, guide.alpha auto ($d)" \
	same st/frame_0000.png pm/frame_0000.png
run render premul.json -o pm_forced --progress none --map-alpha premultiplied
check "... and with --map-alpha premultiplied" \
	same st/frame_0000.png pm_forced/frame_0000.png
run render premul.json -o pm_straight --progress none --map-alpha straight
d=$(python3 "$GEN" meandiff st/frame_0000.png pm_straight/frame_0000.png)
if [ "$rc" = 0 ] && ! same st/frame_0000.png pm_straight/frame_0000.png; then
	pass "--map-alpha straight reads it as straight: short fringe normals, another frame ($d)"
else
	fail "--map-alpha straight reads it as straight ($d)"
fi
# the same maps written by OpenImageIO (python3-openimageio)
oiio_py=
for py in python3 /usr/bin/python3; do
	if "$py" -c 'import OpenImageIO, numpy' 2>/dev/null; then
		oiio_py=$py
		break
	fi
done
if [ -n "$oiio_py" ] &&
	"$oiio_py" "$GEN" oiio-sphere oiio_st.png 96 straight &&
	"$oiio_py" "$GEN" oiio-sphere oiio_pm.png 96 premultiplied; then
	for m in oiio_st oiio_pm; do
		printf '{"exemplar": "big/exemplar.png", "normals": "%s.png", "frames": 1}\n' $m >$m.json
		run render $m.json -o o_$m --progress none
	done
	d=$(python3 "$GEN" meandiff o_oiio_st/frame_0000.png o_oiio_pm/frame_0000.png)
	check "OpenImageIO's premultiplied PNG renders as its straight one ($d)" \
		same o_oiio_st/frame_0000.png o_oiio_pm/frame_0000.png
else
	pass "# SKIP no python3-openimageio with numpy: OpenImageIO's maps"
fi
printf '{"exemplar": "big/exemplar.png", "normals": "straight.png", "frames": 1, "guide": {"alpha": "straight"}}\n' >st2.json
run render st2.json -o st2 --progress none
check "a straight map with guide.alpha straight renders as with auto" \
	same st/frame_0000.png st2/frame_0000.png
run render premul.json --dump-job
check "--dump-job shows guide.alpha (auto by default)" grep -q '"alpha": "auto"' "$T/out"
printf '{"exemplar": "big/exemplar.png", "normals": "premul.png", "guide": {"alpha": "unknown"}}\n' >bad.json
expect 2 "guide.alpha: must be one of auto, straight, premultiplied" \
	"guide.alpha unknown: refused naming the choices" render bad.json -o bad

echo "1..$n"
[ "$failed" = 0 ]
