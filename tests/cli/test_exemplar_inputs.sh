#!/bin/sh
# The exemplar's own normal map (issue 25) from the CLI's side: each input
# format of exemplar_normals (8- and 16-bit PNG, and an EXR with named
# layers written by OpenImageIO), its path relative to the job file, the
# exemplar_guide conventions and flags, and what is refused or warned
# about: a map of another size than the exemplar (exit 2, both sizes), a
# picture that is no normal map (exit 2), a file that is not there,
# exemplar_guide without exemplar_normals, a map whose y is read the wrong
# way (a warning naming exemplar_guide.y), and a painting that shows only
# part of the normals the frame needs (the coverage warning); the output
# folder's manifest knows the map by its bytes. Whether the
# frames are right (the sphere path's equivalence, self-reconstruction) is
# tests/cli/test_exemplar_normals.sh's. Skipped (77) without the binary or
# Debian's python3 with python3-openimageio and python3-numpy.

if [ -z "$LITBLIT" ] || [ ! -x "$LITBLIT" ]; then
	echo "skip: \$LITBLIT is not set to the litblit binary"
	exit 77
fi
PY=/usr/bin/python3
[ -x "$PY" ] || PY=python3
if ! "$PY" -c 'import OpenImageIO, numpy' >/dev/null 2>&1; then
	echo "skip: $PY lacks OpenImageIO or numpy: install the Debian packages python3-openimageio python3-numpy (scripts/run check installs them)"
	exit 77
fi

top=${top_srcdir:-$(cd "$(dirname "$0")/../.." && pwd)}
. "$top/tests/cli/harness.sh"
GEN="$top/tests/cli/inputs_gen.py"

T=$(mktemp -d "${TMPDIR:-/tmp}/litblit-exinputs.XXXXXX") || exit 1
trap 'rm -rf "$T"' EXIT
cd "$T" || exit 1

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

# no_warning STRING DESCRIPTION: the last run exited 0 and no warning
# line holds STRING.
no_warning() {
	if [ "$rc" = 0 ] && ! grep "warning:" "$T/err" | grep -qF -- "$1"; then
		pass "$2"
	else
		echo "#   exit $rc, wanted 0 and no warning with \"$1\""
		fail "$2"
	fi
}

# same A B: two PNGs differ by at most 1/255 on average.
same() {
	python3 "$GEN" meandiff "$1" "$2" >/dev/null
}

"$LITBLIT" sample -o s --size 96 >/dev/null 2>&1 ||
	{ echo "# litblit sample failed"; exit 1; }

# The exemplar's own normal map, the lit sphere it is (the normals of the
# exemplar's inscribed disc, as core/guide.h's lb_guide_sphere has them),
# in each format, written by OpenImageIO: sphere8.png, sphere16.png,
# sphere.exr (layers Paint.Normal, the sphere, and Other.Normal, the
# sphere turned upside down: the layer flag must pick one), half.png (the
# left half of the disc only, the rest transparent), small.png (64 px)
# and ramp.png (a colour ramp: a picture, not normals).
"$PY" - <<'EOF_PY' || { echo "# making the maps failed"; exit 1; }
import numpy as np
import OpenImageIO as oiio


def sphere(size):
    y, x = np.mgrid[0:size, 0:size].astype(np.float64)
    nx = (x + 0.5) / size * 2 - 1
    ny = 1 - (y + 0.5) / size * 2
    r2 = nx * nx + ny * ny
    inside = r2 < 1
    nz = np.sqrt(np.clip(1 - r2, 0, 1))
    n = np.stack([nx, ny, nz], -1) * inside[..., None]
    return n, inside.astype(np.float64)


def write(path, px, fmt, names=None):
    h, w, c = px.shape
    spec = oiio.ImageSpec(w, h, c, fmt)
    if names is not None:
        spec.channelnames = names
    out = oiio.ImageOutput.create(path)
    if out is None or not out.open(path, spec) or \
            not out.write_image(px.astype(np.float32)) or not out.close():
        raise SystemExit("OpenImageIO cannot write %s: %s" %
                         (path, oiio.geterror()))


