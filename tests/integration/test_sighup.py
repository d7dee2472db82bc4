#!/usr/bin/env python3
"""SIGHUP reads tokens_file again and reopens log_file (issue 27).

- Tokens. A daemon with tokens_file (token T1) and log_file: T1 is served,
  T2 is 401. The file rewritten with T2 only, SIGHUP: the log says
  "SIGHUP: tokens_file FILE reloaded: 1 token (0 admins)", then T2 is
  served and T1 is 401. A file with the same token twice, one with a NUL
  byte, and a file that is gone each leave the tokens in use (T2 still
  served, T1 still 401), with a log line naming the file and the problem.
  A file with no token keeps authentication on and refuses every token
  (401) while /healthz still answers; a token added back is served again.
- Log. log_file renamed to log_file.1 (logrotate), SIGHUP: the daemon
  writes on in a new log_file (created 0640 less the umask) and the old
  one keeps the lines before. A log_file that cannot be opened at SIGHUP
  (a folder in its place) leaves the log where it was, saying why; at
  start it is a configuration error (exit 2) naming the key and the path.
- Race. Request threads checking tokens and logging while SIGHUP swaps
  the tokens and reopens the log, over and over: every answer is 200 (the
  sanitizer build runs this under ThreadSanitizer).
- No tokens_file: SIGHUP says authentication stays off, and requests
  without a token are still served; with no log_file the lines go to
  standard error.
- Every daemon serves after every step and stops with exit 0 on SIGTERM.

Before this change SIGHUP was logged and ignored: the reloaded tokens'
checks fail, and log_file was an unknown key (exit 2 at start).
"""

import os
import signal
import stat
import subprocess
import sys
import threading
import time

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lbtest as lt  # noqa: E402
R = lt.Report()
SLOW = lt.SLOW
T1 = "sighup-test-token-one-0123456789ab"
T2 = "sighup-test-token-two-0123456789ab"
T3 = "sighup-test-token-admin-0123456789"
PATH = "/api/v1/jobs"   # needs a token when tokens are on


