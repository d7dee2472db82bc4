#!/bin/sh
# End-to-end test of the litblit command: sample, demo, render (thread
# counts, ranges, skipping present frames, sequences), the error messages
# and exit statuses. Run by `make check` with $LITBLIT set to the built
# binary; skipped (77) only when there is no binary to test.

if [ -z "$LITBLIT" ] || [ ! -x "$LITBLIT" ]; then
	echo "skip: \$LITBLIT is not set to the litblit binary"
	exit 77
fi

# the TAP harness: pass, fail, check, run, expect
# (sourced before the cd into $T: $0 may be relative)
. "${top_srcdir:-$(cd "$(dirname "$0")/../.." && pwd)}/tests/cli/harness.sh"

T=$(mktemp -d "${TMPDIR:-/tmp}/litblit-cli.XXXXXX") || exit 1
trap 'rm -rf "$T"' EXIT
cd "$T" || exit 1	# job paths must resolve against the job file, not here


is_png() {
	[ "$(od -An -tx1 -N8 "$1" 2>/dev/null | tr -d ' \n')" = 89504e470d0a1a0a ]
}

# WxH, bit depth and colour type from the IHDR chunk.
png_header() {
	set -- $(od -An -tu1 -j16 -N10 "$1")
	echo "$(($1 * 16777216 + $2 * 65536 + $3 * 256 + $4))x$(($5 * 16777216 + $6 * 65536 + $7 * 256 + $8)) depth $9 type ${10}"
}

# all_png DIR PREFIX COUNT WxH: DIR/PREFIX_0000.png .. COUNT-1 are PNGs of
# that size and there is no file COUNT.
all_png() {
	i=0
	while [ $i -lt "$3" ]; do
		f=$(printf '%s/%s_%04d.png' "$1" "$2" $i)
		is_png "$f" || { echo "#   $f: not a PNG"; return 1; }
		case $(png_header "$f") in
		"$4 "*) ;;
		*) echo "#   $f: $(png_header "$f"), wanted $4"; return 1 ;;
		esac
		i=$((i + 1))
	done
	[ ! -e "$(printf '%s/%s_%04d.png' "$1" "$2" "$3")" ]
}

# same_files DIR1 DIR2 NAMES...: byte-identical.
same_files() {
	a=$1 b=$2
	shift 2
	for f in "$@"; do
		cmp -s "$a/$f" "$b/$f" || { echo "#   $a/$f and $b/$f differ"; return 1; }
	done
}

count() {
	grep -c -- "$1" "$2"
}

# ---- sample ------------------------------------------------------------
run sample -o "$T/s" --size 96 --frames 3
check "sample writes its files" test "$rc" = 0 -a -s s/exemplar.png \
	-a -s s/normals.png -a -s s/job.json -a -s s/sequence.json \
	-a -s s/normals_000.png -a -s s/normals_002.png -a ! -e s/normals_003.png
check "sample exemplar is RGBA 8-bit 96x96" \
	test "$(png_header s/exemplar.png)" = "96x96 depth 8 type 6"
check "sample normal maps are RGBA 16-bit" \
	test "$(png_header s/normals.png)" = "96x96 depth 16 type 6" -a \
	"$(png_header s/normals_001.png)" = "96x96 depth 16 type 6"
check "sequence maps differ (the view turns)" \
	sh -c '! cmp -s s/normals_000.png s/normals_002.png'
expect 2 "-o DIR is required" "sample without -o" sample

# ---- demo ----------------------------------------------------------------
run demo -o "$T/demo" --progress plain
check "demo exits 0" test "$rc" = 0
check "demo writes 32 final frames, 512x512 PNGs" all_png demo frame 32 512x512
for layer in base detail clusters; do
	check "demo $layer layer: 32 PNGs" all_png demo $layer 32 512x512
done
check "demo writes its sample and job" test -s demo/sample/exemplar.png \
	-a -s demo/sample/normals.png -a -s demo/sample/job.json
