"""Inside Blender: install and enable the add-on as Preferences > Add-ons >
Install does, and press the panel's "Export frame for painting" button
(its operator, in background mode) at the scene's current frame.

    blender -b --factory-startup SCENE.blend --python tests/blender/paint_ui.py -- \
        ADDON.py OUTDIR FRAME

Prints "ok - ..." / "not ok - ..." lines; exits 0 when all passed.
"""

import os
import sys

import addon_utils
import bpy

addon_path, out_dir, frame = sys.argv[sys.argv.index("--") + 1:][:3]
frame = int(frame)
failed = 0


def check(cond, what, detail=""):
    global failed
    if not cond:
        failed += 1
    print(("ok - " if cond else "not ok - ") + what
          + ("" if cond or not detail else ": %s" % (detail,)))
    sys.stdout.flush()


bpy.ops.preferences.addon_install(filepath=addon_path, overwrite=True)
addon_utils.enable("litblit_blender", default_set=True)
try:
    label = bpy.ops.render.litblit_paint_export.get_rna_type().name
except (AttributeError, KeyError):
    label = None
check(label == "Export frame for painting",
      "operator render.litblit_paint_export, labelled %r" % label)
# the button is in the panel: draw it into a layout that records operators
drawn = []


class _Layout:
    use_property_split = use_property_decorate = False

    def operator(self, idname, **kw):
        drawn.append(idname)

    def prop(self, data, name, **kw):
        drawn.append(name)

    def column(self, **kw):
        return self

    def __getattr__(self, name):
        return lambda *a, **kw: None


class _Panel:
    layout = _Layout()


bpy.types.LITBLIT_PT_render.draw(_Panel(), bpy.context)
check("render.litblit_paint_export" in drawn,
      "the panel draws the Export frame for painting button", drawn)
check("surface" in drawn and drawn.index("surface") > drawn.index("engine"),
      "the panel draws the Surface choice after the engine", drawn)
sc = bpy.context.scene
if label is None:
    sys.exit(1)
# the Surface choice reaches the run's options: rest (the default, which
# Eevee turns into screen) as the add-on's default, the others as asked
mod = sys.modules["litblit_blender"]
sc.litblit.exemplar = addon_path      # any file: only the options are read
sc.litblit.out_dir = out_dir
got = {}
for s in ("rest", "uv", "world", "screen"):
    sc.litblit.surface = s
    got[s] = mod._ui_options(bpy.context).get("surface", "missing")
check(got == {"rest": None, "uv": "uv", "world": "world", "screen": "screen"},
      "the Surface choice gives the run's surface: %r" % got)
sc.litblit.surface = "rest"
sc.litblit.exemplar = ""
sc.litblit.out_dir = out_dir
sc.litblit.samples = 4
sc.render.engine = "BLENDER_WORKBENCH"
sc.frame_set(frame)
res = bpy.ops.render.litblit_paint_export()
want = ["paint_%04d.png" % frame, "paint_%04d_normals.png" % frame]
have = sorted(os.listdir(out_dir)) if os.path.isdir(out_dir) else []
check("FINISHED" in res and have == want,
      "the button wrote %s at the current frame %d" % (", ".join(want), frame),
      "%s, files %s" % (res, have))
check(sc.render.engine == "BLENDER_WORKBENCH" and sc.frame_current == frame,
      "the engine (%s) and the current frame (%d) are back"
      % (sc.render.engine, sc.frame_current))
addon_utils.disable("litblit_blender", default_set=True)
sys.exit(1 if failed else 0)
