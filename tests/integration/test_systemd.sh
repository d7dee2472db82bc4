#!/bin/sh
# The systemd unit: `systemd-analyze verify` accepts it (pointed at the built
# daemon, since /usr/sbin/litblitd is not installed here) and its exposure
# score stays low. Skips (77, with its reason) when systemd-analyze is not
# installed, or when it has no --offline security check (then after the
# verify, which must still pass: a failure is a failure, never a skip).
set -u
: "${top_srcdir:?}" "${LITBLITD:?}"
command -v systemd-analyze >/dev/null 2>&1 || {
	echo "SKIP: systemd-analyze is not installed (Debian package systemd)"
	exit 77
}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fail=0 passed=0 skip=
sed "s|^ExecStart=.*|ExecStart=$LITBLITD -c $top_srcdir/etc/litblitd.conf|" \
	"$top_srcdir/systemd/litblitd.service" >"$T/litblitd.service"
if systemd-analyze verify --man=no "$T/litblitd.service" >"$T/verify" 2>&1; then
	echo "ok - systemd-analyze verify accepts systemd/litblitd.service"
	passed=$((passed + 1))
else
	echo "not ok - systemd-analyze verify:"; sed 's/^/#   /' "$T/verify"; fail=1
fi
# the exposure score (0 = locked down, 10 = unprotected), where this
# systemd-analyze has --offline (systemd 250 and later); a run that fails
# is a failure
if ! systemd-analyze --help 2>&1 | grep -q -- '--offline'; then
	skip="this systemd-analyze ($(systemd-analyze --version | sed -n 1p)) has no --offline security check: the exposure score was not measured"
	echo "ok - # skip: $skip"
elif systemd-analyze security --offline=yes "$T/litblitd.service" >"$T/sec" 2>&1; then
	score=$(sed -n 's/.*Overall exposure level for .*: \([0-9.]*\).*/\1/p' "$T/sec")
	if [ -n "$score" ] && awk "BEGIN { exit !($score <= 2.0) }"; then
		echo "ok - exposure level $score (<= 2.0)"
		passed=$((passed + 1))
	else
		echo "not ok - exposure level '$score' above 2.0"; tail -5 "$T/sec"; fail=1
	fi
else
	echo "not ok - systemd-analyze security --offline=yes failed:"
	sed 's/^/#   /' "$T/sec"; fail=1
fi
if [ "$fail" -ne 0 ]; then
	echo "$passed passed, $fail failed"
	exit 1
fi
if [ -n "$skip" ]; then
	echo "$passed passed, 0 failed, 1 skipped"
	echo "SKIP: $skip"
	exit 77
fi
echo "$passed passed, 0 failed"
exit 0