check "demo prints 32 Saved lines" test "$(count "^Saved: '" out)" = 32
check "demo says where the frames went" \
	grep -qF "32 frames in $T/demo (frame_0000.png ... frame_0031.png)" out

# ---- render: threads, layers, Saved lines ----------------------------------
ALL=final,base,detail,clusters,labels,guidance
run render s/job.json --frames 8 --layers $ALL --threads 1 -o r1 --progress plain
check "render --threads 1 exits 0" test "$rc" = 0
check "render prints one Saved line per frame, final layer path" \
	test "$(count "^Saved: '" out)" = 8 -a \
	"$(sed -n 1p out)" = "Saved: 'r1/frame_0000.png'"
check "render keeps stdout for Saved lines (summary on stderr)" \
	sh -c "! grep -v '^Saved: ' '$T/out' && grep -q 'frames rendered' '$T/err'"
check "render writes every layer of 8 frames" all_png r1 frame 8 96x96
check "labels layer is 16-bit grey" \
	test "$(png_header r1/labels_0003.png)" = "96x96 depth 16 type 0"
run render s/job.json --frames 8 --layers $ALL --threads 2 -o r2 --progress none
check "render --threads 2 exits 0, prints nothing" \
	test "$rc" = 0 -a ! -s "$T/out" -a ! -s "$T/err"
FILES=$(cd r1 && ls)
check "--threads 1 and --threads 2 give byte-identical files" \
	same_files r1 r2 $FILES

# ---- render: ranges and skipping ---------------------------------------------
run render s/job.json --frames 8 --layers $ALL --range 3-5 -o r3 --progress plain
check "--range 3-5 exits 0 with 3 Saved lines" \
	test "$rc" = 0 -a "$(count "^Saved: '" out)" = 3
check "--range 3-5 writes exactly frames 3..5" \
	test "$(ls r3 | wc -l)" = 19 -a -e r3/litblit.json -a \
	-e r3/frame_0003.png -a -e r3/guidance_0005.png \
	-a ! -e r3/frame_0002.png -a ! -e r3/frame_0006.png
R3=$(cd r3 && ls *.png)
check "range frames are byte-identical to the full run's" same_files r1 r3 $R3
run render s/job.json --frames 8 --layers $ALL --range 3-5 -o r3 --progress plain
check "rerun without --overwrite skips present frames" \
	test "$rc" = 0 -a "$(count "^Saved: '" out)" = 0 -a \
	"$(count "^Skipped: 'r3/frame_0004.png'" out)" = 1 -a \
	"$(count "^Skipped: '" out)" = 3
check "the summary says they were skipped" grep -q "0 frames rendered, 3 skipped" err
run render s/job.json --frames 8 --layers $ALL --range 3-5 -o r3 --progress plain --overwrite
check "--overwrite re-renders them" \
	test "$rc" = 0 -a "$(count "^Saved: '" out)" = 3
head -c 100 r1/detail_0004.png >r3/detail_0004.png	# a damaged layer
run render s/job.json --frames 8 --layers $ALL --range 4 -o r3 --progress plain
check "--range 4 re-renders a frame with a damaged layer" \
	test "$rc" = 0 -a "$(sed -n 1p out)" = "Saved: 'r3/frame_0004.png'"
check "the re-rendered frame is identical again" same_files r1 r3 $R3
run render s/job.json --layers base,detail --range 0 -o r4 --progress plain
check "Saved names the first layer when final is not requested" \
	test "$rc" = 0 -a "$(sed -n 1p out)" = "Saved: 'r4/base_0000.png'" -a ! -e r4/frame_0000.png

# ---- render: --progress openjd (Open Job Description stdout protocol) ----------
run render s/job.json --frames 8 --range 2-5 -o r5 --progress openjd
check "--progress openjd exits 0 with 4 Saved lines" \
	test "$rc" = 0 -a "$(count "^Saved: '" out)" = 4
