#!/bin/sh
# The light from a Blender lamp (the add-on's --light NAME, issue 26) in
# real Blender: Debian's blender (3.4), Cycles on the CPU, 96 px, a unit
# sphere seen by an orthographic camera from a new oblique direction every
# frame (tests/blender/scene.py --kind sphere), and a sun keyframed so that
# the direction toward it is a known one in each frame's camera space
# (scene.py --sun-view: three directions, three frames).
#
#   1. The exemplar is a grey disc with a white Gaussian spot at its centre
#      (the painted light at the sphere's front), written here. --light Sun
#      renders the three frames' base layer (multilayer); in each, the
#      brightest pixels (within 2/255 of the maximum), taken back to the
#      sphere's normals through the orthographic view, point within 4
#      degrees of the sun's camera-space direction. The job has one
#      lighting keyframe per shot frame (0, 1, 2) and no sweep.
#   2. A point lamp (scene.py --point-view): --job-only writes the
#      keyframes whose rotation takes the lamp's direction, seen from the
#      active object's origin, to the painting's front (within 0.05 deg);
#      a chunk (--frames 2-3) gets the whole run's keyframes of its frames,
#      numbered in shot frames.
#   3. --light with an object that is no lamp, or no object, exits 2
#      before rendering, naming --light and the scene's lamps.
#   4. The panel's "Light from" lamp picker: only lamps pass its poll, and
#      the Render operator (execute, background) with it renders frame 1
#      with the light at the sun (the same check as 1).
#
# Needs $LITBLIT and python3. Installs nothing: skips (77),
# naming it, when blender is missing (scripts/run check installs it).
set -u
here=$(cd "$(dirname "$0")" && pwd)
. "$here/blender_env.sh"
blender_start

# blender_env.sh's bl, with a Python error in a script as exit 1
bl() {
	log=$1; shift
	timeout -k 10 "$TMO" blender -b -t 1 --factory-startup --python-exit-code 1 "$@" >"$log" 2>&1
}

# camera-space directions toward the lamp, one per frame (x right, y up,
# z toward the viewer): 30-45 degrees off the view axis, all four quadrants
DIRS="0.45,0.3,0.84;-0.5,0.25,0.83;0.3,-0.55,0.78"

# the exemplar: 128 px, black outside the disc, grey inside, a white
# Gaussian spot (sigma 0.12 of the radius) at the centre, the normal (0,0,1)
python3 - "$T/exemplar.png" <<'EOF' || { bad "writing the exemplar"; finish; }
import math, struct, sys, zlib
W = 128
rows = []
for j in range(W):
    row = bytearray([0])
    for i in range(W):
        x, y = (i + 0.5) / (W / 2) - 1, 1 - (j + 0.5) / (W / 2)
        r2 = x * x + y * y
        v = 0 if r2 > 1 else 90 + 165 * math.exp(-r2 / (2 * 0.12 ** 2))
        row += bytes([int(round(v))] * 3)
    rows.append(bytes(row))
def chunk(k, b):
    return struct.pack(">I", len(b)) + k + b + struct.pack(">I", zlib.crc32(k + b))
with open(sys.argv[1], "wb") as f:
    f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", W, W, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"".join(rows))) + chunk(b"IEND", b""))
EOF

# peak FILE X,Y,Z: the direction of the brightest pixels of FILE (96 px,
# the unit sphere filling 2.4 units) against X,Y,Z; prints the angle and
# exits 1 when it is over 4 degrees
peak() {
	PYTHONPATH=$here python3 - "$@" <<'EOF'
import math, sys
import lbimg
w, h, ch, depth, rows = lbimg.read_png(sys.argv[1])
want = [float(v) for v in sys.argv[2].split(",")]
n = math.sqrt(sum(v * v for v in want)); want = [v / n for v in want]
top = (1 << depth) - 1
lum, px = {}, w / 2.4       # pixels per unit: the ortho view is 2.4 wide
for j in range(h):
    for i in range(w):
        x, y = (i + 0.5 - w / 2) / px, (h / 2 - j - 0.5) / px
        if x * x + y * y >= 0.97:      # the sphere's disc, not its rim
            continue
        p = rows[j][i * ch:i * ch + 3]
        lum[(x, y)] = sum(p) / (3.0 * top)
m = max(lum.values())
s = [0.0, 0.0, 0.0]
for (x, y), v in lum.items():
    if v >= m - 2.0 / 255:
        for k, c in enumerate((x, y, math.sqrt(1 - x * x - y * y))):
            s[k] += c
n = math.sqrt(sum(c * c for c in s)); got = [c / n for c in s]
ang = math.degrees(math.acos(max(-1, min(1, sum(a * b for a, b in zip(got, want))))))
print("brightest at (%.3f, %.3f, %.3f), the lamp at (%.3f, %.3f, %.3f): %.2f deg apart"
      % tuple(got + want + [ang]))
sys.exit(0 if ang <= 4.0 else 1)
EOF
}
dir_of() { echo "$DIRS" | cut -d';' -f"$1"; }

