"""Inside an interactive Blender (under Xvfb): install and enable the add-on,
press its Render button the way the panel does (INVOKE_DEFAULT: the modal
operator with the status bar), wait for it to end, check what it showed and
wrote, then quit. A second run is cancelled (as Esc does) while it renders.

    xvfb-run -a blender --factory-startup --enable-event-simulate SCENE.blend \
        --python tests/blender/ui.py -- \
        ADDON.py LITBLIT EXEMPLAR OUTDIR RESULTS.txt [SERVER TOKEN]

Writes "ok - ..." / "not ok - ..." lines to RESULTS.txt (Blender's exit
status says nothing about a script run from a timer).
"""

import os
import sys
import time

import addon_utils
import bpy

args = sys.argv[sys.argv.index("--") + 1:]
addon_path, litblit, exemplar, out_dir, results = args[:5]
server = args[5] if len(args) > 5 else None
token = args[6] if len(args) > 6 else ""
lines = []
t0 = time.monotonic()


def check(cond, what, detail=""):
    lines.append(("ok - " if cond else "not ok - ") + what
                 + ("" if cond or not detail else ": %s" % detail))


def finish():
    with open(results, "w") as f:
        f.write("\n".join(lines) + "\n")
    bpy.ops.wm.quit_blender()


# no autosave of this session (quit.blend goes to $TMPDIR, the caller's)
bpy.context.preferences.filepaths.use_auto_save_temporary_files = False
bpy.ops.preferences.addon_install(filepath=addon_path, overwrite=True)
mod = addon_utils.enable("litblit_blender", default_set=True)
sc = bpy.context.scene
st = sc.litblit
st.litblit_path = litblit
st.exemplar = exemplar
st.out_dir = out_dir
st.samples = 1
st.mode = "multilayer"
st.k = 16
if server:
    st.backend = "SERVER"
    st.server_url = server
    bpy.context.window_manager.litblit_token = token
engine = sc.render.engine = "BLENDER_EEVEE"
frame = sc.frame_current


def invoke():
    win = bpy.context.window_manager.windows[0]
    area = max(win.screen.areas, key=lambda a: a.width * a.height)
    with bpy.context.temp_override(window=win, area=area):
        return bpy.ops.render.litblit("INVOKE_DEFAULT")


state = {"phase": "start"}


def tick():
    ui = mod.UI_LOG
    if time.monotonic() - t0 > 240:
        check(False, "UI: the runs ended within 240 s", state)
        finish()
        return None
    if state["phase"] == "start":
        res = invoke()
        check("RUNNING_MODAL" in res, "UI: the Render button started the modal "
              "operator", res)
        if "RUNNING_MODAL" not in res:
            finish()
            return None
        state["phase"] = "run1"
        return 0.2
    if state["phase"] == "run1":
        if ui["result"] is None:
            return 0.2
        kind, text = ui["result"]
        check(kind == "INFO", "UI (%s): the run ended: %s" % (
            "server" if server else "local", text), kind)
        n = sc.frame_end - sc.frame_start + 1
        stylised = [s for s in ui["status"] if "submitting the job" in s
                    or ("frames" in s and "/%d" % n in s)]
        check(any("rendered Blender frame" in s for s in ui["status"])
              and stylised,
              "UI: the status bar showed the passes, then the job "
              "(%d texts, last '%s')" % (len(ui["status"]), ui["status"][-1]
                                        if ui["status"] else ""))
        want = ["frame_%04d.png" % f for f in range(sc.frame_start,
                                                     sc.frame_end + 1)]
        have = sorted(os.listdir(out_dir)) if os.path.isdir(out_dir) else []
        check(have == want, "UI: the output folder holds %s" % ", ".join(want),
              have)
        check(sc.render.engine == engine and sc.frame_current == frame,
              "UI: render engine and frame restored (%s, %d)" % (engine, frame),
              (sc.render.engine, sc.frame_current))
        # the second run: cancelled while it renders the passes
        res = invoke()
        state["phase"] = "run2"
        state["t"] = time.monotonic()
        return 0.05
    if state["phase"] == "run2":
        if ui["result"] is None:
            win = bpy.context.window_manager.windows[0]
            # Esc, as the user presses it
            win.event_simulate(type="ESC", value="PRESS")
            return 0.05
        kind, text = ui["result"]
        check(kind == "WARNING" and "cancel" in text,
              "UI: Esc cancelled the second run (%s)" % text, kind)
        check(sc.render.engine == engine and not sc.render.film_transparent,
              "UI: settings restored after the cancel",
              (sc.render.engine, sc.render.film_transparent))
        finish()
        return None
    return None


def safe_tick():
    try:
        return tick()
    except Exception as e:                       # noqa: BLE001
        check(False, "UI: the test script failed", "%s: %s" % (type(e).__name__, e))
        finish()
        return None


bpy.app.timers.register(safe_tick, first_interval=1.0)
