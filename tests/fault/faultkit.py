"""What litblitd's fault-injection tests (tests/fault/test_*.py) share: the
programs under test, a private mount namespace for the tmpfs state dirs,
the daemon's counters from /proc, test data made by the CLI, hashes of a
state dir, raw sockets, and the run wrapper that reports, cleans up and
stops every daemon (lbtest.stop_all) whatever happens.

Python 3 standard library only; tests/integration/lbtest.py does the HTTP.
"""

import contextlib
import hashlib
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import traceback

sys.dont_write_bytecode = True  # nothing written into the source tree
HERE = os.path.dirname(os.path.abspath(__file__))
SRCDIR = os.environ.get("top_srcdir") or os.path.dirname(
    os.path.dirname(HERE))
sys.path.insert(0, os.path.join(SRCDIR, "tests", "integration"))
import lbtest as lt  # noqa: E402

R = lt.Report()
note = lt.note
SKIP = 77


class Skip(Exception):
    """Raised to end a test with exit 77 and its reason."""


def frames(d, jid, indices):
    """The final-layer PNGs of frames `indices` of job jid, by index."""
    out = {}
    for i in indices:
        r = d.request("GET", "/api/v1/jobs/%s/frames/%d.png" % (jid, i))
        if r.status != 200:
            raise lt.DaemonError("GET frame %d of %s: %r" % (i, jid, r))
        out[i] = r.body
    return out


def sha256(data):
    return hashlib.sha256(data).hexdigest()


def asset_id(data):
    return "sha256:" + sha256(data)


def wait_until(fn, timeout, interval=0.1):
    """Call fn until it returns something true or `timeout` seconds (times
    LB_TEST_SLOW: a hang detector, not a speed limit) passed; returns its
    last value."""
    deadline = time.monotonic() + timeout * lt.SLOW
    while True:
        v = fn()
        if v or time.monotonic() > deadline:
            return v
        time.sleep(interval)


# --- the process under test, from /proc ------------------------------------

def fd_count(pid):
    return len(os.listdir("/proc/%d/fd" % pid))


def fd_names(pid):
    """What the daemon's descriptors point at, for diagnostics."""
    out = []
    for fd in os.listdir("/proc/%d/fd" % pid):
        try:
            out.append(os.readlink("/proc/%d/fd/%s" % (pid, fd)))
        except OSError:
            pass
    return sorted(out)


def _status(pid, key):
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1])
    return None


def threads(pid):
    return _status(pid, "Threads")


def rss_kib(pid):
    return _status(pid, "VmRSS")


def fd_limit(pid):
    """(soft, hard) RLIMIT_NOFILE of a process; None for unlimited."""
    with open("/proc/%d/limits" % pid) as f:
        for line in f:
            if line.startswith("Max open files"):
                v = line.split()[3:5]
                return tuple(None if x == "unlimited" else int(x) for x in v)
    return (None, None)


def metric(d, name):
    """One unlabelled value of GET /metrics, or None."""
    r = d.request("GET", "/metrics")
    m = re.search(r"(?m)^%s (\S+)$" % re.escape(name),
                  r.body.decode("utf-8", "replace"))
    return float(m.group(1)) if m else None


def settle(pid, fds, nthreads, timeout=40.0):
    """Wait until the daemon is back to `fds` descriptors and `nthreads`
    threads (or fewer); returns (fds, threads) as last seen."""
    seen = [None, None]

    def done():
        seen[0], seen[1] = fd_count(pid), threads(pid)
        return seen[0] <= fds and seen[1] <= nthreads

    wait_until(done, timeout, 0.2)
    return tuple(seen)


# --- files -----------------------------------------------------------------

def tree(root):
    """{path relative to root: sha256 of its bytes} of every file."""
    out = {}
    for dp, _, fns in os.walk(root):
        for fn in fns:
            p = os.path.join(dp, fn)
            try:
                with open(p, "rb") as f:
                    out[os.path.relpath(p, root)] = sha256(f.read())
            except OSError:
                pass
    return out


def temp_files(root):
    """Hidden files under root: temporary files of writes (and crash
    leftovers), which nothing should leave behind. The readiness probe's
    files (.probe.*) live for a moment only and are left out."""
    return sorted(p for p in tree(root)
                  if os.path.basename(p).startswith(".") and
                  not os.path.basename(p).startswith(".probe."))