if bl "$T/scene.log" --python "$here/scene.py" -- --out "$T/sun.blend" \
	--kind sphere --camera ortho --size 96 --frames 3 --sun-view "$DIRS" &&
	[ -f "$T/sun.blend" ]; then
	ok "$(grep '^scene.py: ' "$T/scene.log" | sed 's/^scene.py: //'), sun at $DIRS"
else
	bad "scene.py: the sphere scene with --sun-view"; tail_log "$T/scene.log"; finish
fi

# --- 1. the sun's direction, three frames
echo "# 1. --light Sun: the base layer's brightest point is toward the sun"
printf '{"mode": "multilayer", "params": {"k": 8}, "layers": ["base"]}\n' >"$T/partial.json"
if bl "$T/t1.log" "$T/sun.blend" --python "$ADDON" -- --exemplar "$T/exemplar.png" \
	--out "$T/out1" --cache "$T/cache1" --job "$T/partial.json" --samples 8 \
	--litblit "$LITBLIT" --light Sun; then
	ok "--light Sun: exit 0"
	grep -- '--light Sun: Blender frame' "$T/t1.log" | sed 's/^/# /'
	for i in 1 2 3; do
		if r=$(peak "$T/out1/base_000$i.png" "$(dir_of $i)"); then
			ok "frame $i: $r"
		else
			bad "frame $i: $r"
		fi
	done
	if python3 - "$T/cache1/job.json" <<'EOF'; then
import json, sys
lit = json.load(open(sys.argv[1]))["lighting"]
keys = lit.get("keyframes") or []
assert sorted(lit) == ["keyframes"], lit
assert [k["frame"] for k in keys] == [0, 1, 2], keys
EOF
		ok "job.json: lighting is one keyframe per frame (0, 1, 2), no sweep"
	else
		bad "job.json: lighting is not one keyframe per frame"
	fi
else
	bad "--light Sun: exit $?"; tail_log "$T/t1.log" 25
fi

# --- 2. a point lamp, seen from the active object's origin (the sphere's)
echo "# 2. --light Point: the direction from the active object to the lamp"
if bl "$T/scene2.log" --python "$here/scene.py" -- --out "$T/point.blend" \
	--kind sphere --camera ortho --size 96 --frames 3 --point-view "$DIRS" &&
	bl "$T/t2.log" "$T/point.blend" --python "$ADDON" -- --exemplar "$T/exemplar.png" \
	--cache "$T/cache2" --job-only --light Point; then
	if r=$(python3 - "$T/cache2/job.json" "$DIRS" <<'EOF'
import json, math, sys
keys = json.load(open(sys.argv[1]))["lighting"]["keyframes"]
worst = 0.0
for k, d in zip(keys, sys.argv[2].split(";")):
    d = [float(v) for v in d.split(",")]
    n = math.sqrt(sum(v * v for v in d)); d = [v / n for v in d]
    t, p = math.radians(k["theta"]), math.radians(k["phi"])
    # R = Ry(phi) Rx(theta) (src/core/lighting.c); R d must be (0, 0, 1)
    x, y, z = d
    y, z = math.cos(t) * y - math.sin(t) * z, math.sin(t) * y + math.cos(t) * z
    x, z = math.cos(p) * x + math.sin(p) * z, -math.sin(p) * x + math.cos(p) * z
    worst = max(worst, math.degrees(math.acos(max(-1, min(1, z)))))
print("%d keyframes, R d within %.4f deg of the front" % (len(keys), worst))
sys.exit(0 if len(keys) == 3 and worst <= 0.05 else 1)
EOF
	); then ok "--job-only --light Point: $r"; else bad "--job-only --light Point: $r"; fi
	# a chunk of the shot: its keyframes are its own frames', in shot frames
	if bl "$T/t2c.log" "$T/point.blend" --python "$ADDON" -- --exemplar "$T/exemplar.png" \
		--cache "$T/cache2c" --job-only --light Point --frames 2-3 &&
		python3 - "$T/cache2/job.json" "$T/cache2c/job.json" <<'EOF'
