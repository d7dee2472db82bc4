# Blender 3.4 (blender -b --factory-startup --python THIS -- OUTDIR): a
# smooth sphere and a torus before an orthographic camera that looks down
# -z, so the Normal pass (world space) is also the camera's view space;
# Cycles on the CPU, one sample, 64 x 48, a transparent film. It writes the
# Normal pass as Blender writes EXRs:
#   OUTDIR/ml_<depth>_<codec>.exr   the render as a multilayer OpenEXR
#                                   (ViewLayer.Normal.X/Y/Z, Combined.A, ...)
#   OUTDIR/sl_<depth>_<codec>.exr   the render as a single-layer OpenEXR,
#                                   RGBA: the compositor's Set Alpha of the
#                                   Normal pass by the alpha (R, G, B, A)
#   OUTDIR/fo_rgb/Normal0001.exr    a File Output node, single layer, RGB
#   OUTDIR/fo_ml0001.exr            a File Output node, multilayer (Normal.X/Y/Z)
# depth 16 is half, 32 float.
import os
import sys

import bpy

out = sys.argv[sys.argv.index("--") + 1]
scene = bpy.context.scene
for o in list(scene.objects):
    bpy.data.objects.remove(o, do_unlink=True)

bpy.ops.mesh.primitive_uv_sphere_add(radius=1.0, location=(-0.35, 0.0, 0.0),
                                     segments=48, ring_count=24)
bpy.ops.object.shade_smooth()
bpy.ops.mesh.primitive_torus_add(location=(0.9, 0.1, 0.6), major_radius=0.55,
                                 minor_radius=0.2, rotation=(1.1, 0.4, 0.0))
bpy.ops.object.shade_smooth()
bpy.ops.object.camera_add(location=(0.0, 0.0, 10.0), rotation=(0.0, 0.0, 0.0))
cam = bpy.context.object
cam.data.type = "ORTHO"
cam.data.ortho_scale = 3.4
scene.camera = cam

scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = 1
scene.cycles.use_denoising = False
scene.render.resolution_x = 64
scene.render.resolution_y = 48
scene.render.resolution_percentage = 100
scene.render.film_transparent = True
scene.render.threads_mode = "FIXED"
scene.render.threads = 1
layer = scene.view_layers[0]
layer.use_pass_normal = True
scene.frame_set(1)

# the compositor: Set Alpha(Normal, Alpha) to the Composite, and two File
# Output nodes
scene.use_nodes = True
tree = scene.node_tree
for n in list(tree.nodes):
    tree.nodes.remove(n)
rl = tree.nodes.new("CompositorNodeRLayers")
setalpha = tree.nodes.new("CompositorNodeSetAlpha")
comp = tree.nodes.new("CompositorNodeComposite")
tree.links.new(rl.outputs["Normal"], setalpha.inputs["Image"])
tree.links.new(rl.outputs["Alpha"], setalpha.inputs["Alpha"])
tree.links.new(setalpha.outputs["Image"], comp.inputs["Image"])


def file_output(sub, fmt, mode):
    fo = tree.nodes.new("CompositorNodeOutputFile")
    fo.base_path = os.path.join(out, sub)
    fo.format.file_format = fmt
    fo.format.color_mode = mode
    fo.format.color_depth = "16"
    fo.format.exr_codec = "ZIP"
    fo.file_slots[0].path = "Normal"
    fo.layer_slots[0].name = "Normal"
    tree.links.new(rl.outputs["Normal"], fo.inputs[0])
    return fo


def render(path, fmt, depth, codec, compositing):
    s = scene.render.image_settings
    s.file_format = fmt
    s.color_mode = "RGBA"
    s.color_depth = depth
    s.exr_codec = codec
    scene.render.use_compositing = compositing
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)


fo1 = file_output("fo_rgb", "OPEN_EXR", "RGB")
fo2 = file_output("fo_ml", "OPEN_EXR_MULTILAYER", "RGBA")
render(os.path.join(out, "sl_16_ZIP.exr"), "OPEN_EXR", "16", "ZIP", True)
tree.nodes.remove(fo1)
tree.nodes.remove(fo2)
for depth, codec in (("32", "ZIP"), ("16", "PIZ"), ("16", "NONE"), ("16", "DWAA"),
                     ("32", "PXR24"), ("16", "B44")):
    render(os.path.join(out, "sl_%s_%s.exr" % (depth, codec)), "OPEN_EXR", depth,
           codec, True)
for depth, codec in (("16", "ZIP"), ("32", "ZIP"), ("16", "PIZ"), ("32", "NONE"),
                     ("16", "DWAB"), ("16", "RLE")):
    render(os.path.join(out, "ml_%s_%s.exr" % (depth, codec)), "OPEN_EXR_MULTILAYER",
           depth, codec, False)
