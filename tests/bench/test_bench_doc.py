#!/usr/bin/python3
"""Self-test of tests/bench/bench_doc.py, which scripts/run bench calls to
write a whole run's figures into doc/performance.md: on a copy of the
document and an output as bench prints it (the JSON lines below are a
real run's, of commits a8b730e and 0d9c129), the block between the markers is
replaced and nothing else; a second run replaces it again; a run with no
figures, or a document without the markers, fails with a message and
leaves the document as it was."""
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
TOOL = os.path.join(HERE, "bench_doc.py")
DOC = os.path.join(HERE, "..", "..", "doc", "performance.md")

OUTPUT = """data: ../shared/data/styleblit-matlab
scenario   mode         F th |  decode cluster ...
{"scenario":"b-sequence","mode":"multilayer","frames":8,"threads":1,"size":[1024,1024],"k":200,"runs":1,"median_ms":{"decode":21.166,"cluster":22.040,"transfer":3.708,"encode":15.040},"prepare_ms":10.986,"setup_ms":17.470,"job_s":0.5201,"encode_only_s":0.1168,"job_over_encode":4.454,"job_over_encode_range":[4.454,4.454],"io_floor_s":0.2864,"job_over_floor":1.816,"job_over_floor_range":[1.816,1.816],"wall_ms_per_frame":65.015,"speedup_vs_matlab":82}
{"scenario":"e-decode","layout":"blender","w":1024,"h":1024,"runs":5,"png_bytes":406229,"png_ms":20.59,"png_cpu_ms":20.59,"exr_bytes":2477420,"exr_ms":49.49,"exr_cpu_ms":49.33,"lib_inflate_ms":63.42,"exr_convert_ms":3.22,"exr_over_png":2.397,"exr_over_png_min":2.350,"exr_over_png_max":2.418,"exr2_ms":27.18,"exr2_cpu_ms":50.65,"exr2_over_png":1.327,"exr2_over_png_min":1.260,"exr2_over_png_max":2.391}
{"scenario":"f-anim","format":"webp","w":1024,"h":1024,"frames":8,"ms_per_frame":20.01,"cpu_ms_per_frame":19.73,"bytes":5027742}
{"scenario":"g-surface","w":1024,"h":1024,"k":200,"clusters":206,"frames":8,"runs":5,"cluster_cpu_ms":5.99,"cluster_cpu_min_ms":5.57,"cluster_cpu_max_ms":6.49,"features_ms":1.41,"cubes_ms":1.72,"assign_ms":1.15,"result_ms":1.70}
{"scenario":"g-surface-job","mode":"multilayer","w":1024,"h":1024,"frames":8,"threads":1,"cpu_ms_per_frame":45.99,"job_cpu_s":0.368,"cluster_ms":7.58}
{"scenario":"h-new","frames":3,"ms":1.5}
"""

fails = 0


def check(ok, what):
    global fails
    print(("ok: " if ok else "FAIL: ") + what)
    fails += 0 if ok else 1


def run(doc, out, commit="abc1234"):
    return subprocess.run([sys.executable, TOOL, doc, out, "--commit", commit,
                           "--date", "2026-12-25 09:00 UTC"],
                          capture_output=True, text=True)


with tempfile.TemporaryDirectory() as tmp:
    doc, out = os.path.join(tmp, "perf.md"), os.path.join(tmp, "out.txt")
    with open(DOC, encoding="utf-8") as f:
        orig = f.read()
    check("<!-- bench:begin -->" in orig and "<!-- bench:end -->" in orig,
          "doc/performance.md has the markers scripts/run bench writes between")
    head, tail = orig.split("<!-- bench:begin -->")[0], orig.split("<!-- bench:end -->")[1]
    with open(doc, "w", encoding="utf-8") as f:
        f.write(orig)
    with open(out, "w", encoding="utf-8") as f:
        f.write(OUTPUT)
    r = run(doc, out)
    check(r.returncode == 0, "a run's output is written (exit %d: %s)" % (r.returncode, r.stderr.strip()))
    with open(doc, encoding="utf-8") as f:
        new = f.read()
    check(new.startswith(head) and new.endswith(tail), "the text outside the markers is unchanged")
    check("on 2026-12-25 09:00 UTC, commit `abc1234`" in new, "the block says the date and the commit")
    check("the real golem maps and style 01 (`styleblit-matlab`)" in new, "the block says the data")
    check("| (b) sequence, multilayer, 8 frames | 1 | 21.2 ms | 22.0 ms | 3.71 ms | 15.0 ms |" in new,
          "the sequence's row has its stage medians")
    check("| **1.82** |" in new and "| 4.45 |" in new, "job / I/O floor and job / encode are in the row")
    check("| blender (2477 KB) | 20.6 ms | 49.3 ms | **2.40** (2.35–2.42) |" in new,
          "the decode row has the CPU times and the ratio's range")
    check("| webp | 20.0 ms | 19.7 ms | 628 KB |" in new, "the animation row has bytes per frame")
    check("- the clustering: **5.99 ms** a frame (5.57 ms–6.49 ms): features 1.41 ms" in new,
          "the surface clustering's line has its CPU median, range and steps")
    check("- `h-new`: frames 3, ms 1.5" in new, "a scenario without a table is listed as it is")
    r = run(doc, out, commit="def5678")
    with open(doc, encoding="utf-8") as f:
        again = f.read()
    check(r.returncode == 0 and "commit `def5678`" in again and "abc1234" not in again
          and again.count("<!-- bench:begin -->") == 1, "a second run replaces the block")
    with open(out, "w", encoding="utf-8") as f:
        f.write("data: generated (litblit sample)\nbench: frame 3: out of memory\n")
    r = run(doc, out)
    with open(doc, encoding="utf-8") as f:
        after = f.read()
    check(r.returncode != 0 and "no scenario's figures" in r.stderr and after == again,
          "a failed run's output is refused and the document kept (%r)" % r.stderr.strip())
    with open(doc, "w", encoding="utf-8") as f:
        f.write("# no markers\n")
    with open(out, "w", encoding="utf-8") as f:
        f.write(OUTPUT)
    r = run(doc, out)
    with open(doc, encoding="utf-8") as f:
        after = f.read()
    check(r.returncode != 0 and "has no <!-- bench:begin -->" in r.stderr and after == "# no markers\n",
          "a document without the markers is refused and kept")
print("%d failed" % fails)
sys.exit(1 if fails else 0)