import json, sys
whole, chunk = (json.load(open(p)) for p in sys.argv[1:])
assert chunk["shot"] == {"first": 1, "frames": 3}, chunk.get("shot")
assert chunk["lighting"]["keyframes"] == whole["lighting"]["keyframes"][1:], (
    chunk["lighting"], whole["lighting"])
EOF
	then
		ok "--frames 2-3 (a chunk): keyframes 1, 2 of the shot, the whole run's"
	else
		bad "--frames 2-3 (a chunk): not the whole run's keyframes 1, 2"; tail_log "$T/t2c.log"
	fi
else
	bad "--light Point: the scene or the add-on failed"; tail_log "$T/t2.log" 25
fi

# --- 3. usage errors
echo "# 3. --light with no such lamp: exit 2, naming --light and the lamps"
for name in Sphere Nope; do
	bl "$T/t3.log" "$T/sun.blend" --python "$ADDON" -- --exemplar "$T/exemplar.png" \
		--out "$T/out3" --litblit "$LITBLIT" --light "$name"
	rc=$?
	msg=$(grep 'error:' "$T/t3.log" | head -1)
	if [ $rc -eq 2 ] && echo "$msg" | grep -q -- "--light '$name'.*lamps: 'Sun'" &&
		! grep -q 'rendered Blender frame' "$T/t3.log"; then
		ok "--light $name: exit 2 before rendering: $msg"
	else
		bad "--light $name: exit $rc, $msg"; tail_log "$T/t3.log"
	fi
done

# --- 4. the panel's lamp picker, and the Render button with it
echo "# 4. the panel: Light from"
cat >"$T/panel.py" <<'EOF'
import os, sys
import addon_utils, bpy
addon, litblit, exemplar, out = sys.argv[sys.argv.index("--") + 1:][:4]
bpy.ops.preferences.addon_install(filepath=addon, overwrite=True)
mod = addon_utils.enable("litblit_blender", default_set=True)
sc = bpy.context.scene
st = sc.litblit
# the picker lists what its poll passes: the lamps only
poll = type(st).__annotations__["light"].keywords["poll"]
fixed = type(st).bl_rna.properties["light"].fixed_type.identifier
passed = sorted(o.name for o in bpy.data.objects if poll(st, o))
print("%s - the picker (an Object pointer) lists the lamps only: %s of %s"
      % ("ok" if fixed == "Object" and passed == ["Sun"] else "not ok",
         passed, sorted(o.name for o in bpy.data.objects)))
st.light = bpy.data.objects["Sun"]
st.litblit_path, st.exemplar, st.out_dir = litblit, exemplar, out
st.samples, st.mode, st.k = 8, "multilayer", 8
st.job_file = os.path.join(os.path.dirname(out), "partial.json")
sc.frame_end = sc.frame_start      # frame 1 only
res = bpy.ops.render.litblit()
print("%s - Render with Light from Sun: %s" % ("ok" if "FINISHED" in res else "not ok", res))
# a script may set a mesh there all the same: the run refuses it
st.light = bpy.data.objects["Sphere"]
st.out_dir = out + "-mesh"
try:
    res = bpy.ops.render.litblit()
except RuntimeError as e:           # the operator's ERROR report
    res = str(e)
print("%s - Render with Light from the mesh Sphere is refused: %s"
      % ("ok" if "--light 'Sphere': a mesh, not a lamp" in str(res)
         and not os.path.isdir(out + "-mesh") else "not ok", res))
EOF
if bl "$T/t4.log" "$T/sun.blend" --python "$T/panel.py" -- "$ADDON" "$LITBLIT" \
	"$T/exemplar.png" "$T/out4"; then
	grep -E '^(ok|not ok) - ' "$T/t4.log" | while read -r l; do echo "$l"; done
	passed=$((passed + $(grep -c '^ok - ' "$T/t4.log")))
	failed=$((failed + $(grep -c '^not ok - ' "$T/t4.log")))
	if r=$(peak "$T/out4/base_0001.png" "$(dir_of 1)"); then
		ok "panel, frame 1: $r"
	else
		bad "panel, frame 1: $r"
	fi
else
	bad "the panel's run failed"; tail_log "$T/t4.log" 25
fi
finish
