#!/bin/sh
# Checks of the render-farm templates in etc/farm/ that need no farm
# software: each template's chunk arithmetic and command are run for every
# chunk of a 7-frame job (chunks of 3: 0-2, 3-5, 6) and the frames must be
# exactly the chunk's and, all chunks together, byte-identical to one full
# `litblit render`. The Slurm template runs as a plain shell script with
# SLURM_ARRAY_TASK_ID set; the others are emulated from their own text
# (OpenCue's #FRAME_START#/#FRAME_END#, Deadline's <STARTFRAME>/<ENDFRAME>,
# the OpenJD CHUNK[INT] script, the Flamenco compileJob run under node with
# a stand-in author/frameChunker, HTCondor's $INT() expressions). Parsers
# that are missing (python3, PyYAML, node) skip their checks with a message.
# Run by `make check` with $LITBLIT and $top_srcdir set; exit 77 only when
# there is no litblit binary.

if [ -z "$LITBLIT" ] || [ ! -x "$LITBLIT" ]; then
	echo "skip: \$LITBLIT is not set to the litblit binary"
	exit 77
fi
top_srcdir=${top_srcdir:-$(cd "$(dirname "$0")/../.." && pwd)}
FARM=$top_srcdir/etc/farm

T=$(mktemp -d "${TMPDIR:-/tmp}/litblit-farm.XXXXXX") || exit 1
trap 'rm -rf "$T"' EXIT
cd "$T" || exit 1

passed=0
failed=0
n=0
pass() { n=$((n + 1)); passed=$((passed + 1)); echo "ok $n - $1"; }
fail() { n=$((n + 1)); failed=$((failed + 1)); echo "not ok $n - $1"; }
skip() { echo "# skip: $1"; }
check() {
	d=$1
	shift
	if "$@"; then pass "$d"; else fail "$d"; fi
}
have() { command -v "$1" >/dev/null 2>&1; }

FRAMES=7
CHUNK=3
CHUNKS="0-2 3-5 6-6"	# what every template must produce for 7 by 3

# ---- the job and the reference render -------------------------------------
"$LITBLIT" sample -o s --size 48 >/dev/null 2>&1 &&
	"$LITBLIT" render s/job.json --frames $FRAMES --dump-job >job.json &&
	"$LITBLIT" render job.json -o full --progress none
check "a $FRAMES-frame sample job and its full render" \
	test "$(ls full/*.png | wc -l)" = $FRAMES -a -s full/litblit.json