n, a = sphere(96)
packed = np.concatenate([(n + 1) / 2 * a[..., None], a[..., None]], -1)
write("sphere8.png", packed, oiio.UINT8)
write("sphere16.png", packed, oiio.UINT16)
flipped = n * np.array([1, -1, 1])
exr = np.concatenate([a[..., None], flipped, n], -1)
write("sphere.exr", exr, oiio.FLOAT,
      ["A", "Other.Normal.X", "Other.Normal.Y", "Other.Normal.Z",
       "Paint.Normal.X", "Paint.Normal.Y", "Paint.Normal.Z"])
half = packed.copy()
half[:, 48:, :] = 0
write("half.png", half, oiio.UINT16)
ns, as_ = sphere(64)
write("small.png", np.concatenate([(ns + 1) / 2 * as_[..., None],
                                   as_[..., None]], -1), oiio.UINT16)
y, x = np.mgrid[0:96, 0:96].astype(np.float64)
ramp = np.stack([0.15 + x / 200, 0.25 + y / 190, np.full_like(x, 0.35)], -1)
write("ramp.png", ramp, oiio.UINT8)
EOF_PY

JOB="s/job.json --frames 2 --progress none"

# --- each format -------------------------------------------------------------
for f in sphere8.png sphere16.png; do
	run render $JOB --exemplar-normals "$f" --layers final,guidance -o "o_$f"
	check "an exemplar normal map as $f renders (exit 0)" \
		test "$rc" = 0 -a -e "o_$f/frame_0001.png"
	no_warning "exemplar_normals" "... with no warning about it"
done
run render $JOB --exemplar-normals sphere.exr --exemplar-exr-layer Paint.Normal \
	--layers final,guidance -o o_exr
check "an OpenImageIO EXR, its layer named by --exemplar-exr-layer, renders (exit 0)" \
	test "$rc" = 0 -a -e o_exr/frame_0001.png
no_warning "exemplar_normals" "... with no warning about it"
check "the 8-bit PNG renders the 16-bit PNG's frames (mean |diff| <= 1/255)" \
	same o_sphere8.png/frame_0001.png o_sphere16.png/frame_0001.png
check "... and so does the EXR's layer" \
	same o_exr/frame_0001.png o_sphere16.png/frame_0001.png
# the other layer is the sphere upside down: the layer flag is read
run render $JOB --exemplar-normals sphere.exr --exemplar-exr-layer Other.Normal -o o_exr2
warns "exemplar_normals: sphere.exr: the normals' y points into the figure at its silhouette: the map looks DirectX-style; set exemplar_guide.y to down" \
	"the EXR's other layer (y upside down) is read, and warned about naming exemplar_guide.y"
check "... and renders other frames than the right layer" \
	sh -c "test $rc = 0 && ! cmp -s o_exr2/frame_0001.png o_exr/frame_0001.png"
run render $JOB --exemplar-normals sphere.exr --exemplar-exr-layer Other.Normal \
	--exemplar-normal-y down -o o_exr3
no_warning "exemplar_normals" "--exemplar-normal-y down reads that layer the right way up: no warning"
check "... and its frames are the right layer's" \
	same o_exr3/frame_0001.png o_exr/frame_0001.png
expect 2 'exemplar_normals: sphere.exr: no layer "Nope" (layers: A, Other.Normal, Paint.Normal)' \
	"a missing EXR layer lists the layers, naming exemplar_normals" \
	render $JOB --exemplar-normals sphere.exr --exemplar-exr-layer Nope -o o_err

# --- the job file ----------------------------------------------------------------
mkdir job
cp s/exemplar.png s/normals.png job/
cp sphere.exr job/paint.exr
printf '{"exemplar": "exemplar.png", "normals": "normals.png", "frames": 2, "layers": ["final", "guidance"],\n "exemplar_normals": "paint.exr", "exemplar_guide": {"layer": "Paint.Normal", "y": "up"}}\n' >job/job.json
run render job/job.json -o o_job --progress none
check "a job file's exemplar_normals is relative to the job file, exemplar_guide.layer read" \
	test "$rc" = 0 -a -e o_job/frame_0001.png
check "... the frames of --exemplar-normals with --exemplar-exr-layer" \
	same o_job/frame_0001.png o_exr/frame_0001.png
