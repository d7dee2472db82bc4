#!/bin/sh
# A real single-node Slurm cluster on loopback inside a temporary folder:
# munged with a fresh key, slurmctld and slurmd (Debian's slurm-wlm,
# ProctrackType=proctrack/linuxproc, TaskPlugin=task/none, free non-default
# ports, absolute paths in slurm.conf). A job array (etc/farm/slurm.sbatch
# when present) renders a small job frame range by frame range; its frames
# must be byte-identical to a local `litblit render` of the same job; scancel
# must stop a long array. Then litblitd with backend = slurm (when $LITBLITD
# is set): a job through the API, byte-identical frames, one whose exemplar
# has its own normal map (exemplar_normals: the node's job file names its
# path; byte-identical frames too), cancel -> scancel,
# a daemon restart while the array runs (followed again, not resubmitted),
# the nodes' frames counted against max_store_bytes (litblit_store_bytes is
# what the state dir holds; past the budget the job fails and its array is
# canceled), failing tasks -> a failed job naming Slurm's state. Every process started
# here is stopped on exit.
# Installs nothing: skips (77), naming them, when slurm-wlm and munge are
# missing (scripts/run check installs them).
set -u
: "${LITBLIT:?}"
top_srcdir=${top_srcdir:-$(cd "$(dirname "$0")/../.." && pwd)}

need() {
	for b in munged slurmctld slurmd sbatch squeue scancel sinfo; do
		command -v "$b" >/dev/null 2>&1 || PATH=$PATH:/usr/sbin:/sbin
		command -v "$b" >/dev/null 2>&1 || return 1
	done
	return 0
}
if ! need; then
	echo "SKIP: slurm-wlm and munge are not installed (apt-get install slurm-wlm munge, or scripts/run check, which installs every test's tools)"
	exit 77
fi
if [ "$(id -u)" -ne 0 ]; then
	echo "SKIP: slurmd must run as root (SlurmUser=root) and this is not root"
	exit 77
fi

T=$(mktemp -d)
T=$(cd "$T" && pwd -P)
chmod 0755 "$T"
PIDS=""
cleanup() {
	[ -n "${SLURM_CONF:-}" ] && [ -f "$SLURM_CONF" ] &&
		scancel --full -p test >/dev/null 2>&1
	for p in $PIDS; do kill "$p" 2>/dev/null; done
	for p in $PIDS; do
		i=0
		while kill -0 "$p" 2>/dev/null && [ $i -lt 50 ]; do sleep 0.1; i=$((i + 1)); done
		kill -9 "$p" 2>/dev/null
	done
	[ -f "$T/munged.pid" ] && kill "$(cat "$T/munged.pid")" 2>/dev/null
	sleep 0.2
	rm -rf "$T"
}
trap cleanup EXIT
trap 'exit 1' INT TERM HUP

