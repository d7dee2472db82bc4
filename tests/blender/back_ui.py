"""Inside Blender (-b): the panel's Load into and Animation settings through
the Render button's operator (render.litblit; in background mode it runs
execute(), the whole run blocking). Prints "ok - ..." / "not ok - ..."
lines; exits 0 when all passed.

    blender -b SCENE.blend --python tests/blender/back_ui.py -- \
        ADDON.py LITBLIT EXEMPLAR OUTDIR ANIMATION.webp CHANNEL

Checks: the operator finishes; the image sequence datablock named after
the output folder, a sequencer strip and a compositor Image node of it;
the strip on CHANNEL (the first one free over its frames); the animation
file is a RIFF/WEBP; a second press adds no second strip or
node; an Animation setting of another kind is refused before rendering,
naming the setting; the .blend is not saved (the user saves it).
"""

import importlib.util
import os
import sys

import bpy

addon_path, litblit, exemplar, out_dir, anim, channel = \
    sys.argv[sys.argv.index("--") + 1:][:6]
failed = 0


def check(cond, msg):
    global failed
    if not cond:
        failed += 1
    print(("ok - " if cond else "not ok - ") + "panel: " + msg, flush=True)


spec = importlib.util.spec_from_file_location("litblit_blender", addon_path)
mod = importlib.util.module_from_spec(spec)
sys.modules["litblit_blender"] = mod
spec.loader.exec_module(mod)
mod.register()
sc = bpy.context.scene
st = sc.litblit
st.litblit_path = litblit
st.exemplar = exemplar
st.out_dir = out_dir
st.samples = 8
st.mode = "litsphere"
st.load_into = {"VSE", "COMPOSITOR"}
st.animation = anim
blend = bpy.data.filepath
mtime = os.path.getmtime(blend)
name = os.path.basename(os.path.normpath(out_dir))

for press in (1, 2):
    r = bpy.ops.render.litblit()
    check(r == {"FINISHED"}, "press %d: the operator %s" % (press, r))
img = bpy.data.images.get(name)
check(img is not None and img.source == "SEQUENCE" and
      os.path.realpath(img.filepath) == os.path.realpath(
          os.path.join(out_dir, "frame_%04d.png" % sc.frame_start)),
      "the image sequence %r: %s" % (name, img and (img.source, img.filepath)))
sed = sc.sequence_editor
strips = [s for s in sed.sequences_all if s.name.startswith(name)] if sed else []
check([s.name for s in strips] == [name],
      "one sequencer strip after two presses: %s" % [s.name for s in strips])
check([s.channel for s in strips] == [int(channel)],
      "the strip on channel %s, the first free one over its frames: %s"
      % (channel, [(s.name, s.channel) for s in sed.sequences_all]))
nodes = [n.name for n in sc.node_tree.nodes
         if n.bl_idname == "CompositorNodeImage" and
         n.name.startswith(name)] if sc.node_tree else []
check(nodes == [name], "one compositor Image node after two presses: %s" % nodes)
try:
    with open(anim, "rb") as f:
        head = f.read(12)
except OSError as e:
    head = str(e).encode()
check(head[:4] == b"RIFF" and head[8:12] == b"WEBP",
      "the Animation setting's file is a WebP (%r)" % head)
st.animation = os.path.join(os.path.dirname(anim), "x.avi")
try:
    mod._ui_options(bpy.context)
    check(False, "an Animation x.avi was accepted")
except mod.LitblitError as e:
    check("Animation" in str(e) and "x.avi" in str(e) and ".webp" in str(e),
          "Animation x.avi refused before rendering: %s" % e)
check(os.path.getmtime(blend) == mtime, "the .blend was not saved")
sys.exit(1 if failed else 0)
