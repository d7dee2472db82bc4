"""Build the Blender tests' scenes procedurally and save them as .blend files.

Run inside Blender (3.4 and up):

    blender -b --factory-startup --python tests/blender/scene.py -- \
        --kind sphere|figure|orbit|moving|deform|bend|text --camera ortho|persp --out SCENE.blend \
        [--size PX] [--frames N] [--start F] [--samples N] [--step DEG] [--checker N]
        [--sun-view X,Y,Z;... | --point-view X,Y,Z;...]

sphere: a unit sphere at the origin (an icosphere) whose shading normal
        is the exact one where each ray enters the sphere (see
        ray_sphere_normal()), so that its view-space normals are the same
        from every direction, up to float rounding and the tessellation of
        the silhouette (which moves coverage by < 1e-4 px).
        The camera orbits it, one oblique direction per frame (elevation
        and azimuth both change), aimed with a Track To constraint.
figure: a subdivided Suzanne and a torus (shading normal: the true,
        faceted normal, see material()), with an oblique, rolled camera
        moving frame to frame (keyframed location and rotation).
orbit:  the figure's objects, smooth-shaded, with the camera orbiting
        them: --step degrees of azimuth per frame at 20 degrees of
        elevation, aimed at the origin (a view transition, for the
        coherence benchmark).
bend:   a subdivided cylinder (with UVs) lying along x, bent about z by
        a Simple Deform (Bend) modifier whose angle is keyframed 0, 45,
        90 degrees, ... (--step overrides 45) under a still camera
        looking down -z: a figure that deforms (the rest-coordinate
        tests: its Generated coordinates stay, its screen positions and
        normals change).
text:   a text object alone (no mesh: the add-on's --surface fallback).
moving: the same objects under a still camera, the monkey travelling
        across the view and turning (--step degrees and 1.5 % of the view
        per frame), the torus turning in place.
deform: the same objects under the same still camera, deforming in
        place: a Simple Deform (Twist) about the monkey's own z twists it
        by --step degrees more each frame and a Simple Deform (Bend)
        bends the torus by twice that (the coherence benchmark's figure
        that bends and twists: its surface points move on screen while
        their Generated coordinates stay).

Both write an AOV "ViewN": Blender's Vector Transform node (normal, World
to Camera) of the shading normal, the ground truth of the world->view
conversion. Blender's (Cycles') camera space looks down +z, so its z is
the negation of litblit's (+z toward the viewer); x right and y up agree.

--checker N paints the objects' diffuse colour with an N-square checker
(Generated coordinates, two far-apart colours): a beauty with detail that
only a lookup by the painting's own normals gives back (the paint-over
tests), not one by a lit sphere.

--sun-view X,Y,Z;... turns the scene's sun, renamed "Sun", frame by frame
(one direction per frame, the last one repeated) so that the direction
toward it is X,Y,Z in that frame's camera space (x right, y up, z toward
the viewer; normalised); --point-view puts a point lamp "Point" instead,
5 units from the origin in that direction (the --light tests).

The scene uses Cycles on the CPU, denoising off and a few samples; the
add-on sets those itself too, this only makes the .blend light to open.
"""

import argparse
import math
import sys

import bpy
from mathutils import Euler, Vector

SPHERE_DIRS = [  # (azimuth, elevation) of the camera in degrees, per frame
    (35.0, 25.0), (140.0, 55.0), (-70.0, -35.0), (215.0, 70.0),
    (300.0, -60.0), (10.0, 5.0),
]
FIGURE_VIEWS = [  # location, rotation (XYZ Euler, degrees) per frame
    ((6.0, -6.5, 4.0), (62.0, 8.0, 43.0)),
    ((-7.0, -5.0, 3.0), (70.0, -12.0, -52.0)),
    ((2.0, 8.0, -3.5), (112.0, 20.0, 168.0)),
    ((7.5, 3.0, 5.5), (48.0, -5.0, 112.0)),
]


