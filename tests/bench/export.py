#!/usr/bin/python3
"""Export row of the benchmark: GET /api/v1/jobs/{id}/animation.{format}
through HTTP on loopback, against the real litblitd, on a 1024^2 golem
sequence, beside `litblit encode` of the same folder run by hand.

usage: export.py LITBLITD LITBLIT DATA_DIR [--frames N] [--runs R]
  LITBLITD  the litblitd binary; LITBLIT the CLI it encodes with
  DATA_DIR  ../shared/data/styleblit-matlab (golem/golem.%03d.png, styles/01.png)
  --frames  frames of the sequence (default 24)
  --runs    encodes per format and way (default 3; the median is shown)

Prints per format: the CLI's wall time (the baseline), the daemon's (from
the first request to the 200, polled every 20 ms: the queue, the child
process and the polling included), their ratio, and ms per frame.
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                "..", "integration"))
import lbtest as lt  # noqa: E402

FORMATS = ("webp", "mp4", "webm", "gif")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("litblitd")
    ap.add_argument("litblit")
    ap.add_argument("data")
    ap.add_argument("--frames", type=int, default=24)
    ap.add_argument("--runs", type=int, default=3)
    a = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="litblit-bench-export.")
    conf = os.path.join(tmp, "d.conf")
    with open(conf, "w") as f:
        f.write("litblit_cli = %s\n" % os.path.abspath(a.litblit))
    d = lt.Daemon(a.litblitd, os.path.join(tmp, "state"),
                  os.path.join(tmp, "d.log"), workers=2, config=conf)
    d.start()
    try:
        def read(p):
            with open(os.path.join(a.data, p), "rb") as f:
                return f.read()
        ex = d.upload_id(read("styles/01.png"))
        maps = [d.upload_id(read("golem/golem.%03d.png" % (i + 1)))
                for i in range(a.frames)]
        jid = d.submit({"exemplar": ex, "normals": maps, "name": "golem"})
        t0 = time.monotonic()
        d.wait_job(jid, timeout=600)
        print("# job: %d frames of the golem at 1024^2 rendered in %.1f s"
              % (a.frames, time.monotonic() - t0))
        jdir = os.path.join(d.state_dir, "jobs", jid)
        print("%-5s %12s %12s %7s %12s" % ("fmt", "cli ms", "daemon ms",
                                           "ratio", "ms/frame"))
        for fmt in FORMATS:
            cli, dmn = [], []
            for _ in range(a.runs):
                out = os.path.join(tmp, "cli." + fmt)
                t0 = time.monotonic()
                subprocess.run([a.litblit, "encode", jdir, "-o", out],
                               check=True, capture_output=True)
                cli.append(time.monotonic() - t0)
                os.unlink(out)
            for _ in range(a.runs):
                # the made file removed by hand, so that each run encodes
                for f in os.listdir(jdir):
                    if f.startswith("animation_"):
                        os.unlink(os.path.join(jdir, f))
                path = "/api/v1/jobs/%s/animation.%s" % (jid, fmt)
                t0 = time.monotonic()
                r = d.request("GET", path, timeout=600)
                while r.status == 202:
                    time.sleep(0.02)
                    r = d.request("GET", path, timeout=600)
                if r.status != 200:
                    raise SystemExit("%s: %r" % (fmt, r))
                dmn.append(time.monotonic() - t0)
            c, m = statistics.median(cli), statistics.median(dmn)
            print("%-5s %12.0f %12.0f %7.2f %12.1f" %
                  (fmt, c * 1e3, m * 1e3, m / c, m * 1e3 / a.frames))
    finally:
        d.stop()
        import shutil
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