check "openjd: a status line first, progress 25 50 75 100, done last" \
	test "$(sed -n 1p out)" = "openjd_status: rendering 4 frames" -a \
	"$(grep '^openjd_progress: ' out | tr '\n' ' ')" = \
	"openjd_progress: 25 openjd_progress: 50 openjd_progress: 75 openjd_progress: 100 " -a \
	"$(sed -n '$p' out)" = "openjd_status: done (4 rendered, 0 skipped)"
check "openjd: each Saved line is followed by a progress line" \
	awk '/^Saved: /{ s = NR } /^openjd_progress: /{ if (s != NR - 1) bad = 1; p++ }
		END { exit bad || p != 4 }' "$T/out"
check "openjd: stdout has only Saved and openjd_ lines" \
	sh -c "! grep -v -e '^Saved: ' -e '^openjd_progress: [0-9]*\$' -e '^openjd_status: ' '$T/out'"
check "openjd frames are byte-identical to the full run's" \
	same_files r1 r5 frame_0002.png frame_0005.png
run render s/job.json --frames 8 --range 2-5 -o r5 --progress openjd
check "openjd: skipped frames count as done" \
	test "$rc" = 0 -a "$(count "^Skipped: '" out)" = 4 -a \
	"$(grep -c '^openjd_progress: 100$' out)" = 1 -a \
	"$(sed -n '$p' out)" = "openjd_status: done (0 rendered, 4 skipped)"
expect 1 "/proc/litblit-x" "--progress openjd keeps exit 1 on a render failure" \
	render s/job.json --frames 2 -o /proc/litblit-x --progress openjd
check "openjd: a failed render never says done" \
	sh -c "! grep -q '^openjd_status: done' '$T/out'"
expect 2 "plain, none, openjd" "--progress names openjd among the modes" \
	render s/job.json --progress bogus -o r6
# ---- sequences -----------------------------------------------------------------
run render -e s/exemplar.png -n "s/normals_%03d.png" -o seq --progress plain
check "a printf pattern renders the 3-map sequence" \
	test "$rc" = 0 -a "$(count "^Saved: '" out)" = 3
check "the sequence gives 3 frames" all_png seq frame 3 96x96
run render s/sequence.json -o seq2 --progress none
seq2_ok() {
	test "$rc" = 0 && same_files seq seq2 frame_0000.png frame_0001.png frame_0002.png
}
check "the sample's sequence.json renders the same frames" seq2_ok
mkdir one && cp s/normals_000.png one/m.1.png && cp s/normals_001.png one/m.2.png &&
	cp s/normals_002.png one/m.4.png
run render -e s/exemplar.png -n "one/m.%d.png" -o seq3 --progress plain
check "a pattern without file 0 starts at 1 and stops at the first gap" \
	test "$rc" = 0 -a "$(count "^Saved: '" out)" = 2 -a -e seq3/frame_0001.png -a ! -e seq3/frame_0002.png
# with constant lighting, frame f depends only on map f (not on the length)
run render -e s/exemplar.png -n "one/m.%d.png" -o seq4 --phi 10 --progress none
run render -e s/exemplar.png -n "s/normals_%03d.png" -o seq5 --phi 10 --progress none
check "frames of a sequence depend only on their own map" \
	same_files seq4 seq5 frame_0000.png frame_0001.png

