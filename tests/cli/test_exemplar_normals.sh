#!/bin/sh
# Whether the frames of an exemplar with its own normal map (issue 25) are
# right, from the CLI: the sample's lit sphere with its own sphere normals
# (written here by OpenImageIO, 16-bit RGBA) as --exemplar-normals renders
# the sphere path's frames within a mean of 1 level (8-bit), in all three
# modes, without a coverage warning, the same bytes on one thread, on all
# and for a range; and a painted frame (the sphere
# path's render of the sample's character) with that character's normal
# map as its guide, rendered onto the same map at alpha 1, gives the
# painting back (PSNR >= 30 dB on the covered pixels). The inputs' formats
# and errors are tests/cli/test_exemplar_inputs.sh's. Skipped (77)
# without the binary or Debian's python3 with python3-openimageio and
# python3-numpy.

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

T=$(mktemp -d "${TMPDIR:-/tmp}/litblit-exnormals.XXXXXX") || exit 1
trap 'rm -rf "$T"' EXIT
cd "$T" || exit 1

# The helper: `sphere EXEMPLAR OUT` writes the analytic normals of the
# lit sphere inscribed in EXEMPLAR's frame (16-bit RGBA, alpha 1 on the
# disc); `diff A B` prints the mean |A - B| over the RGB of the pixels
# both cover, in 8-bit levels (their alpha must agree); `psnr A B` the
# PSNR of B against A on A's fully covered pixels.
cat >helper.py <<'EOF'
import sys
import numpy as np
import OpenImageIO as oiio

def read(path):
    buf = oiio.ImageBuf(path)
    a = buf.get_pixels(oiio.FLOAT)
    if a is None or a.size == 0:
        sys.exit("cannot read " + path)
    return np.asarray(a, dtype=np.float64)

cmd = sys.argv[1]
if cmd == "sphere":
    ex = read(sys.argv[2])
    h, w = ex.shape[:2]
    x = (np.arange(w) + 0.5) / w * 2 - 1
    y = 1 - (np.arange(h) + 0.5) / h * 2
    nx, ny = np.meshgrid(x, y)
    d2 = nx * nx + ny * ny
    inside = d2 < 1
    nz = np.sqrt(np.clip(1 - d2, 0, 1))
    img = np.zeros((h, w, 4))
    img[..., 0] = nx * 0.5 + 0.5
    img[..., 1] = ny * 0.5 + 0.5
    img[..., 2] = nz * 0.5 + 0.5
    img[..., 3] = 1
    img[~inside] = 0
    out = oiio.ImageOutput.create(sys.argv[3])
    spec = oiio.ImageSpec(w, h, 4, oiio.UINT16)
    if not out.open(sys.argv[3], spec) or not out.write_image(img.astype(np.float32)):
        sys.exit("cannot write " + sys.argv[3])
    out.close()
else:
    a = np.round(read(sys.argv[2]) * 255)
    b = np.round(read(sys.argv[3]) * 255)
    if a.shape != b.shape:
        sys.exit("sizes differ: %s %s" % (a.shape, b.shape))
    if cmd == "diff":
        if (a[..., 3] != b[..., 3]).any():
            sys.exit("the alpha differs")
        m = a[..., 3] > 0
        print("%.3f" % np.abs(a[m][:, :3] - b[m][:, :3]).mean())
    else:
        m = a[..., 3] == 255
        mse = ((a[m][:, :3] - b[m][:, :3]) ** 2).mean()
        print("%.1f" % (10 * np.log10(255.0 ** 2 / max(mse, 1e-12))))
EOF

# below LIMIT: the number in the file `value` is at most (le) or at least
# (ge) LIMIT.
within() {
	"$PY" -c 'import sys; v = float(open("value").read()); sys.exit(0 if (v <= float(sys.argv[2]) if sys.argv[1] == "le" else v >= float(sys.argv[2])) else 1)' "$1" "$2"
}

run sample -o s --size 96
check "the sample is written" test "$rc" = 0
"$PY" helper.py sphere s/exemplar.png sphere.png
check "the sphere's normals are written" test -s sphere.png

for mode in multilayer litsphere styleblit; do
	run render s/job.json -o "a_$mode" --mode "$mode" --frames 3
	ra=$rc
	run render s/job.json -o "b_$mode" --mode "$mode" --frames 3 \
		--exemplar-normals sphere.png
	check "$mode: both render" test "$ra" = 0 -a "$rc" = 0
	if grep -qF "the exemplar shows" "$T/err"; then
		fail "$mode: the sphere's normals give no coverage warning"
	else
		pass "$mode: the sphere's normals give no coverage warning"
	fi
	for f in 0000 0002; do
		if "$PY" helper.py diff "a_$mode/frame_$f.png" "b_$mode/frame_$f.png" >value; then
			echo "# $mode frame $f: mean |diff| $(cat value) levels"
			check "$mode frame $f: within 1 level of the sphere path" within le 1.0
		else
			fail "$mode frame $f: comparable to the sphere path"
		fi
	done
done

# the same bytes whatever the thread count and the range
run render s/job.json -o t1 --mode multilayer --frames 3 --threads 1 \
	--exemplar-normals sphere.png
run2=$rc
run render s/job.json -o r12 --mode multilayer --frames 3 --range 1-2 \
	--exemplar-normals sphere.png
same=yes
for f in 0000 0001 0002; do
	cmp -s "t1/frame_$f.png" "b_multilayer/frame_$f.png" || same=no
	[ "$f" = 0000 ] || cmp -s "r12/frame_$f.png" "b_multilayer/frame_$f.png" || same=no
done
check "frames are the same bytes on 1 thread, on all and for a range" \
	test "$run2" = 0 -a "$rc" = 0 -a "$same" = yes

# the painted frame: the sphere path's frame 1 of 3, lit from the front,
# the map as it is (phi 0)
cp a_multilayer/frame_0001.png painted.png
for sampling in nearest bilinear; do
	run render -e painted.png --exemplar-normals s/normals.png -n s/normals.png \
		-o "self_$sampling" --frames 1 --phi 0:0 --alpha 1 --sampling "$sampling"
	check "self-reconstruction ($sampling) renders" test "$rc" = 0
	if "$PY" helper.py psnr painted.png "self_$sampling/frame_0000.png" >value; then
		echo "# self-reconstruction ($sampling): PSNR $(cat value) dB"
		check "self-reconstruction ($sampling): PSNR >= 30 dB" within ge 30
	else
		fail "self-reconstruction ($sampling): comparable to the painting"
	fi
done

echo "1..$n"
[ "$failed" = 0 ]
