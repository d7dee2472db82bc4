#!/usr/bin/python3
"""The daemon against the CLI: the same job rendered by `litblit render` and
by litblitd, with the same number of threads, in turns (issue 30's target:
a 200-frame job through litblitd / the same through the CLI <= 1.05).

usage: daemon.py LITBLIT LITBLITD DATA_DIR [--frames N] [--runs R]
                 [--threads 1,2] [--sequence]
  LITBLIT, LITBLITD  the two programs of one build
  DATA_DIR  the real golem frames (golem/golem.%03d.png, styles/01.png),
            else generated ones (tests/bench/benchdata.py); the first line
            says which
  --frames  frames of the job (default 200)
  --runs    pairs of runs per thread count (default 3); medians and ranges
  --threads thread counts (default 1,2): the CLI's --threads, the daemon's
            --workers
  --sequence  one map per frame (the 60 golem maps, repeated) instead of a
            rotation of golem.030

What is timed:
  CLI     the wall time of `litblit render JOB -o DIR --threads T`: reading
          the inputs, preparing, rendering, encoding and writing every
          frame, exiting
  daemon  from POST /api/v1/jobs (the inputs already uploaded as assets,
          as a client that renders several jobs of one shot does) to the
          answer of GET /api/v1/jobs/ID?wait=600 saying succeeded: the same
          work, plus what the service adds (the queue, the status and
          progress writes, the frames' durability)
Both write their frames to the same file system (a temporary folder).
"""

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

sys.dont_write_bytecode = True
here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, "..", "integration"))
import lbtest as lt  # noqa: E402
sys.path.insert(0, here)
from benchdata import golem_data  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("litblit")
    ap.add_argument("litblitd")
    ap.add_argument("data")
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--sequence", action="store_true")
    a = ap.parse_args()
    data, what = golem_data(os.path.abspath(a.data), a.litblit)
    print("data: " + what)
    tmp = tempfile.mkdtemp(prefix="litblit-bench-daemon.")
    try:
        run(a, data, tmp)
    finally:
        lt.stop_all()
        shutil.rmtree(tmp, ignore_errors=True)


def run(a, data, tmp):
    style = os.path.join(data, "styles", "01.png")
    if a.sequence:
        maps = [os.path.join(data, "golem", "golem.%03d.png" % (i % 60 + 1))
                for i in range(a.frames)]
    else:
        maps = [os.path.join(data, "golem", "golem.030.png")]
    spec = {"frames": a.frames, "lighting": {"phi": [-30, 30]}}
    job = dict(spec, exemplar=style, normals=maps if a.sequence else maps[0])
    job_path = os.path.join(tmp, "job.json")
    with open(job_path, "w") as f:
        json.dump(job, f)
    kind = ("a %d-frame sequence" % a.frames) if a.sequence else \
        ("a %d-frame rotation of golem.030" % a.frames)
    print("job: %s, 1024^2, multilayer at the defaults, final layer" % kind)
    rows = []
    for t in [int(x) for x in a.threads.split(",")]:
        d = lt.Daemon(a.litblitd, os.path.join(tmp, "state-%d" % t),
                      os.path.join(tmp, "d-%d.log" % t), workers=t)
        d.start()

        def read(p):
            with open(p, "rb") as f:
                return f.read()
        ids = {}
        for p in set([style] + maps):
            ids[p] = d.upload_id(read(p))
        doc = dict(spec, exemplar=ids[style])
        doc["normals"] = [ids[p] for p in maps] if a.sequence else ids[maps[0]]
        cli, dmn = [], []
        for r in range(a.runs):
            out = os.path.join(tmp, "out-%d-%d" % (t, r))
            t0 = time.monotonic()
            subprocess.run([a.litblit, "render", job_path, "-o", out,
                            "--threads", str(t), "--progress", "none"],
                           check=True, stdout=subprocess.DEVNULL)
            cli.append(time.monotonic() - t0)
            shutil.rmtree(out, ignore_errors=True)
            t0 = time.monotonic()
            jid = d.submit(doc)
            while True:
                got = d.request("GET", "/api/v1/jobs/%s?wait=600" % jid,
                                timeout=700).json()
                if got["status"] in ("succeeded", "failed", "canceled"):
                    break
            dmn.append(time.monotonic() - t0)
            if got["status"] != "succeeded":
                raise SystemExit("the daemon's job %s: %s" % (got["status"],
                                                              got.get("error")))
            d.request("DELETE", "/api/v1/jobs/%s" % jid)
        d.stop()
        ratios = sorted(x / y for x, y in zip(dmn, cli))
        rows.append((t, statistics.median(cli), statistics.median(dmn),
                     statistics.median(ratios), ratios[0], ratios[-1]))
        print(json.dumps({"threads": t, "frames": a.frames,
                          "sequence": a.sequence, "cli_s": cli,
                          "daemon_s": dmn, "ratio_median":
                          statistics.median(ratios)}))
        sys.stdout.flush()
    print("threads |  CLI s  daemon s | daemon / CLI (median, range over %d pairs)"
          % a.runs)
    for t, c, dd, m, lo, hi in rows:
        print("%7d | %6.2f  %8.2f | %.3f (%.3f-%.3f)" % (t, c, dd, m, lo, hi))


if __name__ == "__main__":
    main()
