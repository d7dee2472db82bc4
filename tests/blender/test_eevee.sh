#!/bin/sh
# The passes rendered with Eevee (etc/blender/litblit_blender.py --engine,
# issue 26) in real Blender: Debian's blender (3.4), the smooth sphere
# (tests/blender/scene.py --kind sphere, perspective camera), 64 px, 2
# frames, a litsphere job with layers final,guidance.
#
#   1. --engine cycles and --engine eevee, no --samples: each exits 0 and
#      says on stdout which engine and sample count it used (Cycles: 16, the
#      scene's 2 being below the minimum 16; Eevee: the scene's 20); the
#      Eevee EXRs hold the Normal pass and Combined.A but no Position, the
#      Cycles ones a Position pass too.
#   2. The two runs' frames, as litblit wrote them: the guidance layers (the
#      normals as litblit read them, camera space) agree on the pixels 2 px
#      or more inside the sphere in both (mean |difference| <= 2 levels of
#      255), the covered area (sum of alpha) within 3 %; the final frames
#      there within 3 levels.
#   3. Every render setting is put back after an --engine scene --samples 4
#      run (the scene's engine Eevee, its taa_render_samples 20, its motion
#      blur on: tests/blender/restore.py, which watches the Eevee settings
#      the add-on touches);
#      --engine scene on a Workbench scene renders with Cycles, with a note.
#   4. --engine eevee with a job asking for positions (guide.position):
#      exit 2 naming --engine eevee and guide.position, no EXR rendered.
#   5. --paint-frame 1 with each engine: paint_0001_normals.png (view
#      space, 16-bit) agree 2 px inside the sphere (mean <= 2 levels of 255).
#
# Needs $LITBLIT and python3. Installs nothing: skips (77),
# naming it, when blender is missing (scripts/run check installs it).
set -u
here=$(cd "$(dirname "$0")" && pwd)
. "$here/blender_env.sh"
blender_start

if bl "$T/scene.log" --python "$here/scene.py" -- --out "$T/sphere.blend" \
	--kind sphere --camera persp --size 64 --frames 2 --samples 2 &&
	[ -f "$T/sphere.blend" ]; then
	ok "$(grep '^scene.py: ' "$T/scene.log" | sed 's/^scene.py: //')"
else
	bad "scene.py: the sphere scene"; tail_log "$T/scene.log"; finish
fi
"$LITBLIT" sample -o "$T/in" --size 64 >/dev/null || { bad "litblit sample"; finish; }
EX=$T/in/exemplar.png
echo '{"mode": "litsphere", "layers": ["final", "guidance"]}' >"$T/job.json"
# the scene's own Eevee sample count, which --engine eevee uses (>= 16)
EEVEE20="import bpy; bpy.context.scene.eevee.taa_render_samples = 20"

