#!/usr/bin/python3
"""Preview row of the benchmark: POST /api/v1/preview through HTTP on
loopback, against the real litblitd, on the golem maps.

usage: preview.py LITBLITD DATA_DIR [--n N] [--size S]
  LITBLITD  the litblitd binary
  DATA_DIR  ../shared/data/styleblit-matlab (golem/golem.%03d.png, styles/01.png)
  --n       warm previews per scenario (default 300)
  --size    the preview's longer side (default 256)

Prints, in milliseconds (wall time of the HTTP request, keep-alive):
  warm, idle        p50 / p99 of previews whose preparation is cached, the
                    light, alpha and frame changing from one to the next
  warm, job beside  the same while a 1024^2 multilayer job renders on the
                    daemon's workers
  cold, job beside  median / max of previews of maps not seen before (each
                    reads, shrinks and prepares its inputs), same job beside
Issue 16's targets: warm with a job beside <= 15 ms p50, <= 40 ms p99;
cold <= 120 ms.
"""

import argparse
import json
import os
import statistics
import sys
import time

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                "..", "integration"))
import lbtest as lt  # noqa: E402


def pct(xs, p):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(p / 100 * (len(xs) - 1))))]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("litblitd")
    ap.add_argument("data")
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--size", type=int, default=256)
    a = ap.parse_args()
    import tempfile
    tmp = tempfile.mkdtemp(prefix="litblit-bench-preview.")
    d = lt.Daemon(a.litblitd, os.path.join(tmp, "state"),
                  os.path.join(tmp, "d.log"), workers=2)
    d.start()
    try:
        def read(p):
            with open(os.path.join(a.data, p), "rb") as f:
                return f.read()
        ex = d.upload_id(read("styles/01.png"))
        nm = d.upload_id(read("golem/golem.030.png"))
        job = {"exemplar": ex, "normals": nm, "frames": 16,
               "lighting": {"phi": [0, 60]}}
        c = d.connect()

        def pv(doc):
            body = json.dumps(doc)
            t0 = time.monotonic()
            c.request("POST", "/api/v1/preview", body=body,
                      headers={"Content-Type": "application/json"})
            r = c.getresponse()
            r.read()
            dt = (time.monotonic() - t0) * 1e3
            if r.status != 200:
                raise SystemExit("preview: HTTP %d" % r.status)
            return dt, r.getheader("X-Litblit-Preview-Cache")

        def warm(n):
            lat = []
            for i in range(n):
                j = dict(job, lighting={"phi": [i % 60, 60]},
                         params={"alpha": 1.0 + (i % 7) * 0.2})
                dt, cache = pv({"job": j, "frame": i % 16, "size": a.size})
                if cache != "hit":
                    raise SystemExit("a warm preview missed the cache")
                lat.append(dt)
            return lat

        first, _ = pv({"job": job, "frame": 0, "size": a.size})
        idle = warm(a.n)
        jid = d.submit({"exemplar": ex, "normals": nm, "frames": 500,
                        "layers": ["final", "base", "detail"]})
        d.wait_job(jid, until=("running",), timeout=60)
        time.sleep(1.0)
        busy = warm(a.n)
        cold = []
        for f in (1, 7, 13, 19, 25, 31, 37, 43, 49, 55):
            m = d.upload_id(read("golem/golem.%03d.png" % f))
            dt, cache = pv({"job": dict(job, normals=m), "frame": 3,
                            "size": a.size})
            cold.append(dt)
        doc = d.job(jid)
        print("preview %d px (golem 1024^2, style 01; HTTP keep-alive on loopback)"
              % a.size)
        print("  first (cold, idle)   %6.1f ms" % first)
        print("  warm, idle           p50 %5.1f ms   p99 %5.1f ms   (%d)"
              % (statistics.median(idle), pct(idle, 99), len(idle)))
        print("  warm, job beside     p50 %5.1f ms   p99 %5.1f ms   (%d)"
              % (statistics.median(busy), pct(busy, 99), len(busy)))
        print("  cold, job beside     median %5.1f ms   max %5.1f ms   (%d maps)"
              % (statistics.median(cold), max(cold), len(cold)))
        print("  the job beside rendered %d frames meanwhile"
              % doc["progress"]["done"])
    finally:
        lt.stop_all()
        import shutil
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
