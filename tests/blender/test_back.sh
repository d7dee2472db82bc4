#!/bin/sh
# The result back in Blender (etc/blender/litblit_blender.py, issue 26) in
# real Blender: Debian's blender (3.4), Cycles on the CPU, 64 px, 3 frames,
# 8 samples, the sphere scene (tests/blender/scene.py --kind sphere).
#
#   1. --save --load-into vse --animation out.webp, then --save --load-into
#      compositor, then both again (--load-into vse --load-into
#      compositor): each exits 0; the saved .blend, opened by a second
#      blender run (tests/blender/back_check.py), holds one image
#      datablock named after the job (source SEQUENCE, its filepath the
#      first frame, frames 1-3), one sequencer image strip of the three
#      frame files at frame 1 on channel 1, one compositor Image node of
#      that image (frame_duration 3) left of the tree's nodes, whose
#      Render Layers -> Composite link is still there; out.webp is an
#      animated WebP of 3 frames, 64x64 (its RIFF chunks).
#   2. No --out: the frames land in the scene's output path (//render/,
#      relative to the .blend), stdout says so, the datablock is named
#      after that folder; an empty output path is a usage error (exit 2,
#      "required: --out"), rendering nothing.
#   3. --animation out.avi: exit 2 naming --animation, before rendering;
#      --save with --passes-only, --load-into with --paint-frame F alone:
#      exit 2, nothing written;
#      a job whose layers are [guidance] brings back guidance_FFFF.png (the
#      sequence, a strip, a 1-frame animation).
#   3c. The panel (tests/blender/back_ui.py, the Render button's operator
#      in background mode) with Load into Sequencer + Compositor and an
#      Animation .webp, pressed twice: one datablock, strip and node, the
#      strip on channel 2 (section 1's holds channel 1 over frames 1-3),
#      the WebP made, the .blend not saved; an Animation x.avi refused.
#   4. Against a litblitd on loopback, --animation srv.webp is the server's
#      animation of the job (polled until made): an animated WebP of 3
#      frames, 64x64, byte-identical to section 1's (litblit encode here).
#
# Needs $LITBLIT (and $LITBLITD, else the litblitd beside it), curl and
# python3. Installs nothing: skips (77),
# naming it, when blender is missing (scripts/run check installs it).
set -u
here=$(cd "$(dirname "$0")" && pwd)
. "$here/blender_env.sh"
blender_start

if bl "$T/scene.log" --python "$here/scene.py" -- --out "$T/sphere.blend" \
	--kind sphere --size 64 --frames 3 --samples 8 && [ -f "$T/sphere.blend" ]; then
	ok "$(grep '^scene.py: ' "$T/scene.log" | sed 's/^scene.py: //')"
else
	bad "scene.py: the sphere scene"; tail_log "$T/scene.log"; finish
fi
"$LITBLIT" sample -o "$T/in" --size 64 >/dev/null || { bad "litblit sample"; finish; }
EX=$T/in/exemplar.png
echo '{"name": "back-shot", "mode": "litsphere"}' >"$T/job.json"
addon() {	# LOG ARGS...: the headless add-on on the sphere scene
	log=$1; shift
	bl "$log" "$T/sphere.blend" --python "$ADDON" -- --exemplar "$EX" \
		--litblit "$LITBLIT" --samples 8 --job "$T/job.json" "$@"
}