# ---- the job document ----------------------------------------------------------
run render s/job.json --k 17 --dump-job
cp "$T/out" dump.json
dump_ok() {
	test "$rc" = 0 && grep -q '"k": 17' dump.json && grep -q '"sigma"' dump.json
}
check "--dump-job prints the job with the flag applied" dump_ok
run render dump.json --dump-job
check "the dumped job reads back to the same document" cmp -s "$T/out" dump.json
run render --help
help_ok() {	# the help wraps its lines: compare with spaces squeezed
	test "$rc" = 0 && grep -q -- "--k N" out &&
		tr -s ' \n' '  ' <out | grep -q "\[params.k, default: 200, 1..4096\]"
}
check "--help lists the table's flags and defaults" help_ok
# The man page is written by hand; its defaults must be the table's, which
# --help prints from lb_param_defs.
man_defaults_ok() {
	man=$top_srcdir/doc/litblit.1
	[ -r "$man" ] || { echo "#   no $man"; return 1; }
	"$LITBLIT" render --help | tr -s ' \n' '  ' |
		grep -oE -- '--[a-z-]+ [NX] [^[]*\[[a-z_.]+, default: [^],]+' |
		sed -E 's/^--([a-z-]+) .*default: (.*)$/\1 \2/' >"$T/defaults"
	[ "$(wc -l <"$T/defaults")" -ge 10 ] || { echo "#   too few defaults in --help"; return 1; }
	while read -r flag def; do
		sed 's/\\-/-/g' "$man" | awk -v f=".BI --$flag " '
			index($0, f) == 1 { on = 1; next }
			/^\.(TP|SS|SH)/ { on = 0 }
			on' | tr '\n' ' ' | grep -qF "default $def" ||
			{ echo "#   man page: --$flag should say default $def"; return 1; }
	done <"$T/defaults"
}
check "the man page states the table's defaults" man_defaults_ok
run --version
check "--version prints the version" grep -q "^litblit [0-9]" out
cp out version.txt
run -V
check "-V prints the same version line, exit 0 (as litblitd -V)" \
	sh -c "test $rc = 0 && cmp -s '$T/out' version.txt && test ! -s '$T/err'"

# ---- usage and job errors: exit 2 --------------------------------------------
expect 2 "unknown option '--bogus'" "unknown flag" render --bogus
expect 2 "params.k: must be an integer in 1..4096" "--k 0" \
	render s/job.json --k 0 -o err1
expect 2 "$T/nope.png" "missing exemplar names the file" \
	render -e "$T/nope.png" -n s/normals.png -o err2
echo "this is not a PNG" >notpng.png
expect 2 "notpng.png" "non-PNG exemplar names the file" \
	render -e notpng.png -n s/normals.png -o err3
printf '{ "exemplar": "exemplar.png", "normals": "normals.png", "bogus": 1 }\n' >s/bad.json
expect 2 "bogus" "job file with an unknown field" render s/bad.json -o err4
expect 2 "--range" "--range beyond the frames" \
	render s/job.json --frames 8 --range 6-8 -o err5
expect 2 "exemplar" "no exemplar at all" render -n s/normals.png -o err6
expect 2 "no file" "a pattern matching nothing" \
	render -e s/exemplar.png -n "s/none_%03d.png" -o err7
check "job errors write no output folder" test ! -e err1 -a ! -e err4 -a ! -e err5
# the choices of lb_enum_defs: the table's values and messages, and a set
# (--layers) as a comma list
expect 2 "--mode 'paper': mode: must be one of multilayer, litsphere, styleblit" \
	"--mode names the value and the table's choices" render s/job.json --mode paper -o err8
expect 2 "--sampling 'cubic': params.sampling: must be one of nearest, bilinear" \
	"--sampling names the value and the table's choices" render s/job.json --sampling cubic -o err8
expect 2 "--interpolation 'cubic': lighting.interpolation: must be one of spline, linear" \
	"--interpolation names the value and the table's choices" \
	render s/job.json --interpolation cubic -o err8
expect 2 "--layers 'final,albedo': layers[1]: must be one of final, base, detail, clusters, labels, guidance" \
	"--layers names the bad entry" render s/job.json --layers final,albedo -o err8
expect 2 "--layers 'final,base,final': layers[2]: 'final' is listed twice" \
	"--layers refuses a layer given twice, as the job document does" \
	render s/job.json --layers final,base,final -o err8
run render s/job.json --mode litsphere --sampling bilinear --interpolation linear \
	--layers guidance,final --dump-job
