#!/bin/sh
# Painting over a frame with the Blender add-on (etc/blender/litblit_blender.py,
# issue 25) in real Blender: Debian's blender (3.4), Cycles on the CPU,
# 96 px, a unit sphere seen by an orthographic camera from a new oblique
# direction every frame (tests/blender/scene.py --kind sphere).
#
#   1. --paint-frame 2 --out DIR writes DIR/paint_0002.png (the beauty,
#      RGBA 8-bit) and DIR/paint_0002_normals.png (view space, 16-bit RGBA,
#      packed, alpha = coverage), 96x96, and names both on stdout; the pixel
#      facing the camera packs to about (0.5, 0.5, 1.0), y up and x right,
#      the background's alpha is 0, every covered normal unit length
#      (tests/blender/paint_check.py); every render setting is back
#      afterwards (tests/blender/restore.py); the panel's "Export frame for
#      painting" button does the same at the current frame
#      (tests/blender/paint_ui.py); usage errors exit 2.
#   2. The beauty itself as the painting: --paint-frame 2 --exemplar
#      DIR/paint_0002.png renders frame 2 with its own normals (multilayer,
#      alpha 1, the light at theta 0, phi 0) and gives the painting back,
#      PSNR >= 25 dB on the covered pixels (self-reconstruction), in local
#      mode, with no coverage warning (also for a perspective camera; and
#      PSNR >= 30 dB for a figure scene, Suzanne and a torus); the
#      job names the normal map with the add-on's exemplar_guide;
#      frames 3-4 render from it (exit 0, the files there); --exemplar-normals
#      FILE does the same; a painting showing half the normals gets litblit's
#      coverage warning shown, exit 0 (local and server); a normal map of
#      another size is refused before rendering; against a real litblitd on loopback (the map uploaded as
#      an asset and named as exemplar_normals) the frames are byte-identical
#      to litblit render of the same job.
#
# Needs $LITBLIT (and $LITBLITD, else the litblitd beside it) and python3.
# Installs nothing: skips (77), naming it, when blender is missing
# (scripts/run check installs it).
set -u
here=$(cd "$(dirname "$0")" && pwd)
. "$here/blender_env.sh"
blender_start

addon() {	# LOG ARGS...: the headless add-on on the sphere scene
	log=$1; shift
	bl "$log" "$T/sphere.blend" --python "$ADDON" -- "$@"
}
pcheck() { python3 "$here/paint_check.py" "$@"; }

if bl "$T/scene.log" --python "$here/scene.py" -- --out "$T/sphere.blend" \
	--kind sphere --camera ortho --size 96 --frames 4 --checker 5 && [ -f "$T/sphere.blend" ]; then
	ok "$(grep '^scene.py: ' "$T/scene.log" | sed 's/^scene.py: //')"
else
	bad "scene.py: the sphere scene"; tail_log "$T/scene.log"; finish
fi

# --- 1. the export
echo "# 1. --paint-frame F: the beauty and the view-space normals of frame F"
D=$T/paint
timeout -k 10 "$TMO" blender -b -t 1 --factory-startup "$T/sphere.blend" --python "$ADDON" -- \
	--paint-frame 2 --out "$D" --samples 16 >"$T/t1.out" 2>"$T/t1.err"
st=$?
saved=$(grep "^Saved: '" "$T/t1.out" | tr '\n' ' ')
want="Saved: '$D/paint_0002.png' Saved: '$D/paint_0002_normals.png' "
if [ $st -eq 0 ] && [ "$saved" = "$want" ]; then
	ok "--paint-frame 2: exit 0, stdout names the two files ($saved)"
else
	bad "--paint-frame 2: exit $st, stdout's Saved: lines '$saved' (want '$want')"
	tail_log "$T/t1.err"
fi
have=$(cd "$D" 2>/dev/null && ls | tr '\n' ' ')
[ "$have" = "paint_0002.png paint_0002_normals.png " ] &&
	ok "the output folder holds paint_0002.png and paint_0002_normals.png only" ||
	bad "the output folder holds '$have'"
pcheck export "$D" 2 96 96 >"$T/t1.txt" 2>&1; tally "$T/t1.txt"
# every setting back, the export's own ones (exr_codec, PNG) included
bl "$T/t1-restore.log" "$T/sphere.blend" --python "$here/restore.py" -- "$ADDON" 0 \
	--paint-frame 3 --out "$T/t1-restore" --samples 1