# --- 1. the image sequence, the strip, the node, the animation
echo "# 1. --save --load-into vse|compositor --animation out.webp"
D=$T/out
for r in "vse|--load-into vse --animation $T/out.webp" \
	"compositor|--load-into compositor" \
	"both again|--load-into vse --load-into compositor"; do
	what=${r%%|*} r=${r#*|}
	# shellcheck disable=SC2086  # $r: the arguments
	addon "$T/t1-$what.log" --out "$D" --save $r
	st=$?
	[ $st -eq 0 ] && grep -q "saved $T/sphere.blend" "$T/t1-$what.log" &&
		grep -q "image sequence 'back-shot'" "$T/t1-$what.log" &&
		ok "$what: exit 0, the .blend saved: $(grep -m1 "image sequence" "$T/t1-$what.log")" ||
		{ bad "$what: exit $st ($r)"; tail_log "$T/t1-$what.log"; }
done
have=$(cd "$D" 2>/dev/null && ls | tr '\n' ' ')
[ "$have" = "frame_0001.png frame_0002.png frame_0003.png " ] &&
	ok "the output folder holds frames 1-3" || bad "the output folder holds '$have'"
bl "$T/t1-check.log" "$T/sphere.blend" --python-exit-code 1 --python "$here/back_check.py" -- \
	blend back-shot "$D" 1 3
tally "$T/t1-check.log"
grep -q '^ok - ' "$T/t1-check.log" || tail_log "$T/t1-check.log"
python3 "$here/back_check.py" webp "$T/out.webp" 3 64 64 >"$T/t1-webp.txt" 2>&1
tally "$T/t1-webp.txt"
grep -q "^litblit_blender: animation $T/out.webp" "$T/t1-vse.log" &&
	ok "stdout names the animation" || bad "stdout does not name the animation $T/out.webp"

# --- 2. no --out: the scene's output path
echo "# 2. no --out: the scene's output path (render.filepath)"
bl "$T/t2.log" "$T/sphere.blend" --python-expr \
	"import bpy; bpy.context.scene.render.filepath = '//render/'" \
	--python "$ADDON" -- --exemplar "$EX" --litblit "$LITBLIT" --samples 8 --frames 2
st=$?
[ $st -eq 0 ] && [ -f "$T/render/frame_0002.png" ] &&
	grep -q "no --out: the frames go to the scene's output folder $T/render " "$T/t2.log" &&
	grep -q "image sequence 'render'" "$T/t2.log" &&
	ok "no --out, output path //render/: exit 0, $T/render/frame_0002.png, said on stdout: '$(grep -m1 'no --out' "$T/t2.log")'" ||
	{ bad "no --out, output path //render/: exit $st"; tail_log "$T/t2.log"; }
bl "$T/t2-empty.log" "$T/sphere.blend" --python-expr \
	"import bpy; bpy.context.scene.render.filepath = ''" \
	--python "$ADDON" -- --exemplar "$EX" --litblit "$LITBLIT" --samples 8 --frames 2
st=$?
m=$(grep -m1 'error: ' "$T/t2-empty.log")
[ $st -eq 2 ] && printf '%s' "$m" | grep -q 'required: --out' &&
	! grep -q 'rendered Blender frame' "$T/t2-empty.log" &&
	ok "no --out, an empty output path: exit 2, nothing rendered: '$m'" ||
	{ bad "no --out, an empty output path: exit $st, '$m'"; tail_log "$T/t2-empty.log"; }

# --- 3. an animation of an unknown kind
addon "$T/t3.log" --out "$T/t3" --animation "$T/out.avi"
st=$?
m=$(grep -m1 'error: ' "$T/t3.log")
[ $st -eq 2 ] && printf '%s' "$m" | grep -q 'argument --animation: .*out.avi.*expected a file ending in .webp' && [ ! -e "$T/t3" ] &&
	ok "--animation out.avi: exit 2 before rendering: '$m'" ||
	{ bad "--animation out.avi: exit $st, '$m'"; tail_log "$T/t3.log"; }

# --save, --load-into, --animation where no frames come back
for u in "--passes-only --cache $T/u/c --save|--save: --passes-only brings no frames back" \
	"--paint-frame 2 --out $T/u --load-into vse|--load-into: --paint-frame F without --exemplar renders no frames"; do
	want=${u#*|} u=${u%%|*}
	# shellcheck disable=SC2086  # $u: the arguments
	bl "$T/t3-u.log" "$T/sphere.blend" --python "$ADDON" -- $u
	st=$?
	m=$(grep -m1 'error: ' "$T/t3-u.log")
	[ $st -eq 2 ] && [ ! -e "$T/u" ] && printf '%s' "$m" | grep -q -e "$want" &&
		ok "usage error, exit 2, nothing written: $u: '$m'" ||
		bad "exit $st for $u: '$m' (want 2 and '$want')"
done

# --- 3b. a job without the final layer: its first layer comes back
echo '{"mode": "litsphere", "layers": ["guidance"]}' >"$T/guidance.json"
bl "$T/t3b.log" "$T/sphere.blend" --python "$ADDON" -- --exemplar "$EX" \
	--litblit "$LITBLIT" --samples 8 --job "$T/guidance.json" --frames 2 \
	--out "$T/t3b" --load-into vse --animation "$T/t3b.webp"
st=$?
[ $st -eq 0 ] && grep -q "image sequence 't3b': $T/t3b/guidance_0002.png, frames 2-2" "$T/t3b.log" &&
	grep -q "sequencer: strip 't3b'" "$T/t3b.log" &&
	ok "layers [guidance]: exit 0, the sequence and the strip of guidance_0002.png" ||
	{ bad "layers [guidance]: exit $st"; tail_log "$T/t3b.log"; }
python3 "$here/back_check.py" webp "$T/t3b.webp" 1 64 64 >"$T/t3b-webp.txt" 2>&1
sed -i 's/^\(ok\|not ok\) - /&layers [guidance]: /' "$T/t3b-webp.txt"
tally "$T/t3b-webp.txt"

# --- 3c. the panel's Load into and Animation settings (the operator's
# execute(), as in background mode)
bl "$T/t3c.log" "$T/sphere.blend" --python-exit-code 1 --python "$here/back_ui.py" -- \
	"$ADDON" "$LITBLIT" "$EX" "$T/panel-shot" "$T/panel.webp" 2
st=$?
tally "$T/t3c.log"
[ $st -eq 0 ] || { bad "panel: back_ui.py exited $st"; tail_log "$T/t3c.log"; }

# --- 4. the server's animation (GET /api/v1/jobs/ID/animation.webp)
echo "# 4. --server URL --animation srv.webp: the server's animation"
if [ ! -x "$LITBLITD" ]; then
	bad "no litblitd at $LITBLITD (set LITBLITD)"
	finish
fi
litblitd_start "litblit_cli = $LITBLIT" || finish
addon "$T/t4.log" --out "$T/t4" --server "$URL" --animation "$T/srv.webp"
st=$?
[ $st -eq 0 ] && grep -q "^litblit_blender: animation $T/srv.webp" "$T/t4.log" &&
	ok "server: exit 0, stdout names the animation" ||
	{ bad "server: exit $st"; tail_log "$T/t4.log"; tail_log "$T/litblitd.log"; }
python3 "$here/back_check.py" webp "$T/srv.webp" 3 64 64 >"$T/t4-webp.txt" 2>&1
sed -i 's/^\(ok\|not ok\) - /&server: /' "$T/t4-webp.txt"
tally "$T/t4-webp.txt"
cmp -s "$T/srv.webp" "$T/out.webp" &&
	ok "server: its animation is byte-identical to section 1's litblit encode of the same job" ||
	bad "server: srv.webp differs from section 1's out.webp (the same job's frames)"
finish
