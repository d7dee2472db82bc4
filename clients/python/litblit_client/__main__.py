"""python3 -m litblit_client: render on a litblitd from the shell.

    python3 -m litblit_client render --server http://127.0.0.1:8080 \\
        -e exemplar.png -n normals.png -o out --frames 8

uploads what the server lacks, submits the job, prints its progress, and
saves the frames of every layer the job renders into the output folder
under litblit render's names (and, with --animation, the animation)."""

import argparse
import json
import os
import sys

from .client import ApiError, Client, LitblitError, __version__

PROG = "litblit_client"


def _set(doc, key, value):
    """doc[a][b] = value for the key "a.b", making the objects on the way."""
    parts = key.split(".")
    for p in parts[:-1]:
        if not isinstance(doc.get(p), dict):
            doc[p] = {}
        doc = doc[p]
    doc[parts[-1]] = value


def _value(s):
    try:
        return json.loads(s)
    except ValueError:
        return s


def job_document(args):
    """The job document of the command line: --job FILE, then the options
    over it."""
    doc = {}
    if args.job:
        with open(args.job, encoding="utf-8") as f:
            doc = json.load(f)
        if not isinstance(doc, dict):
            raise LitblitError("%s: not a JSON object" % args.job)
        # the files come from -e and -n; names in the file are not asset ids
        for k in ("exemplar", "normals", "exemplar_normals"):
            doc.pop(k, None)
        if isinstance(doc.get("guide"), dict):
            doc["guide"].pop("position", None)
    for key, value in (("name", args.name), ("frames", args.frames),
                       ("fps", args.fps), ("mode", args.mode),
                       ("params.k", args.k), ("params.sigma", args.sigma),
                       ("params.seed", args.seed)):
        if value is not None:
            _set(doc, key, value)
    if args.layers:
        doc["layers"] = [s for s in args.layers.split(",") if s]
    if args.theta:
        _set(doc, "lighting.theta", list(args.theta))
    if args.phi:
        _set(doc, "lighting.phi", list(args.phi))
    if args.flip_y:
        doc["flip_y"] = True
    for kv in args.set or []:
        key, eq, value = kv.partition("=")
        if not eq or not key:
            raise LitblitError("--set %s: expected KEY=VALUE, e.g. "
                               "params.wp=2" % kv)
        _set(doc, key, _value(value))
    return doc


class Progress:
    """Prints "job ID: DONE/TOTAL frames" on stderr: in place on a
    terminal, a line per change otherwise."""

    def __init__(self, job_id, quiet):
        self.job_id = job_id
        self.quiet = quiet
        self.last = None
        self.tty = sys.stderr.isatty()

    def __call__(self, done, total):
        if self.quiet or (done, total) == self.last:
            return
        self.last = (done, total)
        msg = "%s: job %s: %s/%s frames" % (PROG, self.job_id, done, total)
        if self.tty:
            sys.stderr.write("\r" + msg)
        else:
            sys.stderr.write(msg + "\n")
        sys.stderr.flush()

    def end(self):
        if self.tty and self.last is not None and not self.quiet:
            sys.stderr.write("\n")


def render(args):
    token = args.token
    if args.token_file:
        with open(args.token_file, encoding="utf-8") as f:
            token = f.read().strip()
    client = Client(args.server, token=token)
    doc = job_document(args)
    normals = args.normals[0] if len(args.normals) == 1 else args.normals
    job = client.submit(doc, exemplar=args.exemplar, normals=normals,
                        exemplar_normals=args.exemplar_normals,
                        position=args.position)
    say = (lambda m: None) if args.quiet else \
        (lambda m: print("%s: %s" % (PROG, m), file=sys.stderr, flush=True))
    files = 1 + len(args.normals) + len(args.position or []) \
        + (1 if args.exemplar_normals else 0)
    say("job %s submitted (%d of its %d file(s) uploaded, the others "
        "already on the server)" % (job.id, len(job.uploaded), files))
    progress = Progress(job.id, args.quiet)
    try:
        final = job.wait(on_progress=progress)
    except KeyboardInterrupt:
        progress.end()
        say("interrupted: cancelling job %s" % job.id)
        try:
            job.cancel()
        except LitblitError:
            pass
        return 130
    progress.end()
    for w in final.get("warnings") or []:
        say("warning: %s" % w)
    if final.get("status") != "succeeded":
        say("job %s %s: %s" % (job.id, final.get("status"),
                               final.get("error")))
        return 1
    layers = (final.get("spec") or {}).get("layers") or ["final"]
    count = 0
    for layer in layers:
        count += len(job.download_frames(args.out, layer))
    say("wrote %d file(s) into %s" % (count, args.out))
    if args.animation:
        job.download_animation(args.animation)
        say("wrote %s" % args.animation)
    return 0


