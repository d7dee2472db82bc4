#!/usr/bin/env python3
"""A stop or reload signal reaches litblitd's own wait, whichever of its
threads the kernel hands it to.

litblitd blocks SIGTERM, SIGINT and SIGHUP in the threads it starts and
takes them with sigtimedwait. A thread it does not start can still take
them: a library that starts threads as it is loaded, before main blocks
anything, runs them with every signal unblocked (Debian's OpenBLAS does,
loaded through FFmpeg's libavfilter). A SIGTERM sent to the process while
the main thread is not in sigtimedwait then goes to such a thread, and
without a handler its default action ends the daemon: exit -15, no
"stopping" line, a frame's write cut short (CI's valgrind run saw it).

- /proc/PID/status: SIGTERM, SIGINT and SIGHUP have a handler (SigCgt), so
  no default action is left to end the daemon.
- Every thread but the main one whose mask lets SIGTERM through is listed
  (its name and the library it waits in are not needed: the mask says
  it). A SIGHUP sent to one of them (tgkill, as the kernel would deliver
  it) is a reload, logged, and the daemon serves on; then a SIGTERM sent
  to it stops the daemon: "SIGTERM: stopping", exit 0. With no such
  thread the test says so and sends the signals to the process.

Before this change the SIGHUP to the OpenBLAS thread ended the daemon
(exit -1) and the four checks failed.
"""

import ctypes
import os
import signal
import sys
import time

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lbtest as lt  # noqa: E402
R = lt.Report()
SLOW = lt.SLOW
LIBC = ctypes.CDLL(None, use_errno=True)


def proc_mask(path, field):
    with open(path) as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1], 16)
    return 0


def has(mask, sig):
    return bool(mask >> (int(sig) - 1) & 1)


def stray_threads(pid):
    """The threads other than the main one that do not block SIGTERM."""
    out = []
    for tid in sorted(int(t) for t in os.listdir("/proc/%d/task" % pid)):
        if tid == pid:
            continue  # in sigtimedwait its mask shows the waited ones open
        try:
            blk = proc_mask("/proc/%d/task/%d/status" % (pid, tid), "SigBlk")
        except OSError:
            continue  # gone
        if not has(blk, signal.SIGTERM):
            out.append(tid)
    return out


def send(pid, tid, sig):
    if LIBC.tgkill(pid, tid, int(sig)) != 0:
        raise OSError(ctypes.get_errno(), "tgkill %d %d" % (tid, sig))


def wait_log(d, needle, before, timeout=5.0):
    deadline = time.monotonic() + timeout * SLOW
    while time.monotonic() < deadline:
        if lt.read_text(d.log_path).count(needle) > before:
            return True
        time.sleep(0.02)
    return False


def body(exe, cli, tmp):
    d = lt.Daemon(exe, os.path.join(tmp, "state"),
                  os.path.join(tmp, "litblitd.log"), workers=2)
    d.start()
    pid = d.proc.pid
    cgt = proc_mask("/proc/%d/status" % pid, "SigCgt")
    R.check(all(has(cgt, s) for s in (signal.SIGTERM, signal.SIGINT,
                                      signal.SIGHUP)),
            "SIGTERM, SIGINT and SIGHUP have a handler (SigCgt %x): no "
            "default action can end the daemon" % cgt)
    stray = stray_threads(pid)
    if stray:
        lt.note("%d thread(s) not started by litblitd take SIGTERM: %s (%s)" %
                (len(stray), stray,
                 ", ".join(lt.read_text("/proc/%d/task/%d/comm" % (pid, t)).strip()
                           for t in stray)))
        target = stray[0]
        how = "to thread %d, which does not block it" % target
    else:
        lt.note("every thread but the main one blocks SIGTERM: the signals "
                "go to the process")
        target = pid
        how = "to the process"
    before = lt.read_text(d.log_path).count("SIGHUP")
    send(pid, target, signal.SIGHUP)
    R.check(wait_log(d, "SIGHUP", before) and d.alive(),
            "SIGHUP %s: a reload, logged, the daemon alive" % how,
            d.log_tail())
    try:
        st = d.request("GET", "/healthz").status if d.alive() else "gone"
    except OSError as e:
        st = e
    R.check(st == 200, "after that SIGHUP the daemon serves (GET /healthz "
            "200)", "%s, exit %s" % (st, d.proc.poll()))
    t0 = time.monotonic()
    rc = d.proc.poll()
    if rc is None:
        send(pid, target, signal.SIGTERM)
        try:
            rc = d.proc.wait(30 * SLOW)
        except Exception:  # noqa: BLE001 - a hang: stop_all kills it
            rc = None
    secs = time.monotonic() - t0
    R.check(rc == 0 and "SIGTERM: stopping" in lt.read_text(d.log_path),
            "SIGTERM %s: \"SIGTERM: stopping\" and exit 0 (after %.2f s)" %
            (how, secs), "exit %s\n%s" % (rc, d.log_tail()))


if __name__ == "__main__":
    sys.exit(lt.run_test(R, "signals", body))