# --- 1. both engines
echo "# 1. --engine cycles, --engine eevee (no --samples)"
for e in "cycles|Cycles, 16 samples (the scene's 2 is below 16" \
	"eevee|Eevee, 20 samples (the scene's)"; do
	eng=${e%%|*} want=${e#*|}
	# --sampling closest: the same lookups for both (Cycles' default
	# rest coordinates would read the exemplar bilinear, Eevee's screen
	# clusters nearest)
	bl "$T/$eng.log" "$T/sphere.blend" --python-expr "$EEVEE20" \
		--python "$ADDON" -- --exemplar "$EX" --litblit "$LITBLIT" \
		--job "$T/job.json" --out "$T/$eng" --cache "$T/$eng-cache" --engine "$eng" \
		--sampling closest
	st=$?
	[ $st -eq 0 ] && [ -f "$T/$eng/guidance_0002.png" ] &&
		ok "--engine $eng: exit 0, frames 1-2 and their guidance" ||
		{ bad "--engine $eng: exit $st"; tail_log "$T/$eng.log"; }
	grep -qF "litblit_blender: passes: $want" "$T/$eng.log" &&
		ok "--engine $eng: stdout says '$want'" ||
		{ bad "--engine $eng: no 'passes: $want' on stdout"; grep 'passes:' "$T/$eng.log"; }
done
python3 - "$here" "$T" >"$T/exr.txt" 2>&1 <<'PY'
import sys
sys.path.insert(0, sys.argv[1])
from lbimg import read_exr
t = sys.argv[2]
for eng, pos in (("cycles", True), ("eevee", False)):
    try:
        w, h, px = read_exr("%s/%s-cache/normals_0001.exr" % (t, eng))
    except (OSError, ValueError) as e:
        print("not ok - %s EXR: %s" % (eng, e))
        continue
    names = sorted(px)
    need = ["ViewLayer.Normal.%s" % c for c in "XYZ"] + ["ViewLayer.Combined.A"]
    has_pos = any(".Position." in n for n in names)
    if all(n in px for n in need) and has_pos == pos and (w, h) == (64, 64):
        print("ok - the %s EXR: 64x64, Normal, Combined.A, %s Position"
              % (eng, "a" if pos else "no"))
    else:
        print("not ok - the %s EXR: %dx%d, channels %s" % (eng, w, h, names))
PY
tally "$T/exr.txt"
grep -q '^ok - ' "$T/exr.txt" || tail_log "$T/exr.txt"

# --- 2. the frames of the two engines agree
echo "# 2. Cycles and Eevee give the same guidance and frames"
python3 - "$here" "$T" >"$T/cmp.txt" 2>&1 <<'PY'
import sys
sys.path.insert(0, sys.argv[1])
from lbimg import read_png
t = sys.argv[2]
GUIDE_MEAN, FINAL_MEAN, AREA = 2.0, 3.0, 0.03       # the test's tolerances

def load(path):
    w, h, c, d, rows = read_png(path)
    if c != 4 or d != 8:
        raise ValueError("%s: %d channels, %d bits, not RGBA 8-bit"
                         % (path, c, d))
    return w, h, rows

def inside(rows, w, h, x, y, r=2):
    """x, y and every pixel within r of it fully covered."""
    for yy in range(y - r, y + r + 1):
        for xx in range(x - r, x + r + 1):
            if not (0 <= xx < w and 0 <= yy < h) or rows[yy][4 * xx + 3] != 255:
                return False
    return True

for f in (1, 2):
    for layer, tol in (("guidance", GUIDE_MEAN), ("frame", FINAL_MEAN)):
        name = "%s_%04d.png" % (layer, f)
        try:
            wa, ha, a = load("%s/cycles/%s" % (t, name))
            wb, hb, b = load("%s/eevee/%s" % (t, name))
        except (OSError, ValueError) as e:
            print("not ok - %s: %s" % (name, e))
            continue
        if (wa, ha) != (wb, hb):
            print("not ok - %s: %dx%d (Cycles) against %dx%d (Eevee)"
                  % (name, wa, ha, wb, hb))
            continue
        w, h = wa, ha
        area_a = sum(r[4 * x + 3] for r in a for x in range(w)) / 255.0
        area_b = sum(r[4 * x + 3] for r in b for x in range(w)) / 255.0
        tot = n = big = 0
        for y in range(h):
            for x in range(w):
                if inside(a, w, h, x, y) and inside(b, w, h, x, y):
                    for k in range(3):
                        d = abs(a[y][4 * x + k] - b[y][4 * x + k])
                        tot += d
                        n += 1
                        big = max(big, d)
        mean = tot / float(n) if n else float("inf")
        rel = abs(area_a - area_b) / max(area_a, 1.0)
        what = ("%s: mean |diff| %.2f levels (max %d) on %d pixels 2 px "
                "inside; area %.1f (Cycles) against %.1f (Eevee), %.1f %%"
                % (name, mean, big, n // 3, area_a, area_b, 100.0 * rel))
        if n >= 300 and mean <= tol and rel <= AREA:
            print("ok - " + what)
        else:
            print("not ok - %s (want <= %.1f levels, <= %.0f %%, >= 300 "
                  "pixels)" % (what, tol, 100.0 * AREA))
PY
tally "$T/cmp.txt"
grep -q '^ok - ' "$T/cmp.txt" || tail_log "$T/cmp.txt"

# --- 3. the settings are put back; the scene's engine
echo "# 3. --engine scene: the settings restored; Workbench falls back to Cycles"
bl "$T/restore.log" "$T/sphere.blend" --python "$here/restore.py" -- "$ADDON" 0 \
	--exemplar "$EX" --litblit "$LITBLIT" --out "$T/restore" --frames 1-1 \
	--engine scene --samples 4
tally "$T/restore.log"
grep -q '^ok - all' "$T/restore.log" || tail_log "$T/restore.log"
grep -qF "litblit_blender: passes: Eevee, 4 samples (--samples)" "$T/restore.log" &&
	ok "--engine scene on an Eevee scene renders with Eevee, at --samples 4" ||
	{ bad "--engine scene on an Eevee scene: no 'passes: Eevee, 4 samples'"; grep 'passes:' "$T/restore.log"; }
bl "$T/wb.log" "$T/sphere.blend" --python-expr \
	"import bpy; bpy.context.scene.render.engine = 'BLENDER_WORKBENCH'" \
	--python "$ADDON" -- --passes-only --cache "$T/wb" --frames 1 --samples 1 \
	--engine scene --surface world
st=$?
[ $st -eq 0 ] && grep -qF "note: the scene's engine BLENDER_WORKBENCH is neither Cycles nor Eevee: the passes are rendered with Cycles" "$T/wb.log" &&
	grep -qF "passes: Cycles, 1 samples (--samples)" "$T/wb.log" &&
	grep -q 'ViewLayer\.Position\.X' "$T/wb/normals_0001.exr" &&
	ok "--engine scene on a Workbench scene: Cycles (its Position pass), with a note" ||
	{ bad "--engine scene on a Workbench scene: exit $st"; tail_log "$T/wb.log"; }

# --- 4. no Position pass with Eevee
echo "# 4. --engine eevee with guide.position: refused"
echo '{"mode": "multilayer", "guide": {"position": "p.exr"}}' >"$T/pos.json"
bl "$T/pos.log" "$T/sphere.blend" --python "$ADDON" -- --exemplar "$EX" \
	--litblit "$LITBLIT" --job "$T/pos.json" --out "$T/pos" --cache "$T/pos-cache" \
	--engine eevee
st=$?
m="--engine eevee: Eevee has no Position pass, which the job's guide.position asks for"
[ $st -eq 2 ] && grep -qF "litblit_blender: error: $m" "$T/pos.log" &&
	! ls "$T/pos-cache"/*.exr >/dev/null 2>&1 &&
	ok "exit 2, '$m', no EXR rendered" ||
	{ bad "--engine eevee with guide.position: exit $st"; tail_log "$T/pos.log"; }

# Eevee carries no surface positions (no Position pass; its AOVs' edge
# is not its alpha's): the default rest is screen clusters with a note
# (section 1's run), --surface rest asked is a usage error
grep -qF "note: Eevee's passes carry no surface positions: screen clusters" "$T/eevee.log" &&
	ok "--engine eevee: the default --surface rest becomes screen clusters, with a note" ||
	bad "--engine eevee: no note about the surface positions"
bl "$T/srest.log" "$T/sphere.blend" --python "$ADDON" -- --exemplar "$EX" \
	--litblit "$LITBLIT" --job "$T/job.json" --out "$T/srest" --cache "$T/srest-cache" \
	--engine eevee --surface rest
st=$?
m="--surface rest with --engine eevee: the passes of Eevee carry no surface positions litblit takes"
[ $st -eq 2 ] && grep -qF "litblit_blender: error: $m" "$T/srest.log" &&
	! ls "$T/srest-cache"/*.exr >/dev/null 2>&1 &&
	ok "--engine eevee --surface rest: exit 2, '$m', no EXR rendered" ||
	{ bad "--engine eevee --surface rest: exit $st"; tail_log "$T/srest.log"; }

# --- 5. the paint-over export with Eevee
echo "# 5. --paint-frame 1 --engine eevee: the same view-space normals"
for eng in cycles eevee; do
	bl "$T/paint-$eng.log" "$T/sphere.blend" --python "$ADDON" -- --paint-frame 1 \
		--out "$T/paint-$eng" --engine "$eng" ||
		{ bad "--paint-frame 1 --engine $eng: exit $?"; tail_log "$T/paint-$eng.log"; }
done
python3 - "$here" "$T" >"$T/paint.txt" 2>&1 <<'PY'
import sys
sys.path.insert(0, sys.argv[1])
from lbimg import read_png
t = sys.argv[2]
try:
    a = read_png(t + "/paint-cycles/paint_0001_normals.png")
    b = read_png(t + "/paint-eevee/paint_0001_normals.png")
except (OSError, ValueError) as e:
    print("not ok - paint_0001_normals.png: %s" % e)
    sys.exit(0)
w, h, c, d, ra = a
rb = b[4]
tot = n = 0
for y in range(2, h - 2):
    for x in range(2, w - 2):
        if all(r[yy][4 * xx + 3] == 65535 for r in (ra, rb)
               for yy in range(y - 2, y + 3) for xx in range(x - 2, x + 3)):
            for k in range(3):
                tot += abs(ra[y][4 * x + k] - rb[y][4 * x + k])
                n += 1
mean = tot / float(n) / 257.0 if n else float("inf")
what = ("paint_0001_normals.png (%dx%d, %d-bit): mean |diff| %.2f levels of "
        "255 on %d pixels 2 px inside" % (w, h, d, mean, n // 3))
print(("ok - " if (w, h, c, d) == b[:4] and n >= 300 and mean <= 2.0
       else "not ok - ") + what)
PY
tally "$T/paint.txt"
grep -q '^ok - ' "$T/paint.txt" || tail_log "$T/paint.txt"

finish
