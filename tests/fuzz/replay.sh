#!/bin/sh
# make check's replay of the fuzz corpora: every fuzz_X target runs once on
# every file of tests/fuzz/corpus/X/ (seeds, the inputs libFuzzer kept, and
# every crash or timeout it ever found). A target that aborts or crashes on
# one of them fails the test. Works with both builds: replay.c's main
# (gcc, the default) and libFuzzer's (--enable-fuzzing), which both run
# the files given on the command line one after the other.
srcdir=${top_srcdir:-$(cd "$(dirname "$0")/../.." && pwd)}
bindir=${FUZZ_BINDIR:-tests/fuzz}
targets="png exr job http multipart"
n=0
fail=0

for what in $targets; do
	n=$((n + 1))
	prog=$bindir/fuzz_$what
	dir=$srcdir/tests/fuzz/corpus/$what
	out=$bindir/fuzz_$what.replay.out
	if [ ! -x "$prog" ]; then
		echo "not ok $n - fuzz_$what: $prog is not built"
		fail=1
		continue
	fi
	# the corpus files as arguments (names have no blanks: seed-* and
	# libFuzzer's hashes)
	set --
	for f in "$dir"/*; do
		[ -f "$f" ] && set -- "$@" "$f"
	done
	count=$#
	if [ "$count" -eq 0 ]; then
		echo "not ok $n - fuzz_$what: no corpus in $dir"
		fail=1
		continue
	fi
	# stdin closed: libFuzzer's main must not wait for input
	"$prog" "$@" > "$out" 2>&1 < /dev/null
	rc=$?
	# replay.c prints "ok FILE", libFuzzer "Executed FILE in N ms"
	ran=$(grep -c -E '^(ok |Executed )' "$out")
	if [ "$rc" -eq 0 ] && [ "$ran" -eq "$count" ]; then
		echo "ok $n - fuzz_$what: $ran corpus inputs replayed"
	else
		echo "not ok $n - fuzz_$what: exit $rc, $ran of $count inputs replayed; the end of $out:"
		tail -n 40 "$out" | sed 's/^/#   /'
		fail=1
	fi
done
echo "1..$n"
exit $fail
