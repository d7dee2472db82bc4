#!/bin/sh
# Rest coordinates from Blender as the surface clusters' positions (the
# add-on's --surface, issue 26) in real Blender: Debian's blender (3.4),
# Cycles on the CPU, 80 px, 8 samples, 3 frames of a cylinder bent by a
# keyframed Simple Deform modifier under a still orthographic camera
# (tests/blender/scene.py --kind bend), and a text object alone (--kind
# text).
#
#   1. The default (--surface rest), a full local render: exit 0, the
#      frames written; the job has guide.position (the maps themselves)
#      and guide.position_space rest; every EXR's Position layer is the
#      add-on's AOV (R, G, B, A); a fixed surface point near the bending
#      end keeps its coordinates in frames 2 and 3 while its screen
#      position moves >= 3 px (tests/blender/rest_check.py); every render
#      setting, every material's node tree (node types, names, labels,
#      links) and the view layers' AOVs are as before
#      (tests/blender/restore.py).
#   2. The look is not changed: the Combined, Normal and ViewN passes of
#      --surface rest are bit-identical to those of --surface screen
#      (which adds nothing), whose job has no position keys (today's).
#   3. --surface uv on the cylinder (it has UVs): guide.position_space uv,
#      the point keeps its UV coordinates.
#   4. --surface world: today's Position pass as guide.position, no
#      guide.position_space; there the point does not keep its position.
#   5. A render that fails after the patch (restore.py --break-render):
#      exit 1, the node trees, AOVs and settings back.
#   6. The text object alone: a warning on stderr naming it, screen
#      clusters (no position keys), exit 0.
#   7. --job-only (a farm's first stage): the job says rest too.
#   8. --sampling: the default with --surface rest is params.sampling
#      bilinear (Blender's Linear), with --surface screen none (litblit's
#      nearest); --sampling closest gives nearest, --sampling linear with
#      screen bilinear; a partial job's params.sampling is kept unless
#      --sampling is given; --sampling cubic is a usage error (exit 2).
#
# Needs $LITBLIT and python3. Installs nothing: skips (77),
# naming it, when blender is missing (scripts/run check installs it).
set -u
here=$(cd "$(dirname "$0")" && pwd)
. "$here/blender_env.sh"
blender_start

# restore.py on SCENE: LOG SCENE STATUS ARGS...; the add-on's own
# arguments after the exemplar, output and litblit
run() {
	log=$1 scene=$2 want=$3; shift 3
	bl "$log" "$T/$scene.blend" --python "$here/restore.py" -- "$ADDON" "$want" \
		--exemplar "$T/ex/exemplar.png" --litblit "$LITBLIT" --samples 8 "$@"
	tally "$log"
	grep -q '^ok - all' "$log" || tail_log "$log" 25
}

"$LITBLIT" sample -o "$T/ex" --size 64 >/dev/null 2>&1 ||
	{ bad "litblit sample"; finish; }
for k in bend text; do
	if bl "$T/scene-$k.log" --python "$here/scene.py" -- --out "$T/$k.blend" \
		--kind $k --size 80 --frames 3 --samples 8 && [ -f "$T/$k.blend" ]; then
		ok "$(grep '^scene.py: ' "$T/scene-$k.log" | sed 's/^scene.py: //')"
	else
		bad "scene.py: the $k scene"; tail_log "$T/scene-$k.log"; finish
	fi
done

echo "# 1. --surface rest (the default): the AOV, the job, the point, the restore"
run "$T/t1.log" bend 0 --out "$T/t1" --cache "$T/c1"
n=$(ls "$T/t1" 2>/dev/null | grep -c '^frame_000[123]\.png$')
[ "$n" -eq 3 ] && ok "3 frames written" || bad "$n of 3 frames written"
python3 "$here/rest_check.py" "$T/c1" rest >"$T/t1.txt" 2>&1; tally "$T/t1.txt"

echo "# 2. the look: rest against screen"
run "$T/t2.log" bend 0 --out "$T/t2" --cache "$T/c2" --surface screen
python3 "$here/rest_check.py" "$T/c2" screen >"$T/t2.txt" 2>&1; tally "$T/t2.txt"
HERE=$here python3 -c '
import os, sys
sys.path.insert(0, os.environ["HERE"])
import lbimg
a_dir, b_dir = sys.argv[1], sys.argv[2]
bad = []
for f in ("normals_0001.exr", "normals_0002.exr", "normals_0003.exr"):
    _, _, a = lbimg.read_exr(os.path.join(a_dir, f))
    _, _, b = lbimg.read_exr(os.path.join(b_dir, f))
    for c in sorted(b):
        if c.split(".")[1] in ("Combined", "Normal", "ViewN") and a.get(c) != b[c]:
            bad.append(f + " " + c)