tally "$T/t1-restore.log"
grep -q '^ok - all' "$T/t1-restore.log" || tail_log "$T/t1-restore.log"
# the panel's button
bl "$T/t1-ui.log" "$T/sphere.blend" --python "$here/paint_ui.py" -- "$ADDON" "$T/t1-ui" 3
tally "$T/t1-ui.log"
grep -q '^ok - the engine' "$T/t1-ui.log" || tail_log "$T/t1-ui.log"
for u in "not with --passes-only|--paint-frame 2 --out $T/u --passes-only --cache $T/u" \
	"not with --exemplar-normals|--paint-frame 2 --out $T/u --exemplar $D/paint_0002.png --exemplar-normals $D/paint_0002_normals.png" \
	"required: --out|--paint-frame 2"; do
	want=${u%%|*} u=${u#*|}
	# shellcheck disable=SC2086  # $u: the arguments
	addon "$T/t1-usage.log" $u
	st=$?
	m=$(grep -m1 'error: ' "$T/t1-usage.log")
	[ $st -eq 2 ] && [ ! -e "$T/u" ] && printf '%s' "$m" | grep -q -e "$want" &&
		ok "usage error, exit 2, nothing written: $u: '$m'" ||
		bad "exit $st for $u: '$m' (want 2 and '$want')"
done

# --- 2. rendering with the painting
echo "# 2. the painting over frame 2 as the exemplar, with its normal map"
if ! "$LITBLIT" render --help 2>&1 | grep -q -e '--exemplar-normals'; then
	bad "$LITBLIT render has no --exemplar-normals: it cannot render a painting over a frame"
	finish
fi
cat >"$T/self.json" <<'JSON'
{"mode": "multilayer", "params": {"alpha": 1.0},
 "lighting": {"theta": [0, 0], "phi": [0, 0]}, "layers": ["final"]}
JSON
P=$D/paint_0002.png N=$D/paint_0002_normals.png
if addon "$T/t2.log" --paint-frame 2 --exemplar "$P" --out "$D" --frames 2 \
	--litblit "$LITBLIT" --cache "$T/t2/cache" --samples 16 --job "$T/self.json"; then
	ok "--paint-frame 2 --exemplar paint_0002.png --frames 2: exit 0"
	grep -q 'rendered Blender frame 2' "$T/t2.log" && ! grep -q "wrote $P" "$T/t2.log" &&
		ok "the painting was not written over (the normal map was there)" ||
		bad "the add-on wrote the painting again or rendered no frame"
	pcheck job "$T/t2/cache/job.json" "$N" >"$T/t2-job.txt" 2>&1; tally "$T/t2-job.txt"
	pcheck psnr "$P" "$D/frame_0002.png" "$N" 25 >"$T/t2-psnr.txt" 2>&1
	tally "$T/t2-psnr.txt"
	w=$(grep -m1 'warning: .*exemplar shows' "$T/t2.log")
	[ -z "$w" ] && ok "the painting shows every normal its own frame needs: no coverage warning" ||
		bad "the painting's own frame got '$w'"
else
	bad "--paint-frame 2 --exemplar: the add-on failed"; tail_log "$T/t2.log" 25
fi
# a perspective camera: the map is in each pixel's view basis, as litblit
# sees the frames (camera-space normals would give 31 dB and a coverage
# warning of 86 % here)
if bl "$T/persp.log" --python "$here/scene.py" -- --out "$T/persp.blend" \
	--kind sphere --camera persp --size 96 --frames 2 --checker 5 &&
   bl "$T/t2-persp.log" "$T/persp.blend" --python "$ADDON" -- --paint-frame 2 --out "$T/persp" \
	--samples 16 &&
   bl "$T/t2-persp2.log" "$T/persp.blend" --python "$ADDON" -- --paint-frame 2 \
	--exemplar "$T/persp/paint_0002.png" --out "$T/persp" --frames 2 --litblit "$LITBLIT" \
	--samples 16 --job "$T/self.json"; then
	pcheck psnr "$T/persp/paint_0002.png" "$T/persp/frame_0002.png" "$T/persp/paint_0002_normals.png" 25 \
		>"$T/t2-ppsnr.txt" 2>&1
	sed -i 's/^\(ok\|not ok\) - /&perspective: /' "$T/t2-ppsnr.txt"
	tally "$T/t2-ppsnr.txt"
	w=$(grep -m1 'warning: .*exemplar shows' "$T/t2-persp2.log")
	[ -z "$w" ] && ok "perspective: no coverage warning on the painting's own frame" ||
		bad "perspective: the painting's own frame got '$w'"
else
	bad "perspective: the scene, the export or the render failed"
	tail_log "$T/persp.log" 5; tail_log "$T/t2-persp.log" 5; tail_log "$T/t2-persp2.log"
fi
# a figure (Suzanne and a torus, faceted, a rolled camera): not a lit
# sphere, so each patch finds its place by place(n) near, with the reach
if bl "$T/fig.log" --python "$here/scene.py" -- --out "$T/fig.blend" \
	--kind figure --size 96 --frames 3 &&
   bl "$T/t2-fig.log" "$T/fig.blend" --python "$ADDON" -- --paint-frame 2 --out "$T/fig" \
	--samples 16 &&
   bl "$T/t2-fig2.log" "$T/fig.blend" --python "$ADDON" -- --paint-frame 2 \
	--exemplar "$T/fig/paint_0002.png" --out "$T/fig" --frames 2 --litblit "$LITBLIT" \
	--samples 16 --job "$T/self.json"; then
	pcheck psnr "$T/fig/paint_0002.png" "$T/fig/frame_0002.png" "$T/fig/paint_0002_normals.png" 30 \
		>"$T/t2-fpsnr.txt" 2>&1
	sed -i 's/^\(ok\|not ok\) - /&figure: /' "$T/t2-fpsnr.txt"
	tally "$T/t2-fpsnr.txt"
else
	bad "figure: the scene, the export or the render failed"
	tail_log "$T/fig.log" 5; tail_log "$T/t2-fig.log" 5; tail_log "$T/t2-fig2.log"
fi
# frames after the painted one, the normal map named by --exemplar-normals
# or found as the painted frame's (rendered first when missing)
for how in frame normals missing; do
	O=$T/t2-$how
	case $how in
	frame) d=$D; set -- --paint-frame 2 ;;
	normals) d=$O; set -- --exemplar-normals "$N" ;;
	missing) d=$O; mkdir -p "$O"; cp "$P" "$O/paint_0002.png"; set -- --paint-frame 2 ;;
	esac
	if addon "$T/t2-$how.log" "$@" --out "$d" --exemplar "$P" --frames 3-4 --litblit "$LITBLIT" \
		--samples 4 --cache "$O/cache"; then
		have=$(cd "$d" && ls frame_000[34].png 2>/dev/null | tr '\n' ' ')
		[ "$have" = "frame_0003.png frame_0004.png " ] &&
			grep -q '"exemplar_normals"' "$O/cache/job.json" &&
			ok "$how: exit 0, frames 3-4 rendered with the painting of frame 2 ($*)" ||
			bad "$how: $d holds '$have', not frames 3-4 (or the job has no exemplar_normals)"
		case $how in
		missing) [ -f "$O/paint_0002_normals.png" ] && cmp -s "$P" "$O/paint_0002.png" &&
			ok "missing: the normal map was rendered first, the painting left as it was" ||
			bad "missing: no paint_0002_normals.png, or the painting was changed" ;;
		esac
	else
		bad "$how: the add-on failed ($*)"; tail_log "$T/t2-$how.log" 25
	fi