def parser():
    p = argparse.ArgumentParser(
        prog="python3 -m " + PROG,
        description="A client for litblitd, the litblit render service.")
    p.add_argument("--version", action="version",
                   version="%(prog)s " + __version__)
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    r = sub.add_parser(
        "render", help="upload, submit a job, follow it, download its frames",
        description="Upload the files the server lacks, submit a job, print "
        "its progress and save its frames (every layer it renders, under "
        "litblit render's names) into the output folder.")
    r.add_argument("--server", default=os.environ.get("LITBLIT_SERVER"),
                   required="LITBLIT_SERVER" not in os.environ,
                   help="litblitd's URL, e.g. http://127.0.0.1:8080 "
                   "(default $LITBLIT_SERVER)")
    r.add_argument("--token", default=os.environ.get("LITBLIT_TOKEN"),
                   help="bearer token (default $LITBLIT_TOKEN; a token on "
                   "the command line is seen by other users' ps)")
    r.add_argument("--token-file", metavar="FILE",
                   help="read the bearer token from FILE")
    r.add_argument("-e", "--exemplar", required=True, metavar="PNG",
                   help="the painted lit sphere (or a painting, with "
                   "--exemplar-normals)")
    r.add_argument("-n", "--normals", required=True, nargs="+", metavar="MAP",
                   help="one normal map (a rotation job) or several, one per "
                   "frame (a sequence)")
    r.add_argument("--exemplar-normals", metavar="MAP",
                   help="the exemplar's own normal map")
    r.add_argument("--position", nargs="+", metavar="EXR",
                   help="position passes, one per normal map "
                   "(guide.position)")
    r.add_argument("-o", "--out", required=True, metavar="DIR",
                   help="folder the frames are written into")
    r.add_argument("--animation", metavar="FILE",
                   help="also save the animation, its format from the "
                   "extension: .webp, .mp4, .webm or .gif")
    r.add_argument("-q", "--quiet", action="store_true",
                   help="print nothing but errors")
    j = r.add_argument_group(
        "job options", "the job document (doc/api.md, litblit(1)): --job "
        "FILE, then these over it")
    j.add_argument("--job", metavar="FILE",
                   help="a job document (JSON) to start from; its file names "
                   "are ignored (-e, -n give the files)")
    j.add_argument("--name")
    j.add_argument("--frames", type=int)
    j.add_argument("--fps", type=float)
    j.add_argument("--mode", help="multilayer, litsphere or styleblit")
    j.add_argument("--layers", metavar="L,L",
                   help="layers to render, e.g. final,clusters")
    j.add_argument("-k", "--k", type=int, help="params.k")
    j.add_argument("--sigma", type=float, help="params.sigma")
    j.add_argument("--seed", type=int, help="params.seed")
    j.add_argument("--theta", type=float, nargs=2, metavar=("START", "END"),
                   help="lighting.theta, degrees")
    j.add_argument("--phi", type=float, nargs=2, metavar=("START", "END"),
                   help="lighting.phi, degrees")
    j.add_argument("--flip-y", action="store_true",
                   help="DirectX-style maps (flip_y)")
    j.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="any field by its dotted path, the value JSON or a "
                   "string, e.g. --set params.wp=2 --set guide.y=down "
                   "(repeatable)")
    return p


def main(argv=None):
    """The command line; returns the exit status (0 done, 1 failed, 2 a
    usage error, 130 interrupted)."""
    p = parser()
    args = p.parse_args(argv)
    if args.command != "render":
        p.print_help(sys.stderr)
        return 2
    try:
        return render(args)
    except ApiError as e:
        print("%s: %s" % (PROG, e), file=sys.stderr)
        return 1
    except (LitblitError, OSError, ValueError) as e:
        print("%s: %s" % (PROG, e), file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
