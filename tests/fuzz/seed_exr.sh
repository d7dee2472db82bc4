#!/bin/sh
# Write the seed inputs of fuzz_exr: OpenEXR files made by OpenEXRCore
# (tests/exrgen, from `litblit sample` maps) in every storage, type and
# compression it writes, laid out as Blender and other packages lay them
# out, and damaged copies of them (truncated, bytes flipped, header only,
# data after the last chunk); and files over lb_exr's limits (exrgen --bomb).
#
#   tests/fuzz/seed_exr.sh BUILDDIR [OUTDIR]
#
# OUTDIR defaults to tests/fuzz/corpus/exr beside this script. The same
# files on every run for the same OpenEXR version.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
build=${1:?usage: seed_exr.sh BUILDDIR [OUTDIR]}
out=${2:-$here/corpus/exr}
gen=$build/tests/exrgen
T=$(mktemp -d "${TMPDIR:-/tmp}/lbseed.XXXXXX")
trap 'rm -rf "$T"' EXIT
mkdir -p "$out"
"$build/litblit" sample -o "$T/s" --size 16 --frames 1 >/dev/null
m=$T/s/normals.png
n=0
seed() {
	name=$1
	shift
	"$gen" "$m" "$out/seed-$name.exr" "$@"
	n=$((n + 1))
}
for c in none rle zips zip piz pxr24 b44 b44a; do
	seed "blender-$c" --compression "$c"
	seed "blender-$c-half-tiled" --compression "$c" --half --tiled
done
seed rgb-noalpha --layer "" --alpha none
# plain R, G, B, A in half: the layout most writers use (issue 22)
seed rgba-half --layer "" --alpha A --half
seed rgba-half-tiled --layer "" --alpha A --half --tiled --compression piz
seed n-layer --layer N --alpha N.A
seed normal-layer --layer Normal --alpha A --half
seed packed --packed
seed dx --flip-y
seed position --position --half
seed window --data-window 3,2,12,13
seed split --split --compression piz
seed split-window-tiled --split --tiled --data-window 0,4,15,11
echo '[[0,-2,0,3],[2,0,0,4],[0,0,2,5],[0,0,0,1]]' >"$T/cam.json"
seed world --camera "$T/cam.json"
# over the limits per chunk and per part (issue 23): small files that
# claim big chunks, a chunk too short for its size, too many samples or
# channels
for b in tile-side tile lines ratio samples channels; do
	"$gen" --bomb "$b" "$out/seed-bomb-$b.exr"
	n=$((n + 1))
done
# damaged copies of two of them
python3 - "$out" <<'PY'
import os, sys
out = sys.argv[1]
for src in ("seed-blender-zip", "seed-split-window-tiled"):
    with open(os.path.join(out, src + ".exr"), "rb") as f:
        b = f.read()
    def put(tag, data):
        with open(os.path.join(out, "%s-%s.exr" % (src, tag)), "wb") as f:
            f.write(data)
    put("cut-half", b[:len(b) // 2])
    put("header-only", b[:400])
    flip = bytearray(b)
    for i in range(len(b) - 120, len(b) - 60):
        flip[i] ^= 0x5a
    put("flipped", bytes(flip))
    big = bytearray(b)
    for i in range(len(b) // 3, len(b) // 3 + 8):
        big[i] = 0xff
    put("offsets", bytes(big))
    # what a store would keep beside the pixels
    put("trailing", b + b"x" * 4096)
PY
echo "wrote $n seeds and their damaged copies to $out"
