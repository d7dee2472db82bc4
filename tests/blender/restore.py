"""Inside Blender: give the scene a user's own render settings (none of
which the add-on wants), run the add-on's headless entry point in this
session, and check that every setting is back afterwards and that the
exit status is the expected one.

    blender -b SCENE.blend --python tests/blender/restore.py -- \
        ADDON.py EXPECTED_STATUS [--break-render] [add-on arguments...]

--break-render makes Blender's own render fail after the add-on has
changed the settings (denoising on, which Debian's build cannot do).

Prints "ok - ..." / "not ok - ..." lines; exits 0 when all passed.
"""

import importlib.util
import sys

import bpy

argv = sys.argv[sys.argv.index("--") + 1:]
addon_path, expected, addon_args = argv[0], int(argv[1]), argv[2:]
break_render = "--break-render" in addon_args
if break_render:
    addon_args.remove("--break-render")

spec = importlib.util.spec_from_file_location("litblit_blender_under_test",
                                              addon_path)
mod = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mod)

if break_render:
    # a render that fails in Blender itself, after the add-on changed the
    # settings: denoising, which Debian's build (no OpenImageDenoise)
    # refuses with "Build without OpenImageDenoiser"
    prepare = mod.prepare_render

    def broken(scene, view_layer, samples, guard, **kw):
        prepare(scene, view_layer, samples, guard, **kw)
        guard.set(scene.cycles, "use_denoising", True)
    mod.prepare_render = broken

sc = bpy.context.scene
r = sc.render
im = r.image_settings
vl = bpy.context.view_layer
other = sc.view_layers.new("Other")

# a user's settings: a PNG animation with Eevee, many samples, ...
r.engine = "BLENDER_EEVEE"
sc.cycles.samples = 77
sc.cycles.use_denoising = True
sc.eevee.taa_render_samples = 20      # --engine eevee|scene: the scene's own
sc.eevee.use_motion_blur = True
im.file_format = "PNG"
im.color_mode = "RGB"
im.color_depth = "16"
im.compression = 35
im.exr_codec = "PIZ"
r.filepath = "//renders/shot_####"
r.film_transparent = False
r.use_compositing = True
r.use_sequencer = True
r.use_motion_blur = True
r.use_border = True
r.use_multiview = False
r.use_stamp = True
r.use_file_extension = True
r.use_overwrite = False
r.use_placeholder = True
vl.use_pass_normal = False
vl.use_pass_position = False
other.use = True
sc.frame_set(sc.frame_start + 1)

WATCH = [
    (r, "engine"), (sc.cycles, "samples"), (sc.cycles, "use_denoising"),
    (sc.eevee, "taa_render_samples"), (sc.eevee, "use_motion_blur"),
    (im, "file_format"), (im, "color_mode"), (im, "color_depth"),
    (im, "compression"), (im, "exr_codec"), (r, "filepath"),
    (r, "film_transparent"), (r, "use_compositing"), (r, "use_sequencer"),
    (r, "use_motion_blur"), (r, "use_border"), (r, "use_multiview"),
    (r, "use_stamp"), (r, "use_file_extension"), (r, "use_overwrite"),
    (r, "use_placeholder"), (r, "resolution_x"), (r, "resolution_y"),
    (r, "resolution_percentage"), (sc, "frame_start"), (sc, "frame_end"),
    (sc, "frame_current"), (sc, "frame_step"), (vl, "use"),
    (vl, "use_pass_combined"), (vl, "use_pass_normal"),
    (vl, "use_pass_position"), (other, "use"), (sc, "camera"),
]


def trees():
    """Every material's node tree (node types, names, labels and links,
    sorted) and every view layer's AOVs: what --surface rest|uv adds
    while it renders, and must remove afterwards, also on errors."""
    out = {}
    for m in bpy.data.materials:
        if m.node_tree is None:
            continue
        nt = m.node_tree
        out["material " + m.name] = (
            sorted((n.bl_idname, n.name, n.label) for n in nt.nodes),
            sorted((ln.from_node.name, ln.from_socket.identifier,
                    ln.to_node.name, ln.to_socket.identifier)
                   for ln in nt.links))
    for v in sc.view_layers:
        out["view layer %s AOVs" % v.name] = (
            [(a.name, a.type) for a in v.aovs], v.active_aov_index)
    return out


def snapshot():
    return [getattr(o, a) for o, a in WATCH] + [trees()]


before = snapshot()
cam_before = [list(row) for row in sc.camera.matrix_world]
status = mod.main(addon_args)
after = snapshot()
if break_render and status == 0:
    print("# this Blender has OpenImageDenoise: its render did not fail, "
          "the failing-render case is not tested")
    expected = 0
cam_after = [list(row) for row in sc.camera.matrix_world]

failed = 0
what = " ".join(addon_args)
if status == expected:
    print("ok - the add-on returned %d (%s)" % (status, what))
else:
    failed += 1
    print("not ok - the add-on returned %d, not %d (%s)" % (status, expected,
                                                          what))
changed = ["%s.%s: %r -> %r" % (type(o).__name__, a, b, c)
           for (o, a), b, c in zip(WATCH, before, after) if b != c]
for k in sorted(set(before[-1]) | set(after[-1])):
    if before[-1].get(k) != after[-1].get(k):
        changed.append("%s: %r -> %r" % (k, before[-1].get(k),
                                         after[-1].get(k)))
if cam_before != cam_after:
    changed.append("camera matrix_world")
if changed:
    failed += 1
    print("not ok - settings not restored after status %d: %s"
          % (status, "; ".join(changed)))
else:
    print("ok - all %d watched settings, the node trees of %d materials "
          "and the AOVs restored after status %d"
          % (len(WATCH) + 1, len(bpy.data.materials), status))
sys.stdout.flush()
sys.exit(1 if failed else 0)
