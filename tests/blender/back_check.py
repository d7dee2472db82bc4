"""The checks of tests/blender/test_back.sh (issue 26, the result back in
Blender). Prints "ok - ..." / "not ok - ..." lines; exits 0 when all passed.

In Blender, on the .blend the add-on saved:

    blender -b SAVED.blend --python tests/blender/back_check.py -- \
        blend NAME DIR FIRST COUNT

  one image datablock NAME, source SEQUENCE, its filepath DIR's
  frame_FIRST.png, the add-on's frame range on it (litblit_frame_start,
  litblit_frame_duration), loadable (size of the frames); one sequencer
  image strip NAME over DIR's COUNT frames from FIRST; one compositor
  Image node NAME showing that image for COUNT frames from FIRST, the
  tree's own nodes still linked as before; no second datablock, strip
  or node of those files.

Anywhere (plain python3):

    python3 tests/blender/back_check.py webp FILE COUNT W H

  FILE is an animated WebP (RIFF/WEBP header, VP8X with the animation
  flag, canvas W x H) of COUNT frames (ANMF chunks).
"""

import os
import struct
import sys

failed = 0


def check(cond, msg):
    global failed
    if not cond:
        failed += 1
    print(("ok - " if cond else "not ok - ") + msg, flush=True)


def webp(path, count, w, h):
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        check(False, "animation %s: %s" % (path, e.strerror))
        return
    check(data[:4] == b"RIFF" and data[8:12] == b"WEBP" and
          struct.unpack("<I", data[4:8])[0] + 8 == len(data),
          "animation %s: a RIFF/WEBP file of %d bytes (header %r)"
          % (os.path.basename(path), len(data), data[:12]))
    chunks, i = [], 12
    while i + 8 <= len(data):
        kind, size = data[i:i + 4], struct.unpack("<I", data[i + 4:i + 8])[0]
        chunks.append((kind, data[i + 8:i + 8 + size]))
        i += 8 + size + (size & 1)
    vp8x = [b for k, b in chunks if k == b"VP8X"]
    anim = bool(vp8x) and bool(vp8x[0][0] & 0x02)
    cw = ch = None
    if vp8x and len(vp8x[0]) >= 10:
        v = vp8x[0]
        cw = 1 + int.from_bytes(v[4:7], "little")
        ch = 1 + int.from_bytes(v[7:10], "little")
    n = sum(1 for k, _ in chunks if k == b"ANMF")
    check(anim and n == count and (cw, ch) == (w, h),
          "animation: animated WebP (VP8X animation flag %s), %s x %s, %d "
          "frames (want %d frames, %d x %d)" % (anim, cw, ch, n, count, w, h))


def blend(name, folder, first, count):
    import bpy
    folder = os.path.realpath(folder)
    first_file = os.path.join(folder, "frame_%04d.png" % first)
    imgs = [i for i in bpy.data.images
            if i.source == "SEQUENCE" or i.name.startswith(name)]
    check([i.name for i in imgs] == [name],
          "one image sequence datablock, named after the job: %s"
          % [i.name for i in imgs])
    img = bpy.data.images.get(name)
    if img is None:
        return
    path = os.path.realpath(bpy.path.abspath(img.filepath))
    check(img.source == "SEQUENCE" and path == first_file,
          "image %r: source %s, filepath %s (want SEQUENCE, %s)"
          % (name, img.source, path, first_file))
    rng = (img.get("litblit_frame_start"), img.get("litblit_frame_duration"))
    check(rng == (first, count),
          "image %r: litblit_frame_start, litblit_frame_duration %s (want %s)"
          % (name, rng, (first, count)))
    sc = bpy.context.scene
    w = sc.render.resolution_x
    check(tuple(img.size) == (w, sc.render.resolution_y),
          "image %r loads: %s (the frames' size %dx%d)"
          % (name, tuple(img.size), w, sc.render.resolution_y))

    sed = sc.sequence_editor
    strips = [s for s in (sed.sequences_all if sed else [])]
    check([s.name for s in strips] == [name],
          "one sequencer strip, named after the job: %s"
          % [s.name for s in strips])
    s = sed.sequences_all.get(name) if sed else None
    if s is not None:
        files = [os.path.join(os.path.realpath(bpy.path.abspath(s.directory)),
                              e.filename) for e in s.elements]
        want = [os.path.join(folder, "frame_%04d.png" % (first + i))
                for i in range(count)]
        check(s.type == "IMAGE" and files == want,
              "strip %r: %s of %s" % (name, s.type, files))
        check((s.frame_final_start, s.frame_final_duration, s.channel) ==
              (first, count, 1),
              "strip %r: from frame %d, %d frames, channel %d (want %d, %d, 1)"
              % (name, s.frame_final_start, s.frame_final_duration, s.channel,
                 first, count))

    tree = sc.node_tree if sc.use_nodes else None
    check(tree is not None, "the compositor is on (use_nodes %s)" % sc.use_nodes)
    if tree is None:
        return
    nodes = [n for n in tree.nodes if n.bl_idname == "CompositorNodeImage"]
    check([n.name for n in nodes] == [name],
          "one compositor Image node, named after the job: %s"
          % [n.name for n in nodes])
    n = tree.nodes.get(name)
    if n is not None:
        check(n.image == img and (n.frame_start, n.frame_duration,
                                  n.frame_offset) == (first, count, first - 1),
              "node %r: image %s, frame_start %d, frame_duration %d, "
              "frame_offset %d (want %s, %d, %d, %d)" % (
                  name, n.image and n.image.name, n.frame_start,
                  n.frame_duration, n.frame_offset, name, first, count,
                  first - 1))
        others = [o for o in tree.nodes if o != n]
        check(others and all(n.location.x + n.width < o.location.x
                             for o in others),
              "node %r: beside the tree's nodes (x %.0f, theirs %s)"
              % (name, n.location.x, [round(o.location.x) for o in others]))
    comp = [o for o in tree.nodes if o.bl_idname == "CompositorNodeComposite"]
    check(len(comp) == 1 and comp[0].inputs[0].is_linked and
          comp[0].inputs[0].links[0].from_node.bl_idname ==
          "CompositorNodeRLayers",
          "the compositor's Render Layers -> Composite link is still there")


def main(argv):
    if argv[0] == "webp":
        webp(argv[1], int(argv[2]), int(argv[3]), int(argv[4]))
    elif argv[0] == "blend":
        blend(argv[1], argv[2], int(argv[3]), int(argv[4]))
    else:
        print("not ok - back_check.py: unknown check %r" % argv[0])
        return 2
    return 1 if failed else 0


if __name__ == "__main__":
    args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    sys.exit(main(args))