def args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="scene.py")
    p.add_argument("--kind", choices=("sphere", "figure", "orbit", "moving",
                                      "deform", "bend", "text"),
                   default="sphere")
    p.add_argument("--step", type=float, default=2.0,
                   help="orbit, moving: degrees per frame (default 2)")
    p.add_argument("--camera", choices=("ortho", "persp"), default="ortho")
    p.add_argument("--out", required=True)
    p.add_argument("--size", type=int, default=96)
    p.add_argument("--height", type=int, default=0,
                   help="image height (default: --size)")
    p.add_argument("--frames", type=int, default=4)
    p.add_argument("--start", type=int, default=1)
    p.add_argument("--samples", type=int, default=2)
    p.add_argument("--checker", type=float, default=0.0,
                   help="a checker of this scale as the diffuse colour")
    p.add_argument("--sun-view", help="X,Y,Z;...: the sun's direction per "
                   "frame in camera space")
    p.add_argument("--point-view", help="X,Y,Z;...: a point lamp's "
                   "direction from the origin per frame in camera space")
    return p.parse_args(argv)


def clear():
    for ob in list(bpy.data.objects):
        bpy.data.objects.remove(ob, do_unlink=True)
    for coll in (bpy.data.meshes, bpy.data.materials, bpy.data.cameras,
                 bpy.data.lights):
        for d in list(coll):
            coll.remove(d)


def ray_sphere_normal(nt, geo, centre, radius):
    """Shader nodes of the exact sphere normal where this pixel sample's
    ray enters the sphere (centre, radius), whatever the mesh under it:
    o = P - c, I = Incoming (unit, toward the eye), s = o.I - sqrt((o.I)^2
    - o.o + r^2), n = normalize(o - s I). It depends on the ray alone, so
    every camera direction sees the same view-space normals (a normal
    from the mesh, smooth or interpolated, would carry its tessellation,
    up to 2e-3 near the rim at 6 subdivisions)."""
    def vmath(op, a, b=None):
        n = nt.nodes.new("ShaderNodeVectorMath")
        n.operation = op
        for i, v in enumerate((a, b)):
            if v is None:
                continue
            if isinstance(v, tuple):
                n.inputs[i].default_value = v
            else:
                nt.links.new(v, n.inputs[i])
        return n

    def math_(op, a, b=None):
        n = nt.nodes.new("ShaderNodeMath")
        n.operation = op
        for i, v in enumerate((a, b)):
            if v is None:
                continue
            if isinstance(v, float):
                n.inputs[i].default_value = v
            else:
                nt.links.new(v, n.inputs[i])
        return n.outputs[0]

    inc = geo.outputs["Incoming"]
    o = vmath("SUBTRACT", geo.outputs["Position"], tuple(centre)).outputs["Vector"]
    oi = vmath("DOT_PRODUCT", o, inc).outputs["Value"]
    oo = vmath("DOT_PRODUCT", o, o).outputs["Value"]
    disc = math_("ADD", math_("SUBTRACT", math_("MULTIPLY", oi, oi), oo),
                 float(radius * radius))
    root = math_("SQRT", math_("MAXIMUM", disc, 0.0))
    sv = math_("SUBTRACT", oi, root)
    scaled = nt.nodes.new("ShaderNodeVectorMath")
    scaled.operation = "SCALE"
    nt.links.new(inc, scaled.inputs[0])
    nt.links.new(sv, scaled.inputs["Scale"])
    x = vmath("SUBTRACT", o, scaled.outputs["Vector"]).outputs["Vector"]
    return vmath("NORMALIZE", x).outputs["Vector"]


