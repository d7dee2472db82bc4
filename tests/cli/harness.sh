# The CLI tests' TAP harness, sourced by tests/cli/test_*.sh after they
# have made and entered their temporary folder $T: pass/fail/check count
# and print the checks, run runs $LITBLIT with its output in $T/out and
# $T/err and its status in rc, expect checks a status and a message.

n=0
failed=0

pass() {
	n=$((n + 1))
	echo "ok $n - $1"
}

fail() {
	n=$((n + 1))
	failed=$((failed + 1))
	echo "not ok $n - $1"
	# show what the command said
	for f in "$T/out" "$T/err"; do
		[ -s "$f" ] && sed -n '1,15s/^/#   /p' "$f"
	done
	return 0
}

# check DESCRIPTION COMMAND...: pass when COMMAND succeeds.
check() {
	d=$1
	shift
	if "$@"; then pass "$d"; else fail "$d"; fi
}

# run ARGS...: run litblit, stdout to $T/out, stderr to $T/err, status in rc.
run() {
	"$LITBLIT" "$@" >"$T/out" 2>"$T/err"
	rc=$?
}

# expect STATUS MESSAGE DESCRIPTION ARGS...: litblit exits with STATUS and
# says MESSAGE (a fixed string) on stderr.
expect() {
	want=$1 msg=$2 d=$3
	shift 3
	run "$@"
	if [ "$rc" = "$want" ] && grep -qF -- "$msg" "$T/err"; then
		pass "$d (exit $want, \"$msg\")"
	else
		echo "#   exit $rc, wanted $want and \"$msg\" on stderr"
		fail "$d"
	fi
}