def changed(before, after):
    """Paths of `before` whose bytes differ or that are gone in `after`."""
    return sorted(p for p, h in before.items() if after.get(p) != h)


# --- a private mount namespace and tmpfs -----------------------------------

def in_mount_namespace():
    """Run this test in a private mount namespace, so the tmpfs it mounts
    goes away with it even when the test is killed: `unshare -m` as root,
    `unshare -rm` (a user namespace) otherwise. Returns once inside; raises
    Skip when neither can mount a tmpfs."""
    if os.environ.get("LBFAULT_MOUNT_NS") == "1":
        return
    unshare = shutil.which("unshare")
    if unshare is None:
        raise Skip("no unshare(1) (util-linux) to make a mount namespace")
    tries = ([[unshare, "-m"]] if os.geteuid() == 0 else []) + \
        [[unshare, "-rm"]]
    probe = ("d=$(mktemp -d) && mount -t tmpfs -o size=1m lbfault \"$d\" "
             "&& umount \"$d\"; r=$?; rmdir \"$d\"; exit $r")
    why = []
    for pre in tries:
        p = subprocess.run(pre + ["sh", "-c", probe], capture_output=True)
        if p.returncode == 0:
            sys.stdout.flush()
            env = dict(os.environ, LBFAULT_MOUNT_NS="1")
            os.execve(unshare, pre + [sys.executable,
                                      os.path.abspath(sys.argv[0])] +
                      sys.argv[1:], env)
        why.append("%s: %s" % (" ".join(pre[1:]),
                               p.stderr.decode("utf-8", "replace").strip()
                               or "exit %d" % p.returncode))
    raise Skip("cannot mount a tmpfs (not root, no user namespaces): " +
               "; ".join(why))


def mount_tmpfs(path, size):
    os.makedirs(path, exist_ok=True)
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=%s,mode=0755" % size,
                    "lbfault", path], check=True, capture_output=True)


def bind_self(path):
    """Make the folder `path` a mount point of its own (a bind mount onto
    itself), so that remount_bind can make it read-only."""
    os.makedirs(path, exist_ok=True)
    subprocess.run(["mount", "--bind", path, path], check=True,
                   capture_output=True)


def remount_bind(path, how):
    """how: "ro" or "rw". Changes the bind mount only, which a user
    namespace may do too (remounting a tmpfs itself it may not)."""
    subprocess.run(["mount", "-o", "remount,bind," + how, path], check=True,
                   capture_output=True)


def umount(path):
    """Lazily, with whatever is mounted below it."""
    subprocess.run(["umount", "-l", path], capture_output=True)


def free_bytes(path):
    st = os.statvfs(path)
    return st.f_bavail * st.f_frsize


def fill(path, leave=0):
    """Take all of the filesystem's free space but `leave` bytes with one
    filler file (fallocate). Returns its path."""
    p = os.path.join(path, "filler.%d" % int(time.monotonic() * 1e6))
    n = free_bytes(path) - leave
    fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    try:
        if n > 0:
            os.posix_fallocate(fd, 0, n)
    finally:
        os.close(fd)
    return p


def raw_connect(port, timeout=10.0, rcvbuf=None, linger0=False):
    """A plain TCP connection to the daemon; rcvbuf shrinks the receive
    buffer (before connect, so the window is small); linger0 makes
    close() send a reset (RST) instead of FIN."""
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    if rcvbuf:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    if linger0:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER,
                     b"\x01\x00\x00\x00\x00\x00\x00\x00")
    s.settimeout(timeout)
    s.connect(("127.0.0.1", port))
    return s


# --- the run ---------------------------------------------------------------