done
# the farm recipe (etc/blender/litblit_chunks.sh) with EXEMPLAR_NORMALS:
# the shot's job names the map, its chunk 3-4 gives the add-on's frames
R=$top_srcdir/etc/blender/litblit_chunks.sh
S=$T/t2-farm
# (SURFACE=screen: the add-on's chunk 3-4 has screen clusters, a chunk's
# job has no surface positions)
if EXEMPLAR_NORMALS=$N BLENDER_ARGS="-t 1 --factory-startup" LITBLIT=$LITBLIT LITBLIT_BLENDER=$ADDON \
	SAMPLES=4 SURFACE=screen sh "$R" job "$T/sphere.blend" "$S" "$P" >"$T/t2-farm.log" 2>&1 &&
   BLENDER_ARGS="-t 1 --factory-startup" LITBLIT_BLENDER=$ADDON SAMPLES=4 SURFACE=screen \
	sh "$R" passes "$T/sphere.blend" "$S" 1 4 >>"$T/t2-farm.log" 2>&1 &&
   LITBLIT=$LITBLIT sh "$R" stylise "$S" "$S/frames" 3 4 >>"$T/t2-farm.log" 2>&1; then
	grep -q "\"exemplar_normals\": \"$N\"" "$S/job.json" &&
		cmp -s "$S/frames/frame_0003.png" "$T/t2-normals/frame_0003.png" &&
		cmp -s "$S/frames/frame_0004.png" "$T/t2-normals/frame_0004.png" &&
		ok "farm recipe, EXEMPLAR_NORMALS: the shot's job names the map, chunk 3-4 byte-identical to the add-on's frames" ||
		bad "farm recipe: job.json without exemplar_normals, or frames 3-4 differ from the add-on's"
else
	bad "farm recipe with EXEMPLAR_NORMALS failed"; tail_log "$T/t2-farm.log"
