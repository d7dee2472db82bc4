#!/bin/sh
# Animation exports end to end: `litblit render --animation` and `litblit
# encode` in every format, each file decoded by decoders that are not
# litblit's (ffprobe and ffmpeg from Debian's ffmpeg, webpmux from webp,
# Pillow from python3-pil; tests/cli/check_anim.py compares them with the
# PNG frames), then the refusals and their messages. Run by `make check`
# with $LITBLIT set; a missing decoder fails the test, naming its package
# (scripts/run check installs them).

if [ -z "$LITBLIT" ] || [ ! -x "$LITBLIT" ]; then
	echo "skip: \$LITBLIT is not set to the litblit binary"
	exit 77
fi
src=${top_srcdir:-$(cd "$(dirname "$0")/../.." && pwd)}
checker=$src/tests/cli/check_anim.py
# Debian's python3 (with python3-pil), not another on PATH
PY=/usr/bin/python3
[ -x "$PY" ] || PY=python3

missing=""
command -v ffprobe >/dev/null 2>&1 || missing="$missing ffmpeg(ffprobe)"
command -v ffmpeg >/dev/null 2>&1 || missing="$missing ffmpeg"
command -v webpmux >/dev/null 2>&1 || missing="$missing webp(webpmux)"
"$PY" -c 'import PIL' >/dev/null 2>&1 || missing="$missing python3-pil"
if [ -n "$missing" ]; then
	echo "not ok 1 - the decoders this test needs are missing: install the Debian packages$missing (scripts/run check installs them)"
	echo "1..1"
	exit 1
fi

# the TAP harness: pass, fail, check, run, expect
# (sourced before the cd into $T: $0 may be relative)
. "${top_srcdir:-$(cd "$(dirname "$0")/../.." && pwd)}/tests/cli/harness.sh"

T=$(mktemp -d "${TMPDIR:-/tmp}/litblit-anim.XXXXXX") || exit 1
trap 'rm -rf "$T"' EXIT
cd "$T" || exit 1


# decoded DESCRIPTION FORMAT FILE FRAMEDIR ARGS...: the independent
# decoders agree with the PNG frames (check_anim.py prints what it saw).
decoded() {
	d=$1
	shift
	"$PY" "$checker" "$@" >"$T/out" 2>"$T/err"
	rc=$?
	if [ "$rc" = 0 ]; then
		sed -n 's/^# /#   /p' "$T/out"
		pass "$d"
	else
		fail "$d"
	fi
}

# ---- the sample job: render --animation, then encode the folder ------------
"$LITBLIT" sample --size 256 -o s >/dev/null 2>&1 || { echo "Bail out! litblit sample failed"; exit 1; }
run render s/job.json --frames 8 -o fr --progress none --animation fr/anim.webp
check "render --animation writes the frames and the WebP" \
	test "$rc" = 0 -a -f fr/frame_0007.png -a -s fr/anim.webp
check "render --animation says what it wrote" \
	grep -qF "8 frames, 256x256 at 24 fps -> 'fr/anim.webp' (webp)" "$T/out"
decoded "webp: 8 lossless frames equal to the PNGs, 24 fps, loop forever" \
	webp fr/anim.webp fr --frames 8 --fps 24
for f in mp4 webm gif; do
	run encode fr -o "fr/anim.$f"
	check "encode fr -o anim.$f" test "$rc" = 0 -a -s "fr/anim.$f"
done
decoded "mp4: H.264 yuv420p, 8 frames at 24 fps, >= 30 dB of the PNGs on white" \
	mp4 fr/anim.mp4 fr --frames 8 --fps 24 --min-psnr 30 --max-psnr 20
decoded "webm: VP9 with alpha (yuva420p), 8 frames, alpha and colour kept" \
	webm fr/anim.webm fr --frames 8 --fps 24 --min-psnr 28
decoded "gif: one palette, transparency, delays adding up, loop forever" \
	gif fr/anim.gif fr --frames 8 --fps 24 --min-psnr 25
run encode fr -o fr/black.mp4 --background 000000 --quality 80
decoded "mp4 --background 000000 --quality 80: on black, not on white" \
	mp4 fr/black.mp4 fr --frames 8 --fps 24 --background 000000 \
	--min-psnr 30 --max-psnr 20
check "render leaves no temporary file beside the animation" \
	test -z "$(find fr -name '.anim*')"