run render job/job.json --dump-job
dump_ok() {
	test "$rc" = 0 && tr -s ' \n' '  ' <out >dump.txt &&
		grep -qF '"exemplar_normals": "job/paint.exr"' dump.txt &&
		grep -qF '"exemplar_guide": { "space": "view", "y": "up", "z": "toward", "encoding": "auto", "alpha": "auto", "layer": "Paint.Normal" }' dump.txt
}
check "--dump-job writes exemplar_normals and exemplar_guide" dump_ok
run render s/job.json --dump-job
check "... and neither for a job without exemplar_normals" \
	sh -c "test $rc = 0 && ! grep -q exemplar_normals '$T/out' && ! grep -q exemplar_guide '$T/out'"

# the output folder's manifest knows the map by its bytes, not its path:
# the same bytes elsewhere are the same job (its frames skipped), other
# bytes under the same name another job (refused)
mkdir m
cp sphere16.png m/paint.png
run render $JOB --exemplar-normals m/paint.png -o o_man
cp sphere16.png m/elsewhere.png
run render $JOB --exemplar-normals m/elsewhere.png -o o_man
check "the same exemplar normal map at another path is the same job: its frames are skipped" \
	sh -c "test $rc = 0 && ! grep -q Saved: '$T/out'"
cp half.png m/paint.png
expect 2 "its frames belong to another job (exemplar_normals differs)" \
	"another exemplar normal map under the same name is another job (the folder is refused)" \
	render $JOB --exemplar-normals m/paint.png -o o_man
expect 2 "its frames belong to another job (exemplar_guide differs)" \
	"... and so is the job without it" render $JOB -o o_man

# --- refused: exit 2 -------------------------------------------------------------
expect 2 "exemplar_normals: small.png: is 64x64, the exemplar is 96x96" \
	"a map of another size than the exemplar names the field and both sizes" \
	render $JOB --exemplar-normals small.png -o o_small
check "... and writes no output folder" test ! -e o_small
expect 2 "exemplar_normals: ramp.png: " \
	"a picture that is no normal map is refused naming the field and the file" \
	render $JOB --exemplar-normals ramp.png -o o_ramp
check "... saying what was found and which key to check" \
	grep -qF "of its covered pixels decode to vectors whose length is off 1 by more than 0.1 (a normal map has unit normals, at most 20 % off): it looks like a photograph or an exemplar, not a normal map (check the inputs, exemplar_guide.encoding)" "$T/err"
check "... and writes no output folder" test ! -e o_ramp
expect 2 "exemplar_normals: cannot open nope.png: No such file or directory" \
	"a missing exemplar normal map names the field and the file" \
	render $JOB --exemplar-normals nope.png -o o_nope
printf '{"exemplar": "exemplar.png", "normals": "normals.png", "exemplar_guide": {"y": "down"}}\n' >s/guide_only.json
expect 2 "s/guide_only.json: exemplar_guide: only with exemplar_normals (the exemplar's own normal map, which it describes)" \
	"exemplar_guide without exemplar_normals is refused, naming it" \
	render s/guide_only.json -o o_guide
expect 2 "exemplar_guide: only with exemplar_normals" \
	"... and so are the --exemplar-* flags without --exemplar-normals" \
	render $JOB --exemplar-normal-y down -o o_guide
expect 2 "exemplar_guide.camera: a world-space exemplar normal map needs its camera's 4x4 camera-to-world matrix" \
	"--exemplar-space world needs --exemplar-camera" \
	render $JOB --exemplar-normals sphere16.png --exemplar-space world -o o_guide
echo '[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]' >cam.json
run render $JOB --exemplar-normals sphere16.png --exemplar-space world \
	--exemplar-camera cam.json -o o_world
check "... and renders with it (an identity camera: the view-space frames)" \
	sh -c "test $rc = 0 && python3 '$GEN' meandiff o_world/frame_0001.png o_sphere16.png/frame_0001.png >/dev/null"
echo '[[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]]' >cams.json
expect 2 "--exemplar-camera: cams.json: exemplar_guide.camera: must be a 4x4 camera-to-world matrix as 4 rows of 4 numbers" \
	"--exemplar-camera takes one matrix, not a list" \
	render $JOB --exemplar-normals sphere16.png --exemplar-space world \
	--exemplar-camera cams.json -o o_guide