def write_tokens(path, data):
    """Replace the tokens file as an editor would (a new file renamed
    over the old), mode 600."""
    tmp = path + ".new"
    with open(tmp, "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())
    os.chmod(tmp, 0o600)
    os.replace(tmp, path)


def hup(d, log, needle, timeout=5.0):
    """SIGHUP, then wait until `log` has one more line containing
    `needle`; returns that line (None on timeout)."""
    before = lt.read_text(log).count(needle)
    d.proc.send_signal(signal.SIGHUP)
    deadline = time.monotonic() + timeout * SLOW
    while time.monotonic() < deadline:
        lines = [ln for ln in lt.read_text(log).splitlines() if needle in ln]
        if len(lines) > before:
            return lines[-1]
        time.sleep(0.02)
    return None


def status(d, token):
    return d.request("GET", PATH, token=token or "").status


def serves(d, token, what):
    R.check(d.alive() and status(d, token) == 200,
            "%s: the daemon still serves (GET %s 200)" % (what, PATH),
            d.log_tail())


def tokens(exe, tmp):
    tok = os.path.join(tmp, "tokens")
    log = os.path.join(tmp, "litblitd.log")
    conf = os.path.join(tmp, "sighup.conf")
    write_tokens(tok, T1 + "\n")
    with open(conf, "w") as f:
        f.write("tokens_file = %s\nlog_file = %s\n" % (tok, log))
    d = lt.Daemon(exe, os.path.join(tmp, "state"),
                  os.path.join(tmp, "stderr.log"), workers=1, config=conf)
    d.start()
    # /healthz answers as soon as the server is up, a moment before the
    # "listening on" line is written (seen under ThreadSanitizer)
    deadline = time.monotonic() + 5 * SLOW
    while "listening on" not in lt.read_text(log) and time.monotonic() < deadline:
        time.sleep(0.02)
    R.check("listening on" in lt.read_text(log) and
            "listening on" not in lt.read_text(d.log_path),
            "log_file: the daemon's lines go to it, not to stderr",
            (lt.read_text(log)[-300:], lt.read_text(d.log_path)[-300:]))
    R.check(status(d, T1) == 200 and status(d, T2) == 401,
            "before SIGHUP: T1 is served, T2 is 401")

    write_tokens(tok, T2 + "\n")
    line = hup(d, log, "SIGHUP: tokens_file")
    R.check(line is not None and
            ("SIGHUP: tokens_file %s reloaded: 1 token (0 admins)" % tok)
            in line, "SIGHUP logs the reload with its counts", line)
    r = d.request("GET", PATH, token=T1)
    R.check(status(d, T2) == 200 and r.status == 401 and
            (r.error() or {}).get("code") == "unauthorized",
            "after SIGHUP: T2 is served, T1 is 401 unauthorized", r)

    bad = [
        ("the same token twice", (T1 + "\n" + T1 + "\n").encode(),
         "the same token as another line"),
        ("a NUL byte", (T1 + "\n").encode() + b"x\0y\n",
         ":2: contains a NUL byte"),
        ("the file gone", None, "No such file or directory"),
    ]
    for what, data, problem in bad:
        if data is None:
            os.unlink(tok)
        else:
            write_tokens(tok, data)
        line = hup(d, log, "the tokens read before stay in use")
        R.check(line is not None and tok in line and problem in line,
                "%s: SIGHUP logs one line naming the file and the problem"
                % what, line)
        R.check(status(d, T2) == 200 and status(d, T1) == 401,
                "%s: the tokens in use stay (T2 200, T1 401)" % what)

    write_tokens(tok, "# every token revoked\n\n")
    line = hup(d, log, "SIGHUP: tokens_file")
    R.check(line is not None and "has no token" in line and
            "refused (401)" in line,
            "a file with no token: SIGHUP says every token is refused",
            line)
    h = d.request("GET", "/healthz")
    R.check(status(d, T2) == 401 and status(d, None) == 401 and
            h.status == 200,
            "no token: authentication stays on (T2 401, none 401), "
            "/healthz 200")

    write_tokens(tok, "%s\nadmin %s\n" % (T2, T3))
    line = hup(d, log, "SIGHUP: tokens_file")
    R.check(line is not None and "reloaded: 2 tokens (1 admin)" in line,
            "tokens added back: SIGHUP counts 2 tokens and 1 admin", line)
    R.check(status(d, T2) == 200 and status(d, T3) == 200 and
            status(d, T1) == 401, "T2 and admin T3 served, T1 401")
    return d, tok, log


def rotate(d, tmp, log):
    old = log + ".1"
    os.rename(log, old)
    line = hup(d, log, "SIGHUP: log_file %s reopened" % log)
    R.check(line is not None, "renamed log_file, SIGHUP: a new log_file "
            "begins with the reopen line", lt.read_text(old)[-300:])
    marker = "/api/v1/jobs/" + "ab" * 16
    r = d.request("GET", marker, token=T2)
    time.sleep(0.1)
    new_text, old_text = lt.read_text(log), lt.read_text(old)
    R.check(r.status == 404 and ("GET %s 404" % marker) in new_text and
            marker not in old_text,
            "the request after the reopen is logged in the new file only",
            (r, new_text[-300:]))
    R.check("listening on" in old_text and "listening on" not in new_text
            and "reloaded: 2 tokens" in old_text,
            "the renamed file keeps the lines before the reopen",
            old_text[-300:])
    mask = os.umask(0)
    os.umask(mask)
    mode = stat.S_IMODE(os.stat(log).st_mode)
    R.check(mode == 0o640 & ~mask, "the new log_file is created 0%o "
            "(0640 less the umask %03o)" % (mode, mask))

    # a folder where the log file should be: the log stays where it was
    os.rename(log, log + ".2")
    os.mkdir(log)
    d.proc.send_signal(signal.SIGHUP)
    line = None
    deadline = time.monotonic() + 5 * SLOW
    while line is None and time.monotonic() < deadline:
        for ln in lt.read_text(log + ".2").splitlines():
            if "the log stays in the file open before" in ln:
                line = ln
        time.sleep(0.02)
    R.check(line is not None and ("log_file: %s: Is a directory" % log)
            in line, "log_file not openable at SIGHUP: the old file gets a "
            "line saying why", line)
    serves(d, T2, "log_file not openable at SIGHUP")
    os.rmdir(log)
    line = hup(d, log, "SIGHUP: log_file %s reopened" % log)
    R.check(line is not None, "once it can be opened, SIGHUP reopens it")


def race(d, tok, log):
    """Request threads against SIGHUP's swaps and reopens."""
    stop = [False]
    fails = []
    counts = [0] * 4

    def client(k):
        while not stop[0]:
            try:
                s = status(d, T2)
            except OSError as e:
                s = str(e)
            if s != 200:
                fails.append(s)
            counts[k] += 1

    threads = [threading.Thread(target=client, args=(k,), daemon=True)
               for k in range(4)]
    for t in threads:
        t.start()
    n = 0
    t_end = time.monotonic() + 2.0 * SLOW
    while time.monotonic() < t_end:
        write_tokens(tok, "%s\nadmin %s\n%s%02d-padding-0123456789\n"
                     % (T2, T3, "extra-token-", n))
        d.proc.send_signal(signal.SIGHUP)
        n += 1
        time.sleep(0.02)
    stop[0] = True
    for t in threads:
        t.join(10 * SLOW)
    time.sleep(0.2 * SLOW)
    reloaded = lt.read_text(log).count("reloaded: 3 tokens (1 admin)")
    R.check(not fails and sum(counts) > 20 and reloaded > 0,
            "%d requests on 4 threads during %d SIGHUPs (%d reloads logged):"
            " every one 200" % (sum(counts), n, reloaded), fails[:5])
    serves(d, T2, "after the SIGHUPs")


def stops(d, what):
    rc, took, killed = d.stop(10.0)
    R.check(rc == 0 and not killed, "%s: SIGTERM stops it with exit 0"
            % what, (rc, took, killed))


def no_tokens(exe, tmp):
    d = lt.Daemon(exe, os.path.join(tmp, "state-open"),
                  os.path.join(tmp, "open.log"), workers=1)
    d.start()
    line = hup(d, d.log_path, "SIGHUP:")
    R.check(line is not None and "no tokens_file is set: authentication "
            "stays off" in line, "no tokens_file: SIGHUP says "
            "authentication stays off (in stderr, no log_file)", line)
    R.check(status(d, None) == 200,
            "no tokens_file: after SIGHUP a request without a token is "
            "served")
    stops(d, "no tokens_file")


def start_error(exe, tmp):
    bad = os.path.join(tmp, "no-such-dir", "litblitd.log")
    conf = os.path.join(tmp, "badlog.conf")
    with open(conf, "w") as f:
        f.write("log_file = %s\n" % bad)
    argv = lt.WRAPPER + [exe, "-c", conf, "--listen",
                         "127.0.0.1:%d" % lt.free_port(), "--state-dir",
                         os.path.join(tmp, "state-badlog")]
    p = subprocess.run(argv, stdin=subprocess.DEVNULL,
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                       timeout=10 * SLOW)
    text = p.stdout.decode("utf-8", "replace")
    R.check(p.returncode == 2 and
            ("log_file: %s: No such file or directory" % bad) in text,
            "a log_file that cannot be opened at start: exit 2 naming the "
            "key and the path", (p.returncode, text[-300:]))


def body(exe, cli, tmp):
    got = lt.section(R, "tokens", tokens, exe, tmp)
    if got is None:
        return
    d, tok, log = got
    lt.section(R, "log rotation", rotate, d, tmp, log)
    lt.section(R, "race", race, d, tok, log)
    if R.failed:
        lt.note("log_file:\n" + lt.read_text(log)[-3000:])
    stops(d, "after every step")
    lt.section(R, "no tokens_file", no_tokens, exe, tmp)
    lt.section(R, "log_file at start", start_error, exe, tmp)


if __name__ == "__main__":
    sys.exit(lt.run_test(R, "sighup", body))
