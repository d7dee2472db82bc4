#!/usr/bin/env python3
"""The Blender add-on's copy of the Python client (issue 28): the lines
between its markers are clients/python/litblit_client/client.py as
scripts/vendor_client.py writes them (a freshness check: edit client.py,
then run the script), the check fails on a copy that differs, and the
add-on, imported outside Blender, runs the installed package when there
is one and the vendored copy otherwise. No Blender needed."""

import os
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
TOP = os.path.abspath(os.environ.get("top_srcdir") or
                      os.path.join(HERE, "..", ".."))
SCRIPT = os.path.join(TOP, "scripts", "vendor_client.py")
ADDON = os.path.join(TOP, "etc", "blender", "litblit_blender.py")
CLIENT = os.path.join(TOP, "clients", "python", "litblit_client", "client.py")
passed = failed = 0


def check(cond, what, detail=""):
    global passed, failed
    if cond:
        passed += 1
        print("ok - " + what, flush=True)
    else:
        failed += 1
        print("not ok - %s: %s" % (what, str(detail).replace("\n", "\n#   ")),
              flush=True)


def run(args, **kw):
    return subprocess.run(args, capture_output=True, text=True, timeout=120,
                          **kw)


def which_client(pythonpath):
    """(module name, file) of the client the add-on loaded, imported
    outside Blender."""
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    env.pop("PYTHONPATH", None)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    code = ("import importlib.util, sys\n"
            "s = importlib.util.spec_from_file_location('lb', %r)\n"
            "m = importlib.util.module_from_spec(s)\n"
            "s.loader.exec_module(m)\n"
            "print(m.lbc.__name__, m.lbc.__file__)\n"
            "assert m.LitblitError is m.lbc.LitblitError\n"
            "assert issubclass(m.lbc.ApiError, m.LitblitError)\n"
            "assert m.lbc.asset_id(b'') == 'sha256:' + 'e3b0c44298fc1c149afb"
            "f4c8996fb92427ae41e4649b934ca495991b7852b855'\n" % ADDON)
    r = run([sys.executable, "-c", code], env=env, cwd=tempfile.gettempdir())
    return r.returncode, r.stdout.split(), r.stderr


def main():
    r = run([sys.executable, SCRIPT, "--check", "--top", TOP])
    check(r.returncode == 0, "the add-on's vendored litblit_client is "
          "clients/python's client.py (scripts/vendor_client.py --check)",
          r.stderr)

    tmp = tempfile.mkdtemp(prefix="litblit-vendored.")
    try:
        for rel in ("etc/blender/litblit_blender.py",
                    "clients/python/litblit_client/client.py"):
            os.makedirs(os.path.join(tmp, os.path.dirname(rel)),
                        exist_ok=True)
            shutil.copy(os.path.join(TOP, rel), os.path.join(tmp, rel))
        c = os.path.join(tmp, "clients/python/litblit_client/client.py")
        with open(c, "a") as f:
            f.write("\n# a change not vendored yet\n")
        r = run([sys.executable, SCRIPT, "--check", "--top", tmp])
        check(r.returncode == 1 and "differs" in r.stderr and
              "vendor_client.py" in r.stderr,
              "a client changed since: --check fails, saying what to run",
              (r.returncode, r.stderr))
        r = run([sys.executable, SCRIPT, "--top", tmp])
        r2 = run([sys.executable, SCRIPT, "--check", "--top", tmp])
        with open(os.path.join(tmp, "etc/blender/litblit_blender.py")) as f:
            text = f.read()
        check(r.returncode == 0 and r2.returncode == 0 and
              "# a change not vendored yet" in text,
              "the script writes the copy, and --check then passes",
              (r.stdout, r.stderr, r2.stderr))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    rc, out, err = which_client(None)
    check(rc == 0 and out[:1] == ["litblit_client_vendored"],
          "without the package the add-on runs the vendored copy",
          (rc, out, err))
    rc, out, err = which_client(os.path.join(TOP, "clients", "python"))
    check(rc == 0 and out[:1] == ["litblit_client.client"] and
          os.path.realpath(out[1]) == os.path.realpath(CLIENT),
          "with the package importable the add-on runs it", (rc, out, err))
    print("%d passed, %d failed" % (passed, failed))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