class Ctx:
    """One test run: its temp folder, the programs, the daemons it
    started (their logs are printed when a check failed), cleanups."""

    def __init__(self, exe, cli, tmp):
        self.exe = exe
        self.cli = cli
        self.tmp = tmp
        self.daemons = []
        self.cleanups = []

    def path(self, *p):
        return os.path.join(self.tmp, *p)

    def daemon(self, name, state_dir=None, workers=2, config=None,
               extra=()):
        """A daemon (not started) on its own state dir; `config` is the
        text of a litblitd.conf."""
        cfg = None
        if config is not None:
            cfg = self.path(name + ".conf")
            with open(cfg, "w") as f:
                f.write(config)
        d = lt.Daemon(self.exe, state_dir or self.path("state-" + name),
                      self.path(name + ".log"), workers=workers, config=cfg,
                      extra=extra)
        self.daemons.append(d)
        return d

    def log(self, d):
        try:
            with open(d.log_path, "rb") as f:
                return f.read().decode("utf-8", "replace")
        except OSError:
            return ""

    def inputs(self, size, name=None):
        """The CLI's sample at `size` px: {"ex": bytes, "nm": bytes}."""
        out = self.path(name or "in%d" % size)
        args = [self.cli, "sample", "-o", out, "--size", str(size)]
        p = subprocess.run(args, capture_output=True, timeout=120)
        if p.returncode != 0:
            raise lt.DaemonError("litblit sample: %s" % p.stderr.decode())
        got = {}
        for key, fn in (("ex", "exemplar.png"), ("nm", "normals.png")):
            with open(os.path.join(out, fn), "rb") as f:
                got[key] = f.read()
        return got

    def section(self, name, fn, *args):
        """One group of checks; an exception in it is one failed check."""
        t0 = time.monotonic()
        note("--- " + name)
        try:
            fn(*args)
        except Skip:
            raise
        except Exception as e:  # noqa: BLE001 - report and go on
            R.fail(name, "%s: %s\n%s" % (type(e).__name__, e,
                                         traceback.format_exc(limit=4)))
        note("%s: %.1f s" % (name, time.monotonic() - t0))


@contextlib.contextmanager
def environ(**kv):
    """Set environment variables around a block (a daemon started inside
    inherits them); None removes one."""
    old = {k: os.environ.get(k) for k in kv}
    try:
        for k, v in kv.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def run(body, limit_s=120, mount_namespace=False):
    """Run body(ctx) as a whole test: checks "ok - ..." / "not ok - ...",
    then "N passed, M failed"; exit status 0, 1, or 77 (skip). Everything
    started is stopped and the temp folder removed, also on failure or
    SIGALRM after limit_s seconds."""
    exe = os.environ.get("LITBLITD", "")
    cli = os.environ.get("LITBLIT", "")
    if not exe or not os.access(exe, os.X_OK):
        print("skip: $LITBLITD is not set to an executable litblitd (%r)"
              % exe)
        return SKIP
    if not cli or not os.access(cli, os.X_OK):
        print("not ok - $LITBLIT names the litblit CLI: %r" % cli)
        print("0 passed, 1 failed")
        return 1
    try:
        if mount_namespace:
            in_mount_namespace()
    except Skip as e:
        print("skip: %s" % e)
        return SKIP

    limit_s = int(limit_s * lt.SLOW)

    def on_alarm(signum, frame):
        raise TimeoutError("the test took longer than %d s (a hang)"
                           % limit_s)

    signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(limit_s)
    tmp = tempfile.mkdtemp(prefix="litblitd-fault.")
    ctx = Ctx(os.path.abspath(exe), os.path.abspath(cli), tmp)
    t0 = time.monotonic()
    skipped = None
    try:
        body(ctx)
    except Skip as e:
        skipped = str(e)
    except BaseException as e:  # noqa: BLE001 - a failure, then clean up
        R.fail("test harness", "%s: %s\n%s" % (type(e).__name__, e,
                                               traceback.format_exc()))
    finally:
        signal.alarm(0)
        lt.stop_all()
        for fn in reversed(ctx.cleanups):
            try:
                fn()
            except Exception as e:  # noqa: BLE001
                note("cleanup: %s" % e)
        if R.failed:
            for d in ctx.daemons:
                note("log of the daemon on %s:\n%s" % (d.state_dir,
                                                       d.log_tail(40)))
        shutil.rmtree(tmp, ignore_errors=True)
    note("total %.1f s" % (time.monotonic() - t0))
    if skipped is not None and not R.failed:
        print("skip: %s" % skipped)
        return SKIP
    if skipped is not None:
        note("skipped the rest: %s" % skipped)
    return R.summary()