choices_ok() {
	test "$rc" = 0 && tr -s ' \n' '  ' <out | grep -qF '"mode": "litsphere"' &&
		tr -s ' \n' '  ' <out | grep -qF '"interpolation": "linear"' &&
		tr -s ' \n' '  ' <out | grep -qF '"sampling": "bilinear"' &&
		tr -s ' \n' '  ' <out | grep -qF '"layers": [ "final", "guidance" ]'
}
check "the choices' flags set the job's fields" choices_ok
run render --help
help_choices_ok() {
	tr -s ' \n' '  ' <out >help.txt &&
		grep -qF -- "--mode NAME" help.txt &&
		grep -qF "[mode: multilayer, litsphere, styleblit; default: multilayer]" help.txt &&
		grep -qF "[params.sampling: nearest, bilinear; default: nearest]" help.txt &&
		grep -qF "[lighting.interpolation: spline, linear; default: spline]" help.txt &&
		grep -qF -- "--layers LIST" help.txt &&
		grep -qF "[layers: comma-separated from final, base, detail, clusters, labels, guidance; default: final]" help.txt
}
check "--help lists each choice with the table's values and default" help_choices_ok
check "choice errors write no output folder" test ! -e err8

# ---- OpenEXR normal passes and the guide conventions ----------------------------
# exrgen writes the sample's maps as OpenEXR the way Blender lays out a
# multilayer render (ViewLayer.Normal.XYZ, Combined.RGBA, Depth.Z), signed
# floats, in view space or rotated into world space by a camera
PNGDIFF="python3 ${top_srcdir:-.}/tests/pngdiff.py"
if [ -n "$EXRGEN" ] && [ -x "$EXRGEN" ]; then
	mkdir x
	"$EXRGEN" s/normals.png x/view.exr
	run render s/job.json --frames 4 --layers final,guidance -o xp --progress none
	run render s/job.json --frames 4 -n x/view.exr --layers final,guidance -o xv --progress none
	check "a float EXR normal pass renders" test "$rc" = 0 -a ! -s "$T/err"
	check "... the frames of its PNG twin, sample for sample" \
		$PNGDIFF xv/frame_0003.png xp/frame_0003.png
	check "... and the same guidance layer" \
		$PNGDIFF xv/guidance_0001.png xp/guidance_0001.png
	# a camera turned 30 degrees about y and -20 about x, moved, scaled 1.5x
	cat >cam.json <<-'EOF'
	[[1.2990381, -0.2565151, 0.7047695, 4],
	 [0, 1.4095389, 0.5130302, -2],
	 [-0.75, -0.4442972, 1.2206965, 7],
	 [0, 0, 0, 1]]
	EOF
	"$EXRGEN" s/normals.png x/world.exr --camera cam.json
	run render s/job.json --frames 4 -n x/world.exr --space world --camera cam.json \
		--layers final,guidance -o xw --progress none
	check "world-space normals with --camera render as the view-space map" \
		$PNGDIFF xw/frame_0003.png xp/frame_0003.png --max-diff 1 --max-frac 0.002
	run render s/job.json --frames 4 -n x/world.exr --layers final -o xw2 --progress none
	check "... while without the camera they look different" \
		sh -c "! $PNGDIFF xw2/frame_0003.png xp/frame_0003.png >/dev/null"
	expect 2 "guide.camera: world-space normals need" "--space world without --camera" \
		render s/job.json -n x/world.exr --space world -o xe1
	echo '[[1, 0, 0], [0, 1, 0], [0, 0, 1]]' >badcam.json
	expect 2 "guide.camera: must be a 4x4" "--camera with a 3x3 matrix" \
		render s/job.json -n x/world.exr --space world --camera badcam.json -o xe2
	expect 2 "must be one of up, down" "--normal-y sideways" \
		render s/job.json -n x/view.exr --normal-y sideways -o xe3
	expect 2 "no layer \"Beauty\" (layers: ViewLayer.Combined, ViewLayer.Depth, ViewLayer.Normal)" \
		"--exr-layer names what the file has" \
		render s/job.json -n x/view.exr --exr-layer Beauty -o xe4
	# half floats, tiles, PIZ; R,G,B channels without alpha
	"$EXRGEN" s/normals.png x/half.exr --half --tiled --compression piz
	"$EXRGEN" s/normals.png x/rgb.exr --layer "" --alpha none --compression rle
	run render s/job.json --frames 4 -n x/half.exr -o xh --progress none
	check "a tiled half-float PIZ EXR renders, within half precision" \
		$PNGDIFF xh/frame_0001.png xp/frame_0001.png --max-diff 64 --max-frac 0.02
	run render s/job.json --frames 4 -n x/rgb.exr -o xr --progress none
	# (the PNG's antialiased edge had partial alpha; here it is all covered)
	check "plain R,G,B channels without alpha: foreground where |n| > 0.5" \
		$PNGDIFF xr/frame_0001.png xp/frame_0001.png --max-diff 255 --max-frac 0.012
	# a DirectX-style map: it renders, with a warning naming guide.y
	"$EXRGEN" s/normals.png x/dx.exr --flip-y
	run render s/job.json --frames 2 -n x/dx.exr -o xd --progress none
	check "a map that looks DirectX-style warns, naming guide.y" \
		sh -c "test $rc = 0 && grep -q 'warning: x/dx.exr: .*set guide.y to down' '$T/err'"
	run render s/job.json --frames 4 -n x/dx.exr --normal-y down -o xd2 --progress none
	check "... and --normal-y down renders it like the original, silently" \
		sh -c "test $rc = 0 -a ! -s '$T/err' && $PNGDIFF xd2/frame_0001.png xp/frame_0001.png >/dev/null"
	# a Blender-numbered sequence (frames 101..103) with its position passes
	for i in 0 1 2; do
		"$EXRGEN" s/normals_00$i.png "x/render_010$((i + 1)).exr" --position
	done
	run render -e s/exemplar.png -n "x/render_%04d.exr" --position "x/render_%04d.exr" \
		-o xs --progress plain
	check "-n render_%04d.exr starts at the lowest number present (0101)" \
		sh -c "test $rc = 0 && test \$(grep -c '^Saved: ' '$T/out') = 3"
	check "... their base is the PNG sequence's (the lighting follows the normals)" \
		sh -c "$LITBLIT render -e s/exemplar.png -n 'x/render_%04d.exr' --position 'x/render_%04d.exr' --sigma 0 --mode litsphere -o xsl --progress none && $LITBLIT render -e s/exemplar.png -n 's/normals_%03d.png' --mode litsphere -o xsp --progress none && $PNGDIFF xsl/frame_0002.png xsp/frame_0002.png >/dev/null"
	run render -e s/exemplar.png -n "x/render_%04d.exr" --position "x/render_%04d.exr" \
		--range 2 -o xs2 --progress none
	check "... with positions, --range 2 alone gives frame 2's bytes (the clusters' cubes come from frame 0)" \
		sh -c "test $rc = 0 && cmp -s xs/frame_0002.png xs2/frame_0002.png"
	run render -e s/exemplar.png -n "x/render_%04d.exr" --position "x/render_%04d.exr" \
		--layers labels -o xsl2 --progress none
	run render -e s/exemplar.png -n "x/render_%04d.exr" --layers labels -o xsl3 --progress none
	check "... and the position pass changes the clustering (clusters on the surface)" \
		sh -c "test $rc = 0 && ! cmp -s xsl2/labels_0001.png xsl3/labels_0001.png"
	expect 2 "guide.position: the pass is 512x512, the normal map 96x96" "a position pass of another size" \
		render -e s/exemplar.png -n x/view.exr --position demo/sample/normals.png -o xe5
	# an error of the core that names its field by id, not by path (the
	# surface clustering's cubes: frame 1's positions spread 1000 times
	# as far as frame 0's, whose box the cubes are fitted to): the CLI
	# names the field; the passes are OpenImageIO's RGBA float EXRs
	if /usr/bin/python3 -c 'import OpenImageIO, numpy' 2>/dev/null; then
		/usr/bin/python3 - s/normals_000.png s/normals_001.png x/spread_0.exr x/spread_1.exr <<'EOF_PY'