def checker(m, scale):
    """m's diffuse colour from a checker texture of this scale."""
    nt = m.node_tree
    bsdf = next(n for n in nt.nodes if n.type == "BSDF_DIFFUSE")
    tex = nt.nodes.new("ShaderNodeTexChecker")
    tex.inputs["Scale"].default_value = scale
    tex.inputs["Color1"].default_value = (0.9, 0.55, 0.1, 1.0)
    tex.inputs["Color2"].default_value = (0.05, 0.15, 0.6, 1.0)
    coord = nt.nodes.new("ShaderNodeTexCoord")
    nt.links.new(coord.outputs["Generated"], tex.inputs["Vector"])
    nt.links.new(tex.outputs["Color"], bsdf.inputs["Color"])


def material(name, analytic_centre=None, smooth=False):
    """Diffuse material; its shading normal (the analytic sphere normal
    when analytic_centre is given, else the geometry's) also goes to the
    AOV ViewN through Vector Transform World -> Camera."""
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    nt = m.node_tree
    for n in list(nt.nodes):
        nt.nodes.remove(n)
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    bsdf = nt.nodes.new("ShaderNodeBsdfDiffuse")
    geo = nt.nodes.new("ShaderNodeNewGeometry")
    if analytic_centre is not None:
        normal = ray_sphere_normal(nt, geo, analytic_centre, 1.0)
    elif smooth:
        # the interpolated normal of the smooth-shaded mesh (orbit,
        # moving: a character's normal pass, no facets)
        normal = geo.outputs["Normal"]
    else:
        # the true (geometric) normal: Cycles bends a BSDF's shading normal
        # at grazing angles (ensure_valid_reflection) before it goes to the
        # Normal pass, which the AOV could not follow; the true normal is
        # never bent, so the pass and the AOV see the same vector
        normal = geo.outputs["True Normal"]
    nt.links.new(normal, bsdf.inputs["Normal"])
    nt.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    vt = nt.nodes.new("ShaderNodeVectorTransform")
    vt.vector_type = "NORMAL"
    vt.convert_from = "WORLD"
    vt.convert_to = "CAMERA"
    nt.links.new(normal, vt.inputs["Vector"])
    aov = nt.nodes.new("ShaderNodeOutputAOV")
    aov.name = "ViewN"
    if hasattr(aov, "aov_name"):
        aov.aov_name = "ViewN"
    nt.links.new(vt.outputs["Vector"], aov.inputs["Color"])
    return m


def figure_objects(smooth):
    """The figure: a subdivided Suzanne and a torus, shaded by material();
    smooth: its interpolated normal, else the true (faceted) one."""
    bpy.ops.mesh.primitive_monkey_add(size=2.0, location=(0, 0, 0.2),
                                      rotation=(0.3, 0.1, 0.5))
    mk = bpy.context.active_object
    mk.modifiers.new("Subsurf", "SUBSURF").levels = 2
    bpy.ops.object.shade_smooth()
    bpy.ops.mesh.primitive_torus_add(location=(0.9, -0.6, -0.9),
                                     rotation=(1.0, 0.4, 0.0),
                                     major_radius=0.9, minor_radius=0.3)
    to = bpy.context.active_object
    bpy.ops.object.shade_smooth()
    m = material("FigureN", smooth=smooth)
    mk.data.materials.append(m)
    to.data.materials.append(m)
    return mk, to


def aim_at_origin(sc, cam):
    """A Track To constraint: the camera's -Z at the origin, Y up."""
    target = bpy.data.objects.new("Target", None)
    sc.collection.objects.link(target)
    tr = cam.constraints.new("TRACK_TO")
    tr.target = target
    tr.track_axis = "TRACK_NEGATIVE_Z"
    tr.up_axis = "UP_Y"


def lamp_in_view(sc, cam, light, spec, start, frames, point):
    """Keyframe `light` so that, at each frame, the direction toward it
    (a sun's +Z axis; a point lamp's place, seen from the origin) is the
    listed camera-space direction of that frame."""
    dirs = [Vector([float(v) for v in d.split(",")]).normalized()
            for d in spec.split(";")]
    for i in range(frames):
        sc.frame_set(start + i)
        cm = cam.evaluated_get(bpy.context.evaluated_depsgraph_get())
        w = cm.matrix_world.to_3x3().normalized() @ dirs[min(i, len(dirs) - 1)]
        if point:
            light.location = 5.0 * w
            light.keyframe_insert("location", frame=start + i)
        else:
            light.rotation_euler = w.to_track_quat("Z", "Y").to_euler()
            light.keyframe_insert("rotation_euler", frame=start + i)