print(("not ok - the passes differ: " + ", ".join(bad)) if bad else
      "ok - Combined, Normal and ViewN of --surface rest bit-identical to --surface screen (3 frames)")
' "$T/c1" "$T/c2" >"$T/t2b.txt" 2>&1; tally "$T/t2b.txt"

echo "# 3. --surface uv"
run "$T/t3.log" bend 0 --out "$T/t3" --cache "$T/c3" --surface uv
python3 "$here/rest_check.py" "$T/c3" uv >"$T/t3.txt" 2>&1; tally "$T/t3.txt"

echo "# 4. --surface world"
run "$T/t4.log" bend 0 --out "$T/t4" --cache "$T/c4" --surface world
python3 "$here/rest_check.py" "$T/c4" world >"$T/t4.txt" 2>&1; tally "$T/t4.txt"

echo "# 5. a render that fails after the patch"
run "$T/t5.log" bend 1 --out "$T/t5" --break-render

echo "# 6. a text object alone"
timeout -k 10 "$TMO" blender -b -t 1 --factory-startup "$T/text.blend" --python "$ADDON" -- \
	--exemplar "$T/ex/exemplar.png" --litblit "$LITBLIT" --samples 8 --out "$T/t6" \
	--cache "$T/c6" >"$T/t6.out" 2>"$T/t6.err"
st=$?
w=$(grep -m1 'litblit_blender: warning: --surface rest: Text (a font, not a mesh); screen clusters' "$T/t6.err")
[ $st -eq 0 ] && [ -n "$w" ] && ok "text alone: exit 0, on stderr: '$w'" ||
	{ bad "text alone: exit $st, no warning naming Text on stderr"; tail_log "$T/t6.err"; }
python3 "$here/rest_check.py" "$T/c6" screen >"$T/t6.txt" 2>&1; tally "$T/t6.txt"

echo "# 7. --job-only"
bl "$T/t7.log" "$T/bend.blend" --python "$ADDON" -- --exemplar "$T/ex/exemplar.png" \
	--job-only --cache "$T/c7"
st=$?
ps=$(python3 -c 'import json, sys; g = json.load(open(sys.argv[1]))["guide"]; print(g.get("position_space"), len(g.get("position", [])))' \
	"$T/c7/job.json" 2>&1)
[ $st -eq 0 ] && [ "$ps" = "rest 3" ] &&
	ok "--job-only: guide.position_space rest, 3 position passes" ||
	{ bad "--job-only: exit $st, guide: $ps"; tail_log "$T/t7.log"; }

echo "# 8. --sampling"
printf '{"params": {"sampling": "nearest"}}\n' >"$T/near.json"
for c in "bilinear|" "None|--surface screen" "nearest|--sampling closest" \
	"bilinear|--surface screen --sampling linear" "nearest|--job $T/near.json" \
	"bilinear|--job $T/near.json --sampling linear"; do
	want=${c%%|*} c=${c#*|}
	rm -rf "$T/c8"
	# shellcheck disable=SC2086  # $c: the arguments
	bl "$T/t8.log" "$T/bend.blend" --python "$ADDON" -- --exemplar "$T/ex/exemplar.png" \
		--job-only --cache "$T/c8" $c
	st=$?
	got=$(python3 -c 'import json, sys; print(json.load(open(sys.argv[1])).get("params", {}).get("sampling"))' \
		"$T/c8/job.json" 2>&1)
	[ $st -eq 0 ] && [ "$got" = "$want" ] &&
		ok "--job-only ${c:-(defaults)}: params.sampling $got" ||
		{ bad "--job-only ${c:-(defaults)}: exit $st, params.sampling $got (want $want)"; tail_log "$T/t8.log"; }
done
bl "$T/t8.log" "$T/bend.blend" --python "$ADDON" -- --exemplar "$T/ex/exemplar.png" \
	--job-only --cache "$T/c8b" --sampling cubic
st=$?
m=$(grep -m1 'error: ' "$T/t8.log")
[ $st -eq 2 ] && printf '%s' "$m" | grep -q "sampling" &&
	ok "--sampling cubic: exit 2, '$m'" || bad "--sampling cubic: exit $st, '$m'"
finish