import sys
import numpy as np
import OpenImageIO as oiio

for i, scale in ((0, 0.001), (1, 1.0)):
    alpha = oiio.ImageBuf(sys.argv[1 + i]).get_pixels(oiio.FLOAT)[:, :, 3]
    h, w = alpha.shape
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    pos = np.stack([0.1 + x / w, 0.1 + y / h, 0.1 + (x + y) / (w + h), alpha], -1)
    pos[:, :, :3] *= scale
    out = oiio.ImageOutput.create(sys.argv[3 + i])
    out.open(sys.argv[3 + i], oiio.ImageSpec(w, h, 4, oiio.FLOAT))
    out.write_image(pos.astype(np.float32))
    out.close()
EOF_PY
		expect 2 "litblit: frame 1: guide.position: the positions spread over more than 4194304 cubes of the clustering (frame 0's box does not fit this frame)" \
			"a core error by field id names the field (guide.position), once" \
			render -e s/exemplar.png -n s/normals_000.png -n s/normals_001.png \
			--position x/spread_0.exr --position x/spread_1.exr -o xe6 --progress none
		check "... on one line, the field named once" \
			test "$(grep -c 'guide.position' "$T/err")" = 1 -a "$(grep -c 'guide.position: guide.position' "$T/err")" = 0
	else
		n=$((n + 1))
		echo "ok $n - a core error by field id names the field # SKIP /usr/bin/python3 has no OpenImageIO or numpy (python3-openimageio, python3-numpy)"
	fi
	run render -e s/exemplar.png -n x/view.exr --space world --camera cam.json --dump-job
	check "--dump-job writes the guide object" \
		sh -c "grep -q '\"space\": \"world\"' '$T/out' && grep -q '\"camera\": \[' '$T/out'"
