#!/bin/sh
# litblit_chunks.sh: a Blender shot on a render farm, in chunks, in three
# stages any farm manager can call (see doc/blender.md, "On a render
# farm"; a Slurm array is shown there):
#
#   litblit_chunks.sh job     SHOT.blend SHARED EXEMPLAR [PARTIAL.json]
#       once, first: SHARED/job.json, the whole shot's job (the scene's
#       frame range, one camera per frame; no rendering) and
#       SHARED/frames.txt (the Blender frame of each job frame);
#   litblit_chunks.sh passes  SHOT.blend SHARED A B
#       one task per chunk, after "job": Blender renders the passes of
#       Blender frames A..B into SHARED/normals_FFFF.exr;
#   litblit_chunks.sh stylise SHARED OUT A B
#       one task per chunk, after that chunk's "passes" (on any machine
#       with litblit, no Blender needed): litblit renders frames A..B of the
#       whole shot's job (litblit render --range) into
#       OUT/frame_FFFF.png (and <layer>_FFFF.png), numbered by Blender frame.
#
# A, B are Blender frame numbers within the scene's range. A frame depends
# only on the shot's job and its number, so the frames are byte-identical
# to those of one run over the whole shot, however it is chunked.
#
# Environment: BLENDER (default blender), BLENDER_ARGS (options before the
# .blend, e.g. "-t 4"), LITBLIT (default litblit),
# LITBLIT_BLENDER (the add-on, default litblit_blender.py beside this
# script), SAMPLES (Cycles samples of the passes, default 16), THREADS
# (litblit's --threads, default: litblit's own choice), EXEMPLAR_NORMALS
# (for "job": the exemplar's own normal map, when EXEMPLAR is a painting
# over a frame, e.g. the add-on's paint_FFFF_normals.png), SURFACE (the
# add-on's --surface for "job" and "passes", alike: default rest).
# Exit status: 0 done, 1 a failure, 2 a usage error; the reason on stderr.
set -u
prog=litblit_chunks.sh
here=$(cd "$(dirname "$0")" && pwd)
: "${BLENDER:=blender}" "${LITBLIT:=litblit}" "${SAMPLES:=16}"
: "${LITBLIT_BLENDER:=$here/litblit_blender.py}"
usage() {
	echo "usage: $prog job SHOT.blend SHARED EXEMPLAR [PARTIAL.json]" >&2
	echo "       $prog passes SHOT.blend SHARED A B" >&2
	echo "       $prog stylise SHARED OUT A B" >&2
	exit 2
}
die() { echo "$prog: error: $*" >&2; exit 1; }
int() { case "$1" in '' | *[!0-9-]* | ?*-*) return 1 ;; esac; }
# blender_run WHAT SHOT.blend ARGS...: the add-on headless
blender_run() {
	what=$1 shot=$2; shift 2
	# shellcheck disable=SC2086  # BLENDER_ARGS: words
	"$BLENDER" -b ${BLENDER_ARGS:-} "$shot" --python "$LITBLIT_BLENDER" -- "$@" ||
		die "$what: blender (the add-on) failed on $shot: see its messages above"
}

[ $# -ge 1 ] || usage
stage=$1; shift
case "$stage" in
job)
	[ $# -eq 3 ] || [ $# -eq 4 ] || usage
	[ -f "$1" ] || die "no shot $1"
	[ -f "$3" ] || die "no exemplar $3"
	set -- "$1" "$2" "$3" "${4:-}"
	[ -z "$4" ] || [ -f "$4" ] || die "no partial job $4"
	[ -z "${EXEMPLAR_NORMALS:-}" ] || [ -f "$EXEMPLAR_NORMALS" ] ||
		die "no exemplar normals $EXEMPLAR_NORMALS (EXEMPLAR_NORMALS)"
	blender_run "the shot's job" "$1" --job-only --cache "$2" --exemplar "$3" \
		${4:+--job "$4"} ${EXEMPLAR_NORMALS:+--exemplar-normals "$EXEMPLAR_NORMALS"} \
		${SURFACE:+--surface "$SURFACE"}
	[ -f "$2/job.json" ] && [ -f "$2/frames.txt" ] ||
		die "the add-on wrote no $2/job.json"
	;;
passes)
	[ $# -eq 4 ] || usage
	int "$3" && int "$4" || die "frames '$3' '$4': expected two Blender frame numbers"
	[ -f "$1" ] || die "no shot $1"
	[ -f "$2/job.json" ] || die "no $2/job.json: run '$prog job' first"
	blender_run "the passes of frames $3-$4" "$1" --passes-only --cache "$2" --samples "$SAMPLES" \
		--frames "$3-$4" ${SURFACE:+--surface "$SURFACE"}
	;;
stylise)
	[ $# -eq 4 ] || usage
	shared=$1 out=$2 a=$3 b=$4
	int "$a" && int "$b" || die "frames '$a' '$b': expected two Blender frame numbers"
	[ -f "$shared/job.json" ] && [ -f "$shared/frames.txt" ] ||
		die "no $shared/job.json and frames.txt: run '$prog job' first"
	# Blender frame -> job frame: its line in frames.txt, less one
	ia=$(grep -nx -e "$a" "$shared/frames.txt" | head -1 | cut -d: -f1)
	ib=$(grep -nx -e "$b" "$shared/frames.txt" | head -1 | cut -d: -f1)
	[ -n "$ia" ] && [ -n "$ib" ] ||
		die "frames $a-$b: not frames of the shot (its frames are $(head -1 "$shared/frames.txt")-$(tail -1 "$shared/frames.txt"), $shared/frames.txt)"
	[ "$ia" -le "$ib" ] || die "frames $a-$b: the range ends before it starts"
	mkdir -p "$out" || die "cannot create $out"
	work=$(mktemp -d "$out/.chunk-$a-$b.XXXXXX") || die "cannot create a folder in $out"
	trap 'rm -rf "$work"' EXIT
	trap 'exit 130' INT TERM HUP
	# the job's paths are relative to its folder; litblit's progress and
	# Saved: lines to stderr, so that stdout's name the frames in OUT
	"$LITBLIT" render "$shared/job.json" --range "$((ia - 1))-$((ib - 1))" \
		-o "$work" --progress plain ${THREADS:+--threads "$THREADS"} >&2 ||
		die "litblit render of frames $a-$b failed (above)"
	n=0
	for f in "$work"/*_*.png; do
		[ -f "$f" ] || continue
		name=$(basename "$f" .png)
		layer=${name%_*} idx=${name##*_}
		case "$idx" in '' | *[!0-9]*) continue ;; esac
		n0=${idx#"${idx%%[!0]*}"}	# no leading zeros: not octal
		bf=$(sed -n "$((${n0:-0} + 1))p" "$shared/frames.txt")
		[ -n "$bf" ] || die "$f: no Blender frame for job frame $idx"
		dst=$(printf '%s/%s_%04d.png' "$out" "$layer" "$bf")
		mv -f "$f" "$dst" || die "cannot move $f to $dst"
		echo "Saved: '$dst'"
		n=$((n + 1))
	done
	[ $n -gt 0 ] || die "litblit wrote no frames for $a-$b"
	;;
*)
	usage
	;;
esac
