#!/usr/bin/python3
"""Write a run of tests/bench into doc/performance.md: the tables between
the markers `<!-- bench:begin -->` and `<!-- bench:end -->` are replaced
by the run's figures, with the date, the commit and the data it used.
scripts/run bench calls this after a whole run (no --quick, --only or
--one-thread); by hand:

    bench_doc.py DOC.md OUTPUT.txt --commit REV [--date 'YYYY-MM-DD HH:MM UTC']

OUTPUT.txt is what bench printed: its first line names the data, and
its JSON lines (one per scenario and thread count) are the figures.
Exit 1 with a message when the markers or the figures are missing, so a
failed run never blanks the document.
"""
import argparse
import datetime
import json
import os
import sys

BEGIN = "<!-- bench:begin -->"
END = "<!-- bench:end -->"
MATLAB_S = 5.3


def ms(v):
    return f"{v:.1f} ms" if v >= 10 else f"{v:.2f} ms"


def ratio(v, rng, bold=False):
    s = f"{v:.2f}"
    if bold:
        s = f"**{s}**"
    if rng and rng[0] != rng[1]:
        s += f" ({rng[0]:.2f}–{rng[1]:.2f})"
    return s


def render_rows(rows):
    out = ["| scenario (1024², k = 200) | threads | decode | cluster | transfer |"
           " PNG encode | setup (once) | job / encode alone | job / I/O floor |"
           " wall per frame | vs. MATLAB (5.3 s) |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    last = None
    for r in rows:
        m = r["median_ms"]
        kind = r["scenario"][2:]
        name = f"({r['scenario'][0]}) {kind}{'' if kind == r['mode'] else ', ' + r['mode']}, {r['frames']} frames"
        cl = "–" if m["cluster"] == 0 else ms(m["cluster"])
        out.append("| {} | {} | {} | {} | {} | {} | {:.0f} ms | {} | {} | {} | {:.0f}× |".format(
            name if name != last else "", r["threads"], ms(m["decode"]), cl,
            ms(m["transfer"]), ms(m["encode"]), r["setup_ms"],
            ratio(r["job_over_encode"], r.get("job_over_encode_range")),
            ratio(r["job_over_floor"], r.get("job_over_floor_range"), bold=True),
            ms(r["wall_ms_per_frame"]), MATLAB_S * 1e3 / r["wall_ms_per_frame"]))
        last = name
    return out


def render_decode(rows):
    out = ["| layout | PNG, CPU | EXR, CPU | EXR / PNG, one thread | two threads: wall / CPU | EXR / PNG, two threads (wall) |",
           "|---|---|---|---|---|---|"]
    for r in rows:
        out.append("| {} ({} KB) | {} | {} | {} | {} / {} | {} |".format(
            r["layout"], r["exr_bytes"] // 1000, ms(r["png_cpu_ms"]), ms(r["exr_cpu_ms"]),
            ratio(r["exr_over_png"], [r["exr_over_png_min"], r["exr_over_png_max"]], True),
            ms(r["exr2_ms"]), ms(r["exr2_cpu_ms"]),
            ratio(r["exr2_over_png"], [r["exr2_over_png_min"], r["exr2_over_png_max"]])))
    return out


def render_anim(rows):
    out = ["| format (defaults) | wall per frame | CPU per frame | bytes per frame |",
           "|---|---|---|---|"]
    for r in rows:
        out.append("| {} | {} | {} | {:.0f} KB |".format(
            r["format"], ms(r["ms_per_frame"]), ms(r["cpu_ms_per_frame"]),
            r["bytes"] / r["frames"] / 1000))
    return out


def render_surface(rows):
    out = []
    for r in rows:
        if r["scenario"] == "g-surface":
            out.append("- the clustering: **{}** a frame ({}–{}): features {}, cubes {},"
                       " assignment {}, result {} ({} clusters for k = {})".format(
                           ms(r["cluster_cpu_ms"]), ms(r["cluster_cpu_min_ms"]),
                           ms(r["cluster_cpu_max_ms"]), ms(r["features_ms"]),
                           ms(r["cubes_ms"]), ms(r["assign_ms"]), ms(r["result_ms"]),
                           r["clusters"], r["k"]))
        else:
            out.append("- a job of {} of them at {} thread{} (decode, positions, render,"
                       " encode): {} a frame".format(
                           r["frames"], r["threads"], "" if r["threads"] == 1 else "s",
                           ms(r["cpu_ms_per_frame"])))
    return out


def render_other(rows):
    """Scenarios this script has no table for: their figures as they are."""
    out = []
    for r in rows:
        fig = ", ".join(f"{k} {v}" for k, v in r.items() if k != "scenario")
        out.append(f"- `{r['scenario']}`: {fig}")
    return out


def block(lines_in, commit, date):
    data = "?"
    runs = []
    for ln in lines_in:
        ln = ln.strip()
        if ln.startswith("data: "):
            data = ("generated (`litblit sample`'s exemplar and golem)"
                    if ln.startswith("data: generated") else
                    f"the real golem maps and style 01 (`{os.path.basename(ln[6:].rstrip('/'))}`)")
        elif ln.startswith("{"):
            runs.append(json.loads(ln))
    frame = [r for r in runs if "median_ms" in r]
    if not frame:
        raise ValueError("no scenario's figures in the bench output")
    dec = [r for r in runs if r["scenario"] == "e-decode"]
    anim = [r for r in runs if r["scenario"] == "f-anim"]
    surf = [r for r in runs if r["scenario"] in ("g-surface", "g-surface-job")]
    other = [r for r in runs if r not in frame and r not in dec and r not in anim
             and r not in surf]
    reps = max(r.get("runs", 1) for r in frame)
    out = [BEGIN,
           f"Written by `scripts/run bench` on {date}, commit `{commit}`,"
           f" {reps} run{'s' if reps > 1 else ''} of each scenario"
           f" (medians; ranges in brackets), data: {data}.",
           "", *render_rows(frame)]
    if dec:
        out += ["", "Map decode (e), 1024² normals into the guide, CPU time:", "",
                *render_decode(dec)]
    if anim:
        out += ["", f"Animation encodes (f), {anim[0]['frames']} frames of (a):", "",
                *render_anim(anim)]
    if surf:
        out += ["", "Surface clustering (g), 1024² maps with a position pass, one core,"
                " CPU time:", "", *render_surface(surf)]
    if other:
        out += ["", "Other scenarios:", "", *render_other(other)]
    out.append(END)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("doc")
    ap.add_argument("output")
    ap.add_argument("--commit", required=True)
    ap.add_argument("--date")
    a = ap.parse_args()
    date = a.date or datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    with open(a.doc, encoding="utf-8") as f:
        doc = f.read().split("\n")
    try:
        i, j = doc.index(BEGIN), doc.index(END)
    except ValueError:
        sys.exit(f"bench_doc: {a.doc} has no {BEGIN} ... {END} block")
    if j < i:
        sys.exit(f"bench_doc: {a.doc}: {END} comes before {BEGIN}")
    with open(a.output, encoding="utf-8") as f:
        try:
            new = block(f.readlines(), a.commit, date)
        except (ValueError, KeyError) as e:
            sys.exit(f"bench_doc: {a.output}: {e}")
    doc[i:j + 1] = new
    with open(a.doc + ".tmp", "w", encoding="utf-8") as f:
        f.write("\n".join(doc))
    os.replace(a.doc + ".tmp", a.doc)
    print(f"bench_doc: wrote the figures into {a.doc} (commit {a.commit})")


if __name__ == "__main__":
    main()