# frames_in DIR: the frame numbers present, "0 1 2"
frames_in() {
	ls "$1" 2>/dev/null | sed -n 's/^frame_0*\([0-9][0-9]*\)\.png$/\1/p' |
		sort -n | tr '\n' ' ' | sed 's/ $//'
}
# seq_of A B: "A A+1 ... B"
seq_of() {
	i=$1 s=
	while [ "$i" -le "$2" ]; do s="$s${s:+ }$i"; i=$((i + 1)); done
	echo "$s"
}
# same_as_full DIR: every frame of the full render, byte-identical
same_as_full() {
	[ "$(frames_in "$1")" = "$(seq_of 0 $((FRAMES - 1)))" ] || return 1
	for f in full/*.png; do
		cmp -s "$f" "$1/${f#full/}" || { echo "#   $1/${f#full/} differs"; return 1; }
	done
}
# each_chunk NAME DIR CMD: run CMD A B for every chunk into DIR, checking
# that each run adds exactly the frames of its chunk, then the whole set.
each_chunk() {
	name=$1 dir=$2 cmd=$3 ok=1
	rm -rf "$dir"
	for c in $CHUNKS; do
		a=${c%-*} b=${c#*-}
		before=$(frames_in "$dir")
		if ! $cmd "$a" "$b" >"$T/log" 2>&1; then
			echo "#   $name chunk $a-$b failed:"; sed 's/^/#     /' "$T/log"; ok=0
			continue
		fi
		want=$(echo "$before $(seq_of "$a" "$b")" | tr ' ' '\n' | sed '/^$/d' |
			sort -n | uniq | tr '\n' ' ' | sed 's/ $//')
		[ "$(frames_in "$dir")" = "$want" ] ||
			{ echo "#   $name chunk $a-$b: frames now '$(frames_in "$dir")', wanted '$want'"; ok=0; }
	done
	check "$name: each chunk renders exactly its frames" test $ok = 1
	check "$name: all chunks are byte-identical to a full render" same_as_full "$dir"
}

for f in slurm.sbatch opencue.xml deadline.job deadline.plugin.txt \
	flamenco/litblit.js openjd.yaml htcondor.sub README.md; do
	check "etc/farm/$f is there" test -s "$FARM/$f"
done

# ---- Slurm: run the script itself as each array task ------------------------
SB=$FARM/slurm.sbatch
check "slurm: chunk arithmetic A = ID*CHUNK, B = min(A+CHUNK-1, FRAMES-1)" \
	sh -c "grep -q 'A=\$((SLURM_ARRAY_TASK_ID \* CHUNK))' '$SB' &&
		grep -q 'B=\$((A + CHUNK - 1))' '$SB' && grep -q 'FRAMES - 1' '$SB'"
check "slurm: #SBATCH --array with a %M limit" grep -q '^#SBATCH --array=0-[0-9]*%[0-9]' "$SB"
check "slurm: sh -n parses it" sh -n "$SB"
slurm_task() {	# the task whose chunk starts at $1
	SLURM_ARRAY_TASK_ID=$(($1 / CHUNK)) JOB=$T/job.json OUT=$T/slurm \
		CHUNK=$CHUNK FRAMES= sh "$SB"	# FRAMES read from the job
}
each_chunk "slurm" slurm slurm_task
out=$(SLURM_ARRAY_TASK_ID=3 JOB=$T/job.json OUT=$T/slurm CHUNK=$CHUNK sh "$SB" 2>&1)
check "slurm: a task past the last frame exits 0 and renders nothing" \
	test $? = 0 -a "$(ls slurm/*.png | wc -l)" = $FRAMES
check "slurm: the chunks' manifest is the full render's (the same job)" \
	cmp -s slurm/litblit.json full/litblit.json
out=$(SLURM_ARRAY_TASK_ID=0 JOB=$T/job.json OUT=$T/slurm CHUNK=$CHUNK sh "$SB" 2>/dev/null)
check "slurm: a re-run task skips its present frames" \
	sh -c "test \$(echo \"\$1\" | grep -c '^Skipped: ') = 3" - "$out"
SLURM_ARRAY_TASK_ID=0 OUT=$T/x sh "$SB" >/dev/null 2>&1
check "slurm: no JOB is an error (exit 2)" test $? = 2
SLURM_ARRAY_TASK_ID=0 JOB=$T/job.json OUT=/proc/litblit-farm-x CHUNK=$CHUNK FRAMES=$FRAMES sh "$SB" >/dev/null 2>&1
check "slurm: a failing render fails the task (exit 1)" test $? = 1
# a reused output folder: another job's task is refused, the frames kept
sed 's/"k": 200/"k": 50/' job.json >job-k50.json
cp slurm/frame_0000.png f0.png
SLURM_ARRAY_TASK_ID=0 JOB=$T/job-k50.json OUT=$T/slurm CHUNK=$CHUNK FRAMES=$FRAMES sh "$SB" >/dev/null 2>"$T/log"
check "slurm: a task of another job on the folder fails (exit 2), naming params.k and --overwrite" \
	sh -c "test $? = 2 && grep -q \"its frames belong to another job (params.k differs).*--overwrite\" '$T/log' &&
		cmp -s f0.png slurm/frame_0000.png"


# ---- OpenCue: the <cmd> with #FRAME_START#/#FRAME_END# ------------------------
OC=$FARM/opencue.xml
check "opencue: <cmd> uses --range #FRAME_START#-#FRAME_END#" \
	grep -q -- '--range #FRAME_START#-#FRAME_END#' "$OC"
check "opencue: a <range> and a <chunk> size" \
	sh -c "grep -q '<range>0-[0-9]*</range>' '$OC' && grep -q '<chunk>[0-9]*</chunk>' '$OC'"
if have python3 && python3 -c 'import xml.dom.minidom' 2>/dev/null; then
	check "opencue: well-formed XML" \
		python3 -c 'import sys, xml.dom.minidom as m; m.parse(sys.argv[1])' "$OC"
else
	skip "opencue: no python3 to parse the XML"
fi
OC_CMD=$(sed -n 's:.*<cmd>\(.*\)</cmd>.*:\1:p' "$OC")
opencue_frame() {	# what RQD runs for the chunk $1..$2
	c=$(echo "$OC_CMD" | sed "s/#FRAME_START#/$1/g; s/#FRAME_END#/$2/g;
		s:/shared/shot/job.json:$T/job.json:; s:/shared/shot/out:$T/opencue:;
		s:^litblit :\"\$LITBLIT\" :")
	eval "$c"
}
each_chunk "opencue" opencue opencue_frame

# ---- Deadline: CommandLine plugin, <STARTFRAME>/<ENDFRAME> -----------------------
DJ=$FARM/deadline.job DP=$FARM/deadline.plugin.txt
check "deadline: a CommandLine job with Frames and ChunkSize" \
	sh -c "grep -qx 'Plugin=CommandLine' '$DJ' && grep -q '^Frames=0-[0-9]*$' '$DJ' &&
		grep -q '^ChunkSize=[0-9]*$' '$DJ'"
check "deadline: Arguments use --range <STARTFRAME>-<ENDFRAME>" \
	grep -q -- '^Arguments=.*--range <STARTFRAME>-<ENDFRAME>' "$DP"
check "deadline: every line of both files is key=value" \
	sh -c "! grep -v '^[A-Za-z][A-Za-z0-9]*=' '$DJ' '$DP'"
DL_ARGS=$(sed -n 's/^Arguments=//p' "$DP")
deadline_task() {
	c=$(echo "$DL_ARGS" | sed "s/<STARTFRAME>/$1/g; s/<ENDFRAME>/$2/g; s/<QUOTE>/\"/g;
		s:/shared/shot/job.json:$T/job.json:; s:/shared/shot/out:$T/deadline:")
	eval "\"\$LITBLIT\" $c"
}
each_chunk "deadline" deadline deadline_task

# ---- Open Job Description: CHUNK[INT] task parameter, --progress openjd -------------
OJ=$FARM/openjd.yaml
check "openjd: CHUNK[INT] over the frames, contiguous chunks of ChunkSize" \
	sh -c "grep -q 'type: CHUNK\[INT\]' '$OJ' && grep -q 'rangeConstraint: CONTIGUOUS' '$OJ' &&
		grep -q 'defaultTaskCount: \"{{Param.ChunkSize}}\"' '$OJ' &&
		grep -q -- '- TASK_CHUNKING' '$OJ'"
check "openjd: the task runs --range {{Task.Param.Frame}} --progress openjd" \
	sh -c "grep -q -- '--range \"{{Task.Param.Frame}}\"' '$OJ' && grep -q -- '--progress openjd' '$OJ'"
if have python3 && python3 -c 'import yaml' 2>/dev/null; then
	check "openjd: parses as YAML, a jobtemplate-2023-09" python3 - "$OJ" <<'EOF'
import sys, yaml
d = yaml.safe_load(open(sys.argv[1]))
assert d["specificationVersion"] == "jobtemplate-2023-09"
assert "TASK_CHUNKING" in d["extensions"]
names = {p["name"] for p in d["parameterDefinitions"]}
assert {"JobFile", "OutDir", "Frames", "ChunkSize"} <= names, names
step = d["steps"][0]
tp = step["parameterSpace"]["taskParameterDefinitions"][0]
assert tp["type"] == "CHUNK[INT]" and tp["chunks"]["rangeConstraint"] == "CONTIGUOUS"
files = step["script"]["embeddedFiles"]
assert step["script"]["actions"]["onRun"]["command"] == "{{Task.File.%s}}" % files[0]["name"]
open("openjd_task.sh", "w").write(files[0]["data"])
EOF
	# a contiguous chunk is "A-B", or "A" when it holds one frame
	openjd_task() {
		r=$1-$2
		[ "$1" = "$2" ] && r=$1
		sed "s:{{Task.Param.Frame}}:$r:g; s:{{Param.Litblit}}:$LITBLIT:g;
			s:{{Param.JobFile}}:$T/job.json:g; s:{{Param.OutDir}}:$T/openjd:g" \
			openjd_task.sh >openjd_run.sh &&
			sh openjd_run.sh >openjd_out && cat openjd_out
	}
	if [ -s openjd_task.sh ]; then
		each_chunk "openjd" openjd openjd_task
		check "openjd: the last chunk ends with openjd_progress: 100 and done" \
			sh -c "grep -qx 'openjd_progress: 100' openjd_out &&
				tail -n 1 openjd_out | grep -q '^openjd_status: done'"
	fi
else
	skip "openjd: no python3 with PyYAML to parse the template (grep checks only)"
fi

# ---- Flamenco: the job type under node ------------------------------------------------
FL=$FARM/flamenco/litblit.js
check "flamenco: JOB_TYPE, compileJob, frameChunker, author.Task, exec commands" \
	sh -c "grep -q '^const JOB_TYPE = {' '$FL' && grep -q '^function compileJob(job)' '$FL' &&
		grep -q 'frameChunker(settings.frames, settings.chunk_size)' '$FL' &&
		grep -q 'author.Task(' '$FL' && grep -q 'author.Command(\"exec\"' '$FL'"
if have node; then
	{ echo "(function () {"; cat "$FL"; echo "});"; } >flamenco_check.js
	check "flamenco: node --check parses it" node --check flamenco_check.js
	# run compileJob with stand-ins for Flamenco's globals; print the commands
	{
		cat "$FL"
		cat <<'EOF'
// Flamenco's frameChunker: "0-6" by 3 -> "0-2", "3-5", "6"
function frameChunker(frames, size) {
    const all = [];
    for (const part of frames.split(",")) {
        const [a, b] = part.split("-").map(Number);
        for (let f = a; f <= (isNaN(b) ? a : b); f++) all.push(f);
    }
    const out = [];
    for (let i = 0; i < all.length; i += size) {
        const c = all.slice(i, i + size);
        out.push(c.length === 1 ? `${c[0]}` : `${c[0]}-${c[c.length - 1]}`);
    }
    return out;
}
const author = {
    Task: (name, type) => ({ name, type, cmds: [],
                             addCommand(c) { this.cmds.push(c); } }),
    Command: (type, params) => ({ type, params }),
};
const [frames, chunk, jobFile, outDir, exe] = process.argv.slice(2);
const tasks = [];
for (const s of JOB_TYPE.settings)
    if (!s.key) throw new Error("setting without a key");
compileJob({ settings: { frames, chunk_size: Number(chunk), job_file: jobFile,
                         out_dir: outDir, litblit_cmd: exe },
             addTask: (t) => tasks.push(t) });
for (const t of tasks)
    for (const c of t.cmds) {
        if (c.type !== "exec") throw new Error("not exec: " + c.type);
        console.log([t.name, c.params.exe].concat(c.params.args).join("\t"));
    }
EOF
	} >flamenco_run.js
	if node flamenco_run.js "0-$((FRAMES - 1))" $CHUNK "$T/job.json" "$T/flamenco" \
		"$LITBLIT" >flamenco_cmds 2>flamenco_err; then
		pass "flamenco: compileJob runs"
		check "flamenco: one task per chunk: render-0-2, render-3-5, render-6" \
			test "$(cut -f1 flamenco_cmds | tr '\n' ' ')" = "render-0-2 render-3-5 render-6 "
		flamenco_task() {
			r=$1-$2
			[ "$1" = "$2" ] && r=$1
			line=$(awk -F '\t' -v n="render-$r" '$1 == n' flamenco_cmds)
			[ -n "$line" ] || { echo "no task render-$r"; return 1; }
			echo "$line" | cut -f2- | tr '\t' '\n' >flamenco_argv
			# run the exec command's exe and args as Flamenco would
			set --
			while IFS= read -r w; do set -- "$@" "$w"; done <flamenco_argv
			"$@"
		}
		each_chunk "flamenco" flamenco flamenco_task
	else
		sed 's/^/#   /' flamenco_err
		fail "flamenco: compileJob runs"
	fi
else
	skip "flamenco: no node to parse and run the job type (grep checks only)"
fi

# ---- HTCondor: $(Process) and $INT() --------------------------------------------------
HC=$FARM/htcondor.sub
check "htcondor: FIRST = Process*CHUNK, LAST = min(FIRST+CHUNK-1, FRAMES-1)" \
	sh -c "grep -q '^FIRST = \$(Process) \* \$(CHUNK)$' '$HC' &&
		grep -q '^LAST  = ifThenElse(\$(FIRST) + \$(CHUNK) - 1 < \$(FRAMES) - 1, \$(FIRST) + \$(CHUNK) - 1, \$(FRAMES) - 1)$' '$HC'"
check "htcondor: arguments use --range \$INT(FIRST)-\$INT(LAST); queue \$(NCHUNKS)" \
	sh -c "grep -q -- '--range \$INT(FIRST)-\$INT(LAST)' '$HC' && grep -q '^queue \$(NCHUNKS)$' '$HC'"
if have condor_submit; then
	check "htcondor: condor_submit -dry-run accepts it" \
		condor_submit -dry-run - "$HC" JOBFILE="$T/job.json" OUTDIR="$T/htcondor" >/dev/null
else
	skip "htcondor: no condor_submit for a dry run"
fi
if have python3; then
	# expand the macros for one $(Process) and evaluate $INT() the way
	# condor_submit does (ClassAd arithmetic and ifThenElse)
	htcondor_job() {
		python3 - "$HC" $(($1 / CHUNK)) $FRAMES $CHUNK "$T/job.json" "$T/htcondor" <<'EOF' >htcondor_argv &&
import re, sys
path, proc, frames, chunk, jobfile, outdir = sys.argv[1:]
m = {}
for line in open(path):
    line = line.split("#", 1)[0].strip()
    k, eq, v = line.partition("=")
    if eq and " " not in k.strip():
        m[k.strip()] = v.strip()
m.update(Process=proc, FRAMES=frames, CHUNK=chunk, JOBFILE=jobfile, OUTDIR=outdir)
def expand(s):
    for _ in range(10):
        s = re.sub(r"\$\((\w+)\)", lambda g: m[g.group(1)], s)
    return s
def ifThenElse(c, a, b):
    return a if c else b
def INT(name):
    return str(int(eval(expand(m[name]), {"ifThenElse": ifThenElse})))
args = re.sub(r"\$INT\((\w+)\)", lambda g: INT(g.group(1)), m["arguments"])
print("\n".join(expand(args).strip('"').split()))
EOF
		{
			set --
			while IFS= read -r w; do set -- "$@" "$w"; done <htcondor_argv
			"$LITBLIT" "$@"
		}
	}
	each_chunk "htcondor" htcondor htcondor_job
else
	skip "htcondor: no python3 to evaluate the \$INT() expressions"
fi

echo "1..$n"
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
