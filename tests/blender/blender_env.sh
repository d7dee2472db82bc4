# Sourced by the Blender tests: the add-on's path, skip(), the hang
# detectors' factor SLOW, Debian's blender (the test skipped, 77, naming
# it when it is missing: make check installs nothing, scripts/run check
# does), the sandbox, and the TAP helpers (ok, bad, tally, tail_log, bl,
# finish). Expects `here`.
: "${top_srcdir:=$(cd "$here/../.." && pwd)}"
ADDON=$top_srcdir/etc/blender/litblit_blender.py
skip() { echo "SKIP: $*"; exit 77; }
command -v python3 >/dev/null 2>&1 || skip "python3 is missing"
[ -f "$ADDON" ] || { echo "not ok - no add-on at $ADDON"; exit 1; }
SLOW=${LB_TEST_SLOW:-1}
case "$SLOW" in '' | *[!0-9]*) SLOW=1 ;; esac
command -v blender >/dev/null 2>&1 ||
	skip "blender is not installed (Debian package blender: apt-get install blender, or scripts/run check, which installs every test's tools)"

# The test's own folder $T (physical path) and Blender's user folders and
# temp files inside it, removed on exit, with the daemon $dpid (when a
# test starts one) stopped first; no __pycache__ in the source tree.
dpid=
# shellcheck disable=SC2317  # run by the trap
blender_cleanup() {
	if [ -n "$dpid" ]; then
		kill "$dpid" 2>/dev/null
		i=0
		while kill -0 "$dpid" 2>/dev/null && [ $i -lt 50 ]; do sleep 0.1; i=$((i + 1)); done
		kill -9 "$dpid" 2>/dev/null
		wait "$dpid" 2>/dev/null
	fi
	rm -rf "$T"
}
blender_sandbox() {
	T=$(mktemp -d) || exit 99
	T=$(cd "$T" && pwd -P)
	trap blender_cleanup EXIT
	trap 'exit 130' INT TERM HUP
	mkdir -p "$T/user/config" "$T/user/scripts" "$T/tmp"
	BLENDER_USER_CONFIG=$T/user/config BLENDER_USER_SCRIPTS=$T/user/scripts
	TMPDIR=$T/tmp PYTHONDONTWRITEBYTECODE=1
	export BLENDER_USER_CONFIG BLENDER_USER_SCRIPTS TMPDIR PYTHONDONTWRITEBYTECODE
}

# blender_start: the start of every Blender test that runs litblit:
# $LITBLIT the built litblit (else skip), $LITBLITD beside it unless set,
# the sandbox, and a comment line with both versions.
blender_start() {
	[ -n "${LITBLIT:-}" ] && [ -x "$LITBLIT" ] ||
		skip "LITBLIT is not set to the built litblit (run through make check)"
	: "${LITBLITD:=$(dirname "$LITBLIT")/litblitd}"
	blender_sandbox
	echo "# $(blender --version 2>/dev/null | head -1), litblit $("$LITBLIT" --version 2>&1 | head -1)"
}

# TAP: ok/bad count and print a check, tally counts a helper's output
# (its ok / not ok lines and # comments), tail_log shows a log's end as
# comments, bl runs blender headless into a log (TMO: a hang detector for
# one run, not a deadline), finish prints the counts and exits.
TMO=$((300 * SLOW))
passed=0; failed=0
ok() { passed=$((passed + 1)); echo "ok - $*"; }
bad() { failed=$((failed + 1)); echo "not ok - $*"; }
tail_log() { tail -n "${2:-15}" "$1" | sed 's/^/#   /'; }
tally() {
	grep -E '^(ok|not ok) - |^# ' "$1"
	p=$(grep -c '^ok - ' "$1"); f=$(grep -c '^not ok - ' "$1")
	passed=$((passed + p)); failed=$((failed + f))
	return 0
}
bl() {
	log=$1; shift
	timeout -k 10 "$TMO" blender -b -t 1 --factory-startup "$@" >"$log" 2>&1
}
finish() {
	echo "# $passed passed, $failed failed"
	[ "$failed" -eq 0 ]
	exit $?
}

# litblitd_start [CONF_LINE...]: a litblitd ($LITBLITD) on a free loopback
# port with its state in $T/state, 2 workers and the given config lines,
# its log $T/litblitd.log; sets PORT, URL and dpid (blender_cleanup stops
# it). 0 once /healthz answers; 1 (the check failed, the log shown) when
# it exits or does not answer in 10 s x SLOW.
litblitd_start() {
	PORT=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
	URL=http://127.0.0.1:$PORT
	{
		echo "listen = 127.0.0.1:$PORT"
		echo "state_dir = $T/state"
		echo "workers = 2"
		for line in "$@"; do echo "$line"; done
	} >"$T/litblitd.conf"
	"$LITBLITD" -c "$T/litblitd.conf" </dev/null >"$T/litblitd.log" 2>&1 &
	dpid=$!
	i=0
	until curl -fsS "$URL/healthz" >/dev/null 2>&1; do
		i=$((i + 1))
		if ! kill -0 "$dpid" 2>/dev/null || [ $i -ge $((50 * SLOW)) ]; then
			bad "litblitd on $URL did not answer /healthz"; tail_log "$T/litblitd.log"
			return 1
		fi
		sleep 0.2
	done
}