check "refusals write no output folder" test ! -e o_guide -a ! -e o_nope

# --- coverage ------------------------------------------------------------------
run render $JOB --exemplar-normals half.png -o o_half
cov_ok() {
	test "$rc" = 0 &&
		grep "warning:" "$T/err" | grep -qE "the exemplar shows [0-9]+ % of the normals frame 0 needs; the rest is filled from the nearest painted normals" &&
		pct=$(grep -oE "the exemplar shows [0-9]+ %" "$T/err" | head -1 | grep -oE "[0-9]+") &&
		echo "#   coverage of half a sphere: $pct %" &&
		test "$pct" -ge 20 -a "$pct" -le 80
}
check "half a sphere's normals: a coverage warning with the share (20..80 %), exit 0" cov_ok
check "... and the frames are written" test -e o_half/frame_0001.png
run render $JOB --exemplar-normals sphere16.png -o o_cov
no_warning "the exemplar shows" "the whole sphere's normals: no coverage warning"
# a sequence: once, for the first frame of the range
run render -e s/exemplar.png -n s/normals.png -n s/normals.png -n s/normals.png \
	--exemplar-normals half.png -o o_seq --progress none
check "a sequence warns once, for frame 0" \
	sh -c "test $rc = 0 && test \$(grep -c 'the exemplar shows' '$T/err') = 1 && grep -q 'of the normals frame 0 needs' '$T/err'"
run render -e s/exemplar.png -n s/normals.png -n s/normals.png -n s/normals.png \
	--exemplar-normals half.png -o o_seq2 --progress none --range 1-2
check "... and for the range's first frame when it starts later (frame 1)" \
	sh -c "test $rc = 0 && test \$(grep -c 'the exemplar shows' '$T/err') = 1 && grep -q 'of the normals frame 1 needs' '$T/err'"

# --- preview --------------------------------------------------------------------
run preview s/job.json --frame 1 --size 48 --exemplar-normals sphere16.png -o pv.png
check "preview takes --exemplar-normals (exit 0, a PNG)" \
	test "$rc" = 0 -a -s pv.png
run preview s/job.json --frame 1 --size 48 --exemplar-normals half.png -o pv_half.png
check "... which changes the picture (half a sphere's normals)" \
	sh -c "test $rc = 0 && ! cmp -s pv.png pv_half.png"
expect 2 "exemplar_normals: small.png: is 64x64, the exemplar is 96x96" \
	"... and refuses a map of another size, as render does" \
	preview s/job.json --exemplar-normals small.png -o pv_small.png
# the coverage warning: render's line, word for word (the inputs at most
# the preview's size: nothing is made smaller, the same share)
run render s/job.json --exemplar-normals half.png -o o_pvcov --progress none
grep "warning: exemplar_normals: the exemplar shows" "$T/err" >cov_render.txt
run preview s/job.json --exemplar-normals half.png -o pv_cov.png
grep "warning: exemplar_normals: the exemplar shows" "$T/err" >cov_preview.txt
echo "#   render:  $(cat cov_render.txt)"
echo "#   preview: $(cat cov_preview.txt)"
check "preview prints render's coverage warning on stderr, the same line (half a sphere)" \
	sh -c "test $rc = 0 && test -s cov_render.txt && cmp -s cov_render.txt cov_preview.txt"
run preview s/job.json --exemplar-normals sphere16.png -o pv_cov2.png
no_warning "the exemplar shows" "... and none for the whole sphere's normals"
run render -e s/exemplar.png -n s/normals.png -n s/normals.png -n s/normals.png \
	--exemplar-normals half.png -o o_pvseq --progress none --range 1-2
grep "warning: exemplar_normals: the exemplar shows" "$T/err" >cov_render1.txt
run preview -e s/exemplar.png -n s/normals.png -n s/normals.png -n s/normals.png \
	--exemplar-normals half.png -o pv_seq.png --frame 1
grep "warning: exemplar_normals: the exemplar shows" "$T/err" >cov_preview1.txt
check "... a sequence's frame 1: render's line for the range from frame 1" \
	sh -c "test $rc = 0 && grep -q 'normals frame 1 needs' cov_render1.txt && cmp -s cov_render1.txt cov_preview1.txt"

echo "1..$n"
[ "$failed" = 0 ]