# ---- a fractional fps from the folder's job.json ---------------------------
"$LITBLIT" render s/job.json --frames 8 --fps 23.976 --dump-job >fr/job.json
run encode fr -o ntsc.mp4
check "encode reads the fps of DIR/job.json" grep -qF "at 23.976 fps" "$T/out"
decoded "mp4 at 23.976 fps: 2997/125, 8 frames, 0.334 s" \
	mp4 ntsc.mp4 fr --frames 8 --fps 23.976 --min-psnr 30
run encode fr -o ntsc.webp
decoded "webp at 23.976 fps: 41/42 ms durations adding up to 334 ms" \
	webp ntsc.webp fr --frames 8 --fps 23.976
run encode fr -o f12.gif --fps 12.5
decoded "--fps 12.5 over job.json: GIF delays of 80 ms" \
	gif f12.gif fr --frames 8 --fps 12.5 --min-psnr 25
rm fr/job.json

# ---- moving alpha, odd size, frames numbered from 1 --------------------------
# a disc moving over transparency and a band of partial alpha, 33 x 21
mkdir mov
"$PY" - <<'EOF' || { echo "Bail out! cannot make the test frames"; exit 1; }
from PIL import Image, ImageDraw
for i in range(6):
    im = Image.new("RGBA", (33, 21), (0, 0, 0, 0))
    d = ImageDraw.Draw(im)
    x = 3 + 4 * i
    d.ellipse((x, 4, x + 10, 14), fill=(200, 40 + 30 * i, 30, 255))
    d.rectangle((0, 17, 32, 20), fill=(20, 90, 220, 100 + 20 * i))
    im.putpixel((32, 0), (255, 255, 0, 255))
    im.save("mov/frame_%04d.png" % (i + 1))
EOF
for f in webp mp4 webm gif; do
	run encode mov -o "mov.$f" --fps 10
	check "encode frames 1..6 of 33x21 to $f" test "$rc" = 0
done
decoded "webp: moving alpha kept pixel for pixel at 33x21" \
	webp mov.webp mov --frames 6 --fps 10 --first 1
decoded "gif: no trail where the disc was (transparency per frame)" \
	gif mov.gif mov --frames 6 --fps 10 --first 1 --min-psnr 25
# (hard saturated edges on a frame this small lose ~6 dB to 4:2:0 chroma)
decoded "webm: 33x21 padded to 34x22, alpha follows the disc" \
	webm mov.webm mov --frames 6 --fps 10 --first 1 --min-psnr 20
decoded "mp4: 33x21 padded to 34x22, composited on white" \
	mp4 mov.mp4 mov --frames 6 --fps 10 --first 1 --min-psnr 20 --max-psnr 10

# ---- layers other than final ------------------------------------------------
run render s/job.json --frames 3 -o lay --layers base,detail --progress none
run encode lay -o lay.webp
check "a folder without final frames: says which layers it has" \
	grep -qF "has no frame_NNNN.png frames (the final layer); it has frames of: base, detail (pick one with --layer)" err
run encode lay -o lay.webp --layer detail
check "encode --layer detail" test "$rc" = 0 -a -s lay.webp
mkdir -p ldet
for i in 0 1 2; do cp "lay/detail_000$i.png" "ldet/frame_000$i.png"; done
decoded "--layer detail encodes the detail frames" webp lay.webp ldet --frames 3 --fps 24

# ---- refusals: exit 2, nothing written ------------------------------------------
cp -r fr gap
rm gap/frame_0003.png
echo old >gap.webp
expect 2 "frame 3 is missing (frame_0003.png, between 'frame_0002.png' and 'frame_0004.png')" \
	"a gap in the frames names the missing one" encode gap -o gap.webp
check "a failed encode leaves the old file as it was" grep -qx old gap.webp
check "a failed encode leaves no temporary file" test -z "$(find . -maxdepth 1 -name '.gap*')"
mkdir empty
expect 2 "'empty' has no frame_NNNN.png frames" "an empty folder" encode empty -o e.webp
expect 2 "cannot read folder 'nowhere'" "a folder that does not exist" encode nowhere -o e.webp
expect 2 "unknown animation format 'avi' (.webp, .mp4, .webm, .gif)" \
	"an unknown extension" encode fr -o anim.avi