fail=0; n=0
ok() { n=$((n + 1)); echo "ok $n - $*"; }
bad() { n=$((n + 1)); echo "not ok $n - $*"; fail=1; }
logs() {
	for f in "$T"/*.log "$T"/*.out; do
		[ -s "$f" ] || continue
		echo "# --- $f"; tail -15 "$f" | sed 's/^/#   /'
	done
}

# munge: a fresh key, a private socket
dd if=/dev/urandom of="$T/munge.key" bs=1 count=1024 2>/dev/null
chmod 0400 "$T/munge.key"
mkdir -m 0700 "$T/munge"
SOCK=$T/munge/munge.socket
munged --force -S "$SOCK" --key-file="$T/munge.key" --pid-file="$T/munged.pid" \
	--log-file="$T/munged.log" --seed-file="$T/munge/munged.seed" || {
	bad "munged did not start"; logs; exit 1; }
i=0; while [ ! -S "$SOCK" ] && [ $i -lt 50 ]; do sleep 0.1; i=$((i + 1)); done
[ -S "$SOCK" ] && ok "munged runs on $SOCK" || { bad "no munge socket"; logs; exit 1; }

freeport() {
	python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'
}
NODE=$(hostname -s)
MEM=$(free -m | awk '/^Mem:/ { print int($2 / 2) }')
mkdir -p "$T/state" "$T/spool"
export SLURM_CONF="$T/slurm.conf"
# slurm.conf on two free ports; CPORT and DPORT are picked by start_cluster
write_conf() {
	cat >"$SLURM_CONF" <<CONF
ClusterName=litblit
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$CPORT
SlurmdPort=$DPORT
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$SOCK
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
ReturnToService=2
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
InactiveLimit=0
KillWait=5
MinJobAge=30
NodeName=$NODE NodeAddr=127.0.0.1 CPUs=2 RealMemory=$MEM State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
}

# Starts slurmctld and slurmd and waits for the node to be idle (a node
# comes up in 2-5 s here; a loaded machine gets 120 s x LB_TEST_SLOW).
# Returns 1 with the daemons stopped when it is not, so that one retry on
# fresh ports can tell a port taken in between from a cluster that cannot
# start.
CTLD_PID="" SLURMD_PID=""
start_cluster() {
	CPORT=$(freeport); DPORT=$(freeport)
	while [ "$DPORT" = "$CPORT" ]; do DPORT=$(freeport); done
	write_conf
	slurmctld -D -i -f "$SLURM_CONF" >>"$T/slurmctld.out" 2>&1 &
	CTLD_PID=$!
	slurmd -D -f "$SLURM_CONF" -N "$NODE" >>"$T/slurmd.out" 2>&1 &
	SLURMD_PID=$!
	PIDS="$PIDS $CTLD_PID $SLURMD_PID"
	limit=$((240 * ${LB_TEST_SLOW:-1}))
	i=0; st=""
	while [ $i -lt $limit ]; do
		st=$(sinfo -h -n "$NODE" -o %t 2>/dev/null)
		case "$st" in idle*) return 0 ;; esac
		kill -0 "$CTLD_PID" 2>/dev/null || { why="slurmctld exited"; break; }
		kill -0 "$SLURMD_PID" 2>/dev/null || { why="slurmd exited"; break; }
		why="node not idle after $((limit / 2)) s"
		sleep 0.5; i=$((i + 1))
	done
	echo "# $why (state '$st'; sinfo: $(sinfo -h 2>&1 | head -2 | tr '\n' ' '))"
	logs
	kill "$CTLD_PID" "$SLURMD_PID" 2>/dev/null
	wait "$CTLD_PID" "$SLURMD_PID" 2>/dev/null
	return 1
}
if start_cluster || { echo "# once more on fresh ports"; start_cluster; }; then
	ok "slurmctld on port $CPORT, slurmd on $DPORT: node $NODE idle"
else
	bad "the cluster did not come up twice: $why (state '$st')"; exit 1
fi

# the reference: a local render of the whole job
"$LITBLIT" sample -o "$T/job" --size 96 >/dev/null || { bad "litblit sample"; exit 1; }
FRAMES=8; CHUNK=3
"$LITBLIT" render "$T/job/job.json" --frames $FRAMES -o "$T/local" --progress none ||
	{ bad "local render"; exit 1; }
"$LITBLIT" render "$T/job/job.json" --frames $FRAMES --dump-job >"$T/work.json" ||
	{ bad "dump job"; exit 1; }
# --dump-job keeps the file's relative paths: the worker job sits next to them
cp "$T/work.json" "$T/job/work.json"
TASKS=$(( (FRAMES + CHUNK - 1) / CHUNK - 1 ))

# the array script: the template when it exists, else a minimal one
SCRIPT=$top_srcdir/etc/farm/slurm.sbatch
if [ -f "$SCRIPT" ]; then
	echo "# array script: $SCRIPT"
	SUB="sbatch --parsable --array=0-$TASKS -p test -o $T/slurm-%A_%a.out"
	SUB="$SUB --export=ALL,LITBLIT=$LITBLIT,JOB=$T/job/work.json,OUT=$T/farm,FRAMES=$FRAMES,CHUNK=$CHUNK"
	jid=$($SUB "$SCRIPT" 2>"$T/sbatch.err")
else
	echo "# array script: a minimal one (etc/farm/slurm.sbatch is not there yet)"
	cat >"$T/array.sh" <<SH
#!/bin/sh
a=\$((SLURM_ARRAY_TASK_ID * $CHUNK))
b=\$((a + $CHUNK - 1)); [ \$b -ge $FRAMES ] && b=$((FRAMES - 1))
exec "$LITBLIT" render "$T/job/work.json" --range \$a-\$b -o "$T/farm" --progress plain
SH
	chmod +x "$T/array.sh"
	jid=$(sbatch --parsable --array=0-$TASKS -p test -o "$T/slurm-%A_%a.out" \
		"$T/array.sh" 2>"$T/sbatch.err")
fi
jid=${jid%%;*}
case "$jid" in
[0-9]*) ok "sbatch --array=0-$TASKS submitted job $jid" ;;
*) bad "sbatch failed"; sed 's/^/#   /' "$T/sbatch.err"; logs; exit 1 ;;
esac
i=0
while [ $i -lt 480 ] && [ -n "$(squeue -h -j "$jid" -o %T 2>/dev/null)" ]; do
	sleep 0.5; i=$((i + 1))
done
if [ -n "$(squeue -h -j "$jid" -o %T 2>/dev/null)" ]; then
	bad "array $jid still queued after 240 s"; squeue; logs
fi
saved=$(cat "$T"/slurm-"$jid"_*.out 2>/dev/null | grep -c "^Saved: '")
[ "$saved" -eq $FRAMES ] && ok "the $((TASKS + 1)) tasks printed $saved Saved: lines" ||
	{ bad "$saved Saved: lines, not $FRAMES"; cat "$T"/slurm-*.out | sed 's/^/#   /' | tail -20; }
same=0
for f in "$T"/local/*.png; do
	cmp -s "$f" "$T/farm/$(basename "$f")" && same=$((same + 1))
done
nlocal=$(ls "$T"/local/*.png | wc -l)
nfarm=$(ls "$T"/farm/*.png 2>/dev/null | wc -l)
[ "$same" -eq "$nlocal" ] && [ "$nfarm" -eq "$nlocal" ] && [ "$nlocal" -eq $FRAMES ] &&
	ok "all $FRAMES farm frames are byte-identical to the local render" ||
	bad "$same of $nlocal local frames identical, $nfarm farm frames"

# scancel stops a long array
cat >"$T/long.sh" <<'SH'
#!/bin/sh
sleep 300
SH
chmod +x "$T/long.sh"
lid=$(sbatch --parsable --array=0-3 -p test -o "$T/long-%A_%a.out" "$T/long.sh" 2>"$T/sbatch.err")
lid=${lid%%;*}
i=0
while [ $i -lt 160 ]; do
	squeue -h -j "$lid" -o %T 2>/dev/null | grep -q RUNNING && break
	sleep 0.25; i=$((i + 1))
done
squeue -h -j "$lid" -o %T 2>/dev/null | grep -q RUNNING &&
	ok "long array $lid running" || bad "long array $lid not running"
scancel "$lid"
i=0
while [ $i -lt 240 ]; do
	left=$(squeue -h -j "$lid" -o %T 2>/dev/null | grep -vc -e CANCELLED -e COMPLETING)
	[ "$left" -eq 0 ] && break
	sleep 0.25; i=$((i + 1))
done
[ "$left" -eq 0 ] && ! pgrep -f "$T/long.sh" >/dev/null &&
	ok "scancel $lid stopped every task" || bad "after scancel: $left tasks left"

# litblitd with backend = slurm: a job renders through one sbatch --array
if [ -z "${LITBLITD:-}" ]; then
	echo "# LITBLITD is not set: the daemon's Slurm backend is not tested"
else
	LPORT=$(freeport)
	LBD=http://127.0.0.1:$LPORT
	cat >"$T/litblitd.conf" <<CONF
listen = 127.0.0.1:$LPORT
state_dir = $T/lbd
workers = 1
backend = slurm
slurm_partition = test
slurm_chunk = 3
slurm_litblit = $LITBLIT
max_store_bytes = 1G
CONF
	start_daemon() {	# config, log
		"$LITBLITD" -c "$1" >"$2" 2>&1 &
		LPID=$!
		PIDS="$PIDS $LPID"
		i=0
		while [ $i -lt 50 ] && ! curl -fsS "$LBD/healthz" >/dev/null 2>&1; do
			sleep 0.2; i=$((i + 1))
		done
	}
	start_daemon "$T/litblitd.conf" "$T/litblitd.log"
	jget() { python3 -c 'import json,sys; d=json.load(sys.stdin); print(eval(sys.argv[1]))' "$1"; }
	submit() {
		curl -fsS -F "job=@$1" -F "exemplar=@$T/job/exemplar.png" \
			-F "normal=@$T/job/normals.png" "$LBD/api/v1/jobs" | jget 'd["id"]'
	}
	wait_status() {	# id, wanted, tries of 0.5 s
		k=0
		while [ $k -lt "$3" ]; do
			st=$(curl -fsS "$LBD/api/v1/jobs/$1" | jget 'd["status"]')
			[ "$st" = "$2" ] && return 0
			case "$st" in succeeded|failed|canceled) return 1 ;; esac
			sleep 0.5; k=$((k + 1))
		done
		return 1
	}
	be=$(curl -fsS "$LBD/api/v1/info" | jget 'd["backend"]')
	[ "$be" = slurm ] && ok "/api/v1/info says backend slurm" ||
		bad "/api/v1/info backend '$be'"
	# the job without its inputs: the uploaded parts fill them in
	python3 - "$T/job/work.json" "$T/daemon.json" "$T/long.json" "$T/mid.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
del d["exemplar"], d["normals"]
json.dump(d, open(sys.argv[2], "w"))
d["frames"] = 600
json.dump(d, open(sys.argv[3], "w"))
d["frames"] = 60
json.dump(d, open(sys.argv[4], "w"))
PY
	id=$(submit "$T/daemon.json")
	[ -n "$id" ] || { bad "POST /api/v1/jobs failed"; logs; exit 1; }
	if wait_status "$id" succeeded 720; then
		ok "daemon job $id succeeded on Slurm"
	else
		bad "daemon job $id: status $st"
		curl -fsS "$LBD/api/v1/jobs/$id" | sed 's/^/#   /'
	fi
	sj=$(jget 'd.get("slurm_job","")' <"$T/lbd/jobs/$id/status.json")
	[ -n "$sj" ] && ok "status.json records Slurm job $sj" || bad "no slurm_job in status.json"
	same=0
	for f in "$T"/local/*.png; do
		cmp -s "$f" "$T/lbd/jobs/$id/$(basename "$f")" && same=$((same + 1))
	done
	[ "$same" -eq $FRAMES ] &&
		ok "all $FRAMES daemon frames are byte-identical to the local render" ||
		bad "$same of $FRAMES daemon frames identical"

	# the exemplar with its own normal map: the part exemplar_normals;
	# worker.json names the stored asset's path, which the node reads
	python3 "$top_srcdir/tests/cli/inputs_gen.py" sphere "$T/job/exn.png" 96 straight &&
	python3 - "$T/job/work.json" "$T/job/work_exn.json" "$T/daemon_exn.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
d["exemplar_normals"] = "exn.png"
json.dump(d, open(sys.argv[2], "w"))
del d["exemplar"], d["normals"], d["exemplar_normals"]
json.dump(d, open(sys.argv[3], "w"))
PY
	"$LITBLIT" render "$T/job/work_exn.json" -o "$T/local_exn" --progress none ||
		bad "local render with exemplar_normals"
	id=$(curl -fsS -F "job=@$T/daemon_exn.json" -F "exemplar=@$T/job/exemplar.png" \
		-F "exemplar_normals=@$T/job/exn.png" -F "normal=@$T/job/normals.png" \
		"$LBD/api/v1/jobs" | jget 'd["id"]')
	if [ -n "$id" ] && wait_status "$id" succeeded 720; then
		ok "daemon job $id with exemplar_normals succeeded on Slurm"
	else
		bad "daemon job with exemplar_normals '$id': status $st"
		[ -n "$id" ] && { curl -fsS "$LBD/api/v1/jobs/$id"; echo; } | sed 's/^/#   /'
	fi
	exn=$(jget 'd.get("exemplar_normals","")' <"$T/lbd/jobs/$id/worker.json" 2>/dev/null)
	case "$exn" in
	/*) [ -f "$exn" ] && cmp -s "$exn" "$T/job/exn.png" &&
		ok "its worker.json names the asset's path ($exn)" ||
		bad "worker.json's exemplar_normals '$exn' is not the uploaded file" ;;
	*) bad "worker.json names no exemplar_normals path ('$exn')" ;;
	esac
	same=0
	for f in "$T"/local_exn/*.png; do
		cmp -s "$f" "$T/lbd/jobs/$id/$(basename "$f")" && same=$((same + 1))
	done
	nexn=$(ls "$T"/local_exn/*.png 2>/dev/null | wc -l)
	differ=0
	cmp -s "$T/local_exn/frame_0000.png" "$T/local/frame_0000.png" || differ=1
	[ "$same" -eq $FRAMES ] && [ "$nexn" -eq $FRAMES ] && [ $differ -eq 1 ] &&
		ok "its $FRAMES frames are byte-identical to the local render (not the sphere's)" ||
		bad "$same of $nexn frames with exemplar_normals identical (differ from the sphere's: $differ)"
	# the nodes' frames count against max_store_bytes: the daemon's
	# byte count is what the state dir holds (but Slurm's own logs)
	counted=$(curl -fsS "$LBD/metrics" | awk '$1 == "litblit_store_bytes" { print $2 }')
	held=$(python3 - "$T/lbd" <<'PY'
import os, sys
top, total = sys.argv[1], 0
for root, dirs, files in os.walk(top):
    if root.count(os.sep) - top.count(os.sep) >= 2:
        dirs[:] = []
    for f in files:
        p = os.path.join(root, f)
        if os.path.isfile(p) and not (f.startswith("slurm-") and f.endswith(".out")):
            total += os.path.getsize(p)
print(total)
PY
)
	frames=$(cat "$T/lbd/jobs/$id"/frame_*.png | wc -c)
	if [ -n "$counted" ] && [ "$counted" -eq "$held" ]; then
		ok "litblit_store_bytes $counted: the state dir's bytes, the nodes' $FRAMES frames ($frames bytes) included"
	else
		bad "litblit_store_bytes '$counted', the state dir holds $held bytes (the nodes' frames: $frames)"
	fi

	id=$(submit "$T/long.json")
	[ -n "$id" ] || { bad "POST /api/v1/jobs failed"; logs; exit 1; }
	sj=""; i=0
	while [ $i -lt 160 ] && [ -z "$sj" ]; do
		sj=$(jget 'd.get("slurm_job","")' <"$T/lbd/jobs/$id/status.json" 2>/dev/null)
		sleep 0.25; i=$((i + 1))
	done
	i=0
	while [ $i -lt 160 ] && ! squeue -h -j "$sj" -o %T 2>/dev/null | grep -q RUNNING; do
		sleep 0.25; i=$((i + 1))
	done
	curl -fsS -X POST "$LBD/api/v1/jobs/$id/cancel" >/dev/null
	if wait_status "$id" canceled 80; then ok "daemon job $id canceled"
	else bad "daemon job $id not canceled: $st"; fi
	i=0
	while [ $i -lt 240 ]; do
		left=$(squeue -h -j "$sj" -o %T 2>/dev/null | grep -vc -e CANCELLED -e COMPLETING)
		[ "$left" -eq 0 ] && break
		sleep 0.25; i=$((i + 1))
	done
	[ "$left" -eq 0 ] && grep -q "scancel $sj" "$T/litblitd.log" &&
		ok "cancel ran scancel $sj: no task of it is left" ||
		bad "after cancel: $left tasks of $sj left"

	# a restart while the array runs: followed again, not submitted twice
	"$LITBLIT" render "$T/job/work.json" --frames 60 -o "$T/local60" --progress none
	id=$(submit "$T/mid.json")
	[ -n "$id" ] || { bad "POST /api/v1/jobs failed"; logs; exit 1; }
	sj=""; i=0
	while [ $i -lt 160 ] && [ -z "$sj" ]; do
		sj=$(jget 'd.get("slurm_job","")' <"$T/lbd/jobs/$id/status.json" 2>/dev/null)
		sleep 0.25; i=$((i + 1))
	done
	kill "$LPID"; wait "$LPID" 2>/dev/null
	live=$(squeue -h -j "$sj" -o %T 2>/dev/null | grep -c -e RUNNING -e PENDING)
	had=$(ls "$T/lbd/jobs/$id"/frame_*.png 2>/dev/null | wc -l)
	start_daemon "$T/litblitd.conf" "$T/litblitd2.log"
	if wait_status "$id" succeeded 720; then
		ok "after a restart (array $sj still queued: $live, $had of 60 frames then) job $id succeeded"
	else
		bad "after a restart job $id: status $st"
	fi
	sj2=$(jget 'd.get("slurm_job","")' <"$T/lbd/jobs/$id/status.json")
	[ "$sj2" = "$sj" ] && ! grep -q "submitting again" "$T/litblitd2.log" &&
		ok "the restarted daemon followed Slurm job $sj (no resubmission)" ||
		bad "Slurm job $sj became '$sj2' after the restart"
	same=0
	for f in "$T"/local60/*.png; do
		cmp -s "$f" "$T/lbd/jobs/$id/$(basename "$f")" && same=$((same + 1))
	done
	[ "$same" -eq 60 ] && ok "its 60 frames are byte-identical to the local render" ||
		bad "$same of 60 frames identical after the restart"

	# past max_store_bytes the nodes' frames fail their job, as a local
	# frame would, and its array is canceled
	kill "$LPID"; wait "$LPID" 2>/dev/null
	used=$(python3 -c 'import os, sys
t = 0
for r, d, f in os.walk(sys.argv[1]):
    t += sum(os.path.getsize(os.path.join(r, x)) for x in f)
print(t)' "$T/lbd")
	one=$(wc -c <"$T/local/frame_0000.png")
	sed "s|^max_store_bytes = .*|max_store_bytes = $((used + 40000 + 5 * one))|" \
		"$T/litblitd.conf" >"$T/litblitd-budget.conf"
	start_daemon "$T/litblitd-budget.conf" "$T/litblitd-budget.log"
	id=$(submit "$T/mid.json")
	wait_status "$id" failed 480
	err=$(curl -fsS "$LBD/api/v1/jobs/$id" | jget 'd["error"]')
	case "$st:$err" in
	failed:*max_store_bytes*) ok "frames past max_store_bytes fail the Slurm job ($err)" ;;
	*) bad "past max_store_bytes: status $st, error '$err'" ;;
	esac
	sj=$(jget 'd.get("slurm_job","")' <"$T/lbd/jobs/$id/status.json")
	i=0
	while [ $i -lt 240 ]; do
		left=$(squeue -h -j "$sj" -o %T 2>/dev/null | grep -vc -e CANCELLED -e COMPLETING -e COMPLETED)
		[ "$left" -eq 0 ] && break
		sleep 0.25; i=$((i + 1))
	done
	[ "$left" -eq 0 ] && ok "and its array $sj was canceled" ||
		bad "past max_store_bytes: $left tasks of $sj left"
	curl -fsS -X DELETE "$LBD/api/v1/jobs/$id" >/dev/null

	# failing tasks fail the job with Slurm's state
	kill "$LPID"; wait "$LPID" 2>/dev/null
	sed "s|^slurm_litblit = .*|slurm_litblit = $(command -v false)|" \
		"$T/litblitd.conf" >"$T/litblitd-false.conf"
	start_daemon "$T/litblitd-false.conf" "$T/litblitd3.log"
	id=$(submit "$T/daemon.json")
	wait_status "$id" failed 480
	err=$(curl -fsS "$LBD/api/v1/jobs/$id" | jget 'd["error"]')
	case "$st:$err" in
	failed:*FAILED*) ok "failing tasks: job failed ($err)" ;;
	*) bad "failing tasks: status $st, error '$err'" ;;
	esac
fi

if [ "$fail" -eq 0 ]; then echo "$n passed, 0 failed"; else echo "failed"; logs; fi
exit "$fail"
