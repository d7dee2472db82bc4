#!/bin/sh
# The integration suite (test_api.py) with every daemon it starts running
# under valgrind's memcheck: each must end with no memory error and no
# definite or indirect leak. Timeouts of the suite are scaled by
# LB_TEST_SLOW (default 20 here); the daemons killed with SIGKILL on
# purpose write no leak summary, the others all do.
command -v valgrind >/dev/null 2>&1 || {
	echo "SKIP: valgrind is not installed"
	exit 77
}
: "${top_srcdir:?}" "${LITBLITD:?}" "${LITBLIT:?}"
out=$(mktemp -d "${TMPDIR:-/tmp}/litblit-vg.XXXXXX")
trap 'rm -rf "$out"' EXIT INT TERM

# litblitd in the build tree is libtool's wrapper script around
# .libs/litblitd (it links liblitblit.so): libtool --mode=execute runs
# valgrind on the program itself, with the library's path set
libtool=$(dirname "$LITBLITD")/libtool
[ -x "$libtool" ] || { echo "not ok - no $libtool beside $LITBLITD"; exit 1; }
LITBLITD_WRAPPER="$libtool --mode=execute valgrind -q --leak-check=full --show-leak-kinds=definite,indirect --errors-for-leak-kinds=definite,indirect --error-exitcode=99 --log-file=$out/vg.%p"
LB_TEST_SLOW=${LB_TEST_SLOW:-20}
export LITBLITD_WRAPPER LB_TEST_SLOW
python3 "$top_srcdir/tests/integration/test_api.py"
rc=$?

n=0 bad=0
for f in "$out"/vg.*; do
	[ -f "$f" ] || continue
	n=$((n + 1))
	if [ -s "$f" ]; then
		bad=$((bad + 1))
		echo "not ok - valgrind report of daemon pid ${f##*.}:"
		sed 's/^/#   /' "$f"
	fi
done
if [ "$n" -eq 0 ]; then
	echo "not ok - no daemon ran under valgrind"
	exit 1
fi
[ "$bad" -eq 0 ] && echo "ok - valgrind: $n daemon runs, no memory error, no leak"
echo "valgrind: $n daemon runs, $bad with reports; suite exit $rc"
[ "$rc" -eq 0 ] && [ "$bad" -eq 0 ]