def main():
    a = args()
    clear()
    sc = bpy.context.scene
    vl = bpy.context.view_layer
    if not any(v.name == "ViewN" for v in vl.aovs):
        aov = vl.aovs.add()
        aov.name = "ViewN"
        aov.type = "COLOR"

    r = sc.render
    r.engine = "CYCLES"
    sc.cycles.device = "CPU"
    sc.cycles.samples = a.samples
    sc.cycles.use_denoising = False
    r.resolution_x = a.size
    r.resolution_y = a.height or a.size
    r.resolution_percentage = 100
    r.fps = 24
    sc.frame_start = a.start
    sc.frame_end = a.start + a.frames - 1
    sc.frame_current = a.start

    cam_data = bpy.data.cameras.new("Camera")
    cam = bpy.data.objects.new("Camera", cam_data)
    sc.collection.objects.link(cam)
    sc.camera = cam
    light = bpy.data.objects.new("Light", bpy.data.lights.new("Light", "SUN"))
    light.rotation_euler = Euler((math.radians(40), 0, math.radians(30)))
    sc.collection.objects.link(light)

    if a.kind == "sphere":
        bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=6, radius=1.0,
                                              location=(0, 0, 0))
        ob = bpy.context.active_object
        ob.name = "Sphere"
        bpy.ops.object.shade_smooth()
        ob.data.materials.append(material("SphereN", (0.0, 0.0, 0.0)))
        if a.checker > 0:
            checker(ob.data.materials[0], a.checker)
        if a.camera == "ortho":
            cam_data.type = "ORTHO"
            cam_data.ortho_scale = 2.4
        else:
            cam_data.lens = 50.0
        aim_at_origin(sc, cam)
        dist = 6.0
        for i in range(a.frames):
            az, el = SPHERE_DIRS[i % len(SPHERE_DIRS)]
            az, el = math.radians(az), math.radians(el)
            cam.location = Vector((dist * math.cos(el) * math.cos(az),
                                   dist * math.cos(el) * math.sin(az),
                                   dist * math.sin(el)))
            cam.keyframe_insert("location", frame=a.start + i)
    elif a.kind in ("bend", "text"):
        cam_data.type = "ORTHO"
        cam_data.ortho_scale = 4.0
        cam.location = Vector((0.0, 0.0, 6.0))
        if a.kind == "text":
            bpy.ops.object.text_add(location=(-1.5, -0.4, 0.0))
            ob = bpy.context.active_object
            ob.data.body = "Lb"
            ob.data.size = 1.8
            ob.data.extrude = 0.1
            ob.data.materials.append(material("TextN", smooth=True))
        else:
            bpy.ops.mesh.primitive_cylinder_add(vertices=32, radius=0.35,
                                                depth=3.0, rotation=(0, math.pi / 2, 0))
            ob = bpy.context.active_object
            ob.name = "Bend"
            bpy.ops.object.transform_apply(rotation=True)
            bpy.ops.object.mode_set(mode="EDIT")
            bpy.ops.mesh.select_all(action="SELECT")
            bpy.ops.mesh.subdivide(number_cuts=16)
            bpy.ops.object.mode_set(mode="OBJECT")
            bpy.ops.object.shade_smooth()
            ob.rotation_euler = Euler((math.radians(35), 0, 0))
            ob.data.materials.append(material("BendN", smooth=True))
            mod = ob.modifiers.new("Bend", "SIMPLE_DEFORM")
            mod.deform_method = "BEND"
            mod.deform_axis = "Z"
            step = a.step if a.step != 2.0 else 45.0
            for i in range(a.frames):
                mod.angle = math.radians(step * i)
                ob.keyframe_insert('modifiers["Bend"].angle', frame=a.start + i)
    elif a.kind in ("orbit", "moving", "deform"):
        mk, to = figure_objects(smooth=True)
        if a.camera == "ortho":
            cam_data.type = "ORTHO"
            cam_data.ortho_scale = 4.0
        else:
            cam_data.lens = 75.0
        aim_at_origin(sc, cam)
        el = math.radians(20.0)
        for i in range(a.frames):
            az = math.radians(-60.0 + (a.step * i if a.kind == "orbit" else 0.0))
            cam.location = Vector((7.0 * math.cos(el) * math.cos(az),
                                   7.0 * math.cos(el) * math.sin(az),
                                   7.0 * math.sin(el)))
            cam.keyframe_insert("location", frame=a.start + i)
            if a.kind == "moving":
                t = i - (a.frames - 1) / 2.0
                mk.location = Vector((0.0675 * t * math.sin(az),
                                      -0.0675 * t * math.cos(az), 0.2))
                mk.rotation_euler = Euler((0.3, 0.1, 0.5 + math.radians(a.step) * i))
                to.rotation_euler = Euler((1.0 + math.radians(a.step) * i, 0.4, 0.0))
                for ob in (mk, to):
                    ob.keyframe_insert("location", frame=a.start + i)
                    ob.keyframe_insert("rotation_euler", frame=a.start + i)
        if a.kind == "deform":
            for ob, method, k in ((mk, "TWIST", 1.0), (to, "BEND", 2.0)):
                mod = ob.modifiers.new("Deform", "SIMPLE_DEFORM")
                mod.deform_method = method
                mod.deform_axis = "Z"
                for i in range(a.frames):
                    mod.angle = math.radians(k * a.step * i)
                    ob.keyframe_insert('modifiers["Deform"].angle', frame=a.start + i)
    else:
        mk, to = figure_objects(smooth=False)
        if a.camera == "ortho":
            cam_data.type = "ORTHO"
            cam_data.ortho_scale = 4.5
        else:
            cam_data.lens = 35.0
        for i in range(a.frames):
            loc, rot = FIGURE_VIEWS[i % len(FIGURE_VIEWS)]
            cam.location = Vector(loc)
            cam.rotation_euler = Euler([math.radians(v) for v in rot])
            # the view must contain the figure: aim -Z at the origin, keep
            # the listed roll about the view axis
            d = (Vector((0, 0, 0)) - cam.location).normalized()
            q = d.to_track_quat("-Z", "Y")
            roll = Euler((0, 0, math.radians(rot[1])))
            cam.rotation_euler = (q.to_matrix().to_4x4() @
                                  roll.to_matrix().to_4x4()).to_euler()
            cam.keyframe_insert("location", frame=a.start + i)
            cam.keyframe_insert("rotation_euler", frame=a.start + i)
    if a.sun_view or a.point_view:
        if a.point_view:
            light.data.type = "POINT"
            light.name = "Point"
        else:
            light.name = "Sun"
        lamp_in_view(sc, cam, light, a.sun_view or a.point_view, a.start,
                     a.frames, bool(a.point_view))
    # constant interpolation: every frame is exactly one listed view
    for ob in sc.objects:
        if ob.animation_data and ob.animation_data.action:
            for fc in ob.animation_data.action.fcurves:
                for kp in fc.keyframe_points:
                    kp.interpolation = "CONSTANT"
    sc.frame_set(a.start)
    bpy.ops.wm.save_as_mainfile(filepath=a.out)
    print("scene.py: saved %s (%s, %s camera, frames %d-%d, %dx%d)"
          % (a.out, a.kind, a.camera, sc.frame_start, sc.frame_end,
             r.resolution_x, r.resolution_y))


main()