fi
# a painting that shows only some of the normals the frames need: litblit's
# coverage warning reaches the user, the run still succeeds
pcheck half "$N" "$T/half.png" >"$T/t2-half.txt" 2>&1; tally "$T/t2-half.txt"
addon "$T/t2-warn.log" --exemplar "$P" --exemplar-normals "$T/half.png" --out "$T/t2-warn" \
	--litblit "$LITBLIT" --samples 1 --frames 3
st=$?
w=$(grep -m1 'litblit_blender: warning: .*exemplar shows' "$T/t2-warn.log")
[ $st -eq 0 ] && [ -n "$w" ] && [ -f "$T/t2-warn/frame_0003.png" ] &&
	ok "half a painting: exit 0, frame 3 written, the coverage warning shown: '$w'" ||
	{ bad "half a painting: exit $st, warning '$w'"; tail_log "$T/t2-warn.log"; }
# a missing painting: refused before the frame's normals are rendered
addon "$T/t2-noex.log" --paint-frame 2 --exemplar "$T/missing.png" --out "$T/t2-noex" \
	--litblit "$LITBLIT" --samples 1 --frames 3
st=$?
m=$(grep -m1 'litblit_blender: error: ' "$T/t2-noex.log")
[ $st -eq 1 ] && printf '%s' "$m" | grep -q 'missing.png: no such file' && [ ! -e "$T/t2-noex" ] &&
	ok "--paint-frame with a missing painting: exit 1 before rendering, '$m'" ||
	bad "--paint-frame with a missing painting: exit $st, '$m'"
# a normal map of another size
"$LITBLIT" sample -o "$T/in" --size 64 >/dev/null 2>&1
addon "$T/t2-size.log" --exemplar "$P" --exemplar-normals "$T/in/exemplar.png" --out "$T/t2-size" \
	--litblit "$LITBLIT" --samples 1 --frames 3
st=$?
m=$(grep -m1 'litblit_blender: error: ' "$T/t2-size.log")
[ $st -eq 1 ] && printf '%s' "$m" | grep -q '64x64, the exemplar .* is 96x96' &&
	! grep -q 'rendered Blender frame' "$T/t2-size.log" &&
	ok "a normal map of another size: exit 1 before rendering, '$m'" ||
	bad "a normal map of another size: exit $st, '$m'"

# through litblitd
if [ ! -x "$LITBLITD" ]; then
	bad "no litblitd at $LITBLITD (set LITBLITD)"
	finish
fi
litblitd_start || finish
if addon "$T/t2-server.log" --paint-frame 2 --exemplar "$P" --out "$T/t2-server" --frames 2-4 \
	--server "$URL" --cache "$T/t2-server/cache" --samples 4 --job "$T/self.json"; then
	ok "server: --paint-frame 2 --exemplar against litblitd, exit 0"
	python3 - "$T/t2-server/cache/job.server.json" >"$T/t2-srv.txt" 2>&1 <<'PY'
import json, re, sys
j = json.load(open(sys.argv[1]))
good = bool(re.fullmatch(r"sha256:[0-9a-f]{64}", str(j.get("exemplar_normals"))))
print(("ok - " if good else "not ok - ") + "server: the submitted job names the "
      "uploaded normal map as exemplar_normals %s" % j.get("exemplar_normals"))
PY
	tally "$T/t2-srv.txt"
	if "$LITBLIT" render "$T/t2-server/cache/job.json" -o "$T/t2-server/ref" --progress none \
		2>"$T/t2-srv.err"; then
		s=0
		for i in 0 1 2; do
			cmp -s "$(printf '%s/frame_%04d.png' "$T/t2-server/ref" $i)" \
				"$(printf '%s/frame_%04d.png' "$T/t2-server" $((i + 2)))" && s=$((s + 1))
		done
		[ $s -eq 3 ] && ok "server: frames 2-4 byte-identical to litblit render of the same job" ||
			bad "server: $s of 3 frames identical to litblit render"
	else
		bad "server: litblit render of the job failed"; tail_log "$T/t2-srv.err"
	fi
else
	bad "server: the add-on failed"; tail_log "$T/t2-server.log" 25; tail_log "$T/litblitd.log"
fi
addon "$T/t2-swarn.log" --exemplar "$P" --exemplar-normals "$T/half.png" --out "$T/t2-swarn" \
	--server "$URL" --samples 1 --frames 3
st=$?
w=$(grep -m1 'litblit_blender: warning: .*exemplar shows' "$T/t2-swarn.log")
[ $st -eq 0 ] && [ -n "$w" ] && [ -f "$T/t2-swarn/frame_0003.png" ] &&
	ok "server: half a painting: exit 0, frame 3 downloaded, the job's coverage warning shown: '$w'" ||
	{ bad "server: half a painting: exit $st, warning '$w'"; tail_log "$T/t2-swarn.log"; }
finish