expect 2 "no file extension" "no extension" encode fr -o anim
expect 2 "-o FILE is required" "no -o" encode fr
expect 2 "the folder of frames is required" "no folder" encode -o a.webp
expect 2 "fps: must be a number in 0.1..240" "--fps 0" encode fr -o a.webp --fps 0
expect 2 "--quality: must be an integer in 0..100, not '101'" "--quality 101" \
	encode fr -o a.mp4 --quality 101
expect 2 "--background: expected a colour RRGGBB in hex" "--background 12345" \
	encode fr -o a.mp4 --background 12345
expect 2 "--layer: unknown layer 'albedo'" "--layer albedo" encode fr -o a.webp --layer albedo
expect 2 "gif: at most 50 fps" "GIF above 50 fps" encode fr -o a.gif --fps 60
mkdir sizes
cp fr/frame_0000.png sizes/frame_0000.png
cp mov/frame_0001.png sizes/frame_0001.png
expect 2 "every frame of an animation has one size" "frames of two sizes" \
	encode sizes -o s.webp
mkdir bad
cp fr/frame_0000.png bad/frame_0000.png
echo "not a png" >bad/frame_0001.png
expect 2 "bad/frame_0001.png" "a corrupt frame is named" encode bad -o b.webp
mkdir badjob
cp fr/frame_0000.png badjob/
echo '{"fps": 0}' >badjob/job.json
expect 2 "badjob/job.json: fps: must be a number in 0.1..240 (give --fps to not read it)" \
	"a bad job.json in the folder is named" encode badjob -o b.webp
run encode badjob -o b.webp --fps 5
check "--fps does not read job.json" test "$rc" = 0
expect 2 "--animation: not with --range" "render --animation with --range" \
	render s/job.json --frames 8 --range 0-3 -o r --animation r.webp
check "--animation with --range renders nothing" test ! -e r
expect 2 "unknown animation format 'png'" "render --animation x.png" \
	render s/job.json --frames 2 -o r --animation r.png
expect 2 "--quality: only with --animation FILE" "render --quality without --animation" \
	render s/job.json --frames 2 -o r --quality 50
expect 2 "is made of the final layer, which --layers leaves out" \
	"render --animation without the final layer" \
	render s/job.json --frames 2 -o r --layers base --animation r.webp
run render --help
check "render --help lists --animation, --quality, --background" \
	sh -c 'grep -q -- "--animation FILE" "$1" && grep -q -- "--quality Q" "$1" && grep -q -- "--background RRGGBB" "$1"' sh "$T/out"
run encode --help
check "encode --help" sh -c 'test "$1" = 0 && grep -q "Usage: litblit encode DIR -o OUT" "$2"' sh "$rc" "$T/out"
run --help
check "litblit --help lists encode" grep -q "encode DIR -o OUT" "$T/out"

# ---- frames that are not regular files (issue 23): refused, never waited on --
# a FIFO named like a frame would block the open; a symbolic link to
# /dev/zero would be read without end (old code: a hang, 1 GiB read)
mkdir fifo lnk
cp fr/frame_0000.png fifo/frame_0000.png
mkfifo fifo/frame_0001.png
cp fr/frame_0000.png lnk/frame_0000.png
ln -s /dev/zero lnk/frame_0001.png
for case in "fifo:is a FIFO, not a regular file" \
	    "lnk:is a symbolic link: frames are read as regular files only"; do
	dir=${case%%:*} msg=${case#*:}
	timeout 60 "$LITBLIT" encode "$dir" -o "$dir.webp" >"$T/out" 2>"$T/err"
	rc=$?
	if [ "$rc" = 2 ] && grep -qF -- "$dir/frame_0001.png' $msg" "$T/err" &&
	   [ ! -e "$dir.webp" ]; then
		pass "encode $dir/: refused at once (exit 2, \"$msg\")"
	else
		echo "#   exit $rc (124: it hung), wanted 2 and \"$msg\" on stderr"
		fail "encode $dir/: a frame that is not a regular file"
	fi
done

# ---- write failures: exit 1 --------------------------------------------------
expect 1 "cannot write /proc/litblit-x.webp" "an unwritable output" \
	encode fr -o /proc/litblit-x.webp

echo "1..$n"
if [ "$failed" -ne 0 ]; then
	echo "# $failed of $n checks failed"
	exit 1
fi
echo "# all $n checks passed"
exit 0
