#!/bin/sh
# litblit on Slurm: one job array, each task renders one chunk of frames.
#
# What to set (with --export, or edit the defaults below):
#   JOB     the job file (on storage every node sees)       [required]
#   OUT     the output folder (shared as well)               [required]
#   CHUNK   frames per array task                            [default 10]
#   FRAMES  frames in the job                  [default: read from JOB]
#   LITBLIT the litblit binary                 [default: litblit on PATH]
# and --array=0-N%M on the command line: N = ceil(FRAMES / CHUNK) - 1 tasks,
# at most M at a time (the #SBATCH line below is only a default).
#
# Submit 100 frames in chunks of 10, at most 4 tasks at once:
#   sbatch --array=0-9%4 \
#       --export=ALL,JOB=/shared/shot/job.json,OUT=/shared/shot/out,FRAMES=100,CHUNK=10 \
#       etc/farm/slurm.sbatch
#
# Task i renders frames A = i*CHUNK .. B = min(A+CHUNK-1, FRAMES-1). A task
# that fails exits non-zero (Slurm marks it FAILED); re-running it (or the
# whole array) skips the frames already present and valid in OUT, so only
# missing or damaged frames are redone. OUT/litblit.json records the job
# the frames belong to: a task of another job on OUT exits 2 and renders
# nothing (give a new OUT, or --overwrite). Run by hand with SLURM_ARRAY_TASK_ID
# set, it renders that task's chunk (tests/farm/test_templates.sh does so).
#
#SBATCH --job-name=litblit
#SBATCH --array=0-9%4
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=2
#SBATCH --output=litblit-%A_%a.log

LITBLIT=${LITBLIT:-litblit}
CHUNK=${CHUNK:-10}

if [ -z "$JOB" ] || [ -z "$OUT" ]; then
	echo "litblit slurm: set JOB and OUT (sbatch --export=ALL,JOB=...,OUT=...)" >&2
	exit 2
fi
if [ -z "$SLURM_ARRAY_TASK_ID" ]; then
	echo "litblit slurm: SLURM_ARRAY_TASK_ID is not set (submit with sbatch --array)" >&2
	exit 2
fi
if [ -z "$FRAMES" ]; then	# the effective frame count of the job
	FRAMES=$("$LITBLIT" render "$JOB" --dump-job |
		sed -n 's/^  "frames": \([0-9]*\),*$/\1/p')
	[ -n "$FRAMES" ] || { echo "litblit slurm: cannot read frames of $JOB" >&2; exit 2; }
fi

A=$((SLURM_ARRAY_TASK_ID * CHUNK))
B=$((A + CHUNK - 1))
[ "$B" -le $((FRAMES - 1)) ] || B=$((FRAMES - 1))
if [ "$A" -gt "$B" ]; then	# more array tasks than chunks: nothing to do
	echo "litblit slurm: task $SLURM_ARRAY_TASK_ID is past frame $((FRAMES - 1)), nothing to render"
	exit 0
fi

# the worker's cores: Slurm's allocation, else litblit's default (all)
exec "$LITBLIT" render "$JOB" --range "$A-$B" -o "$OUT" --progress plain \
	${SLURM_CPUS_PER_TASK:+--threads "$SLURM_CPUS_PER_TASK"}