else
	fail "\$EXRGEN names tests/exrgen"
fi

# ---- preview: one frame, small ------------------------------------------------
run preview s/job.json --frame 3 --size 48 -o pv.png
check "preview writes a 48x48 RGBA PNG of frame 3" \
	test "$rc $(png_header pv.png)" = "0 48x48 depth 8 type 6"
run preview s/job.json --frame 5 --size 48 -o pv5.png
check "... and frame 5 is another picture (the light moved)" \
	sh -c "test $rc = 0 && ! cmp -s pv.png pv5.png"
expect 2 "--size: must be an integer in 16..512" "a preview size over 512" \
	preview s/job.json --size 1000
expect 2 "--frame: 32 is outside the job's frames 0..31" "a preview frame past the job's" \
	preview s/job.json --frame 32
expect 2 "exemplar: required (give -e FILE" "preview without a job or -e" preview
# preview takes render's job flags: -e/-n instead of a job file, overrides
run preview -e s/exemplar.png -n s/normals.png --frame 3 --size 48 -o pv-en.png
check "preview -e -n: exit 0, the same bytes as the job file's frame 3" \
	sh -c "test $rc = 0 && cmp -s pv.png pv-en.png"
run preview s/job.json --phi 60 --frame 3 --size 48 -o pv-phi.png
check "preview JOB --phi 60: exit 0, another picture than the job's" \
	sh -c "test $rc = 0 && test -s pv-phi.png && ! cmp -s pv.png pv-phi.png"
expect 2 "normals: required (give -n FILE" "preview -e without -n" \
	preview -e s/exemplar.png
expect 2 "preview: unknown option '--range'" "preview refuses render's --range" \
	preview s/job.json --range 3

# ---- render failures: exit 1 ---------------------------------------------------
expect 1 "/proc/litblit-x" "output folder that cannot be created" \
	render s/job.json --frames 2 -o /proc/litblit-x
# ---- an output folder that is a file: a usage error (2) naming it ---------------
: >afile
expect 2 "output folder 'afile': is a file, not a folder" \
	"an output folder that is a file" render s/job.json --frames 2 -o afile
expect 2 "output folder 'afile/sub': 'afile' is a file, not a folder" \
	"an output folder under a regular file" render s/job.json --frames 2 -o afile/sub
check "... and the file is left as it was" test -f afile -a ! -s afile

echo "1..$n"
if [ "$failed" -ne 0 ]; then
	echo "# $failed of $n checks failed"
	exit 1
fi
echo "# all $n checks passed"
exit 0
