"""Inside Blender: install etc/blender/litblit_blender.py the way Preferences
> Add-ons > Install does (into $BLENDER_USER_SCRIPTS, which the caller points
at a temporary folder), enable it, check what it registers, run its Render
operator once in background mode from the panel's settings, disable it.

    blender -b --factory-startup SCENE.blend --python tests/blender/addon.py -- \
        ADDON.py LITBLIT EXEMPLAR OUTDIR

Prints "ok - ..." / "not ok - ..." lines; exits 0 when all passed.
"""

import os
import sys

import addon_utils
import bpy

addon_path, litblit, exemplar, out_dir = sys.argv[sys.argv.index("--") + 1:][:4]
failed = 0


def check(cond, what, detail=""):
    global failed
    if cond:
        print("ok - " + what)
    else:
        failed += 1
        print("not ok - %s%s" % (what, (": " + str(detail)) if detail else ""))
    sys.stdout.flush()
    return cond


res = bpy.ops.preferences.addon_install(filepath=addon_path, overwrite=True)
installed = os.path.join(bpy.utils.user_resource("SCRIPTS", path="addons"),
                         "litblit_blender.py")
check("FINISHED" in res and os.path.isfile(installed),
      "Preferences > Install put the add-on in %s" % os.path.dirname(installed),
      res)
mod = addon_utils.enable("litblit_blender", default_set=True)
check(mod is not None, "the add-on is enabled")
info = getattr(mod, "bl_info", {})
check(info.get("blender") == (3, 4, 0) and info.get("category") == "Render",
      "bl_info: blender %s, category %s" % (info.get("blender"),
                                            info.get("category")))
check(hasattr(bpy.types, "LITBLIT_PT_render")
      and bpy.types.LITBLIT_PT_render.bl_context == "render",
      "its panel is in the Render properties")
check(hasattr(bpy.ops.render, "litblit"), "operator render.litblit exists")
sc = bpy.context.scene
st = getattr(sc, "litblit", None)
check(st is not None and st.mode == "multilayer" and st.k == 200,
      "scene settings with litblit's defaults (mode multilayer, k 200)")
check(hasattr(bpy.context.window_manager, "litblit_token"),
      "the token is a window-manager property (not saved in the .blend)")

if st is not None:
    st.backend = "LOCAL"
    st.litblit_path = litblit
    st.exemplar = exemplar
    st.out_dir = out_dir
    st.samples = 1
    st.mode = "litsphere"
    st.phi_start, st.phi_end = -10.0, 10.0
    sc.render.engine = "BLENDER_WORKBENCH"
    engine = sc.render.engine
    res = bpy.ops.render.litblit()
    frames = list(range(sc.frame_start, sc.frame_end + 1))
    want = ["frame_%04d.png" % f for f in frames]
    have = sorted(os.listdir(out_dir)) if os.path.isdir(out_dir) else []
    check("FINISHED" in res and have == want,
          "the Render button (execute, background) wrote %s" % ", ".join(want),
          "%s, files %s" % (res, have))
    check(sc.render.engine == engine, "the render engine is back to %s" % engine,
          sc.render.engine)

addon_utils.disable("litblit_blender", default_set=True)
check(not hasattr(bpy.types, "LITBLIT_PT_render")
      and not hasattr(bpy.types.Scene, "litblit"),
      "disabling it unregisters the panel and the settings")
sys.exit(1 if failed else 0)
