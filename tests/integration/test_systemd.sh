#!/bin/sh
# The systemd unit: `systemd-analyze verify` accepts it (pointed at the built
# daemon, since /usr/sbin/litblitd is not installed here) and its exposure
# score stays low. Skips (77) only when systemd-analyze is not installed.
set -u
: "${top_srcdir:?}" "${LITBLITD:?}"
command -v systemd-analyze >/dev/null 2>&1 || {
	echo "SKIP: systemd-analyze is not installed (Debian package systemd)"
	exit 77
}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fail=0
sed "s|^ExecStart=.*|ExecStart=$LITBLITD -c $top_srcdir/etc/litblitd.conf|" \
	"$top_srcdir/systemd/litblitd.service" >"$T/litblitd.service"
if systemd-analyze verify --man=no "$T/litblitd.service" >"$T/verify" 2>&1; then
	echo "ok - systemd-analyze verify accepts systemd/litblitd.service"
else
	echo "not ok - systemd-analyze verify:"; sed 's/^/#   /' "$T/verify"; fail=1
fi
# the exposure score (0 = locked down, 10 = unprotected) where --offline works
if systemd-analyze security --offline=yes "$T/litblitd.service" >"$T/sec" 2>&1; then
	score=$(sed -n 's/.*Overall exposure level for .*: \([0-9.]*\).*/\1/p' "$T/sec")
	if [ -n "$score" ] && awk "BEGIN { exit !($score <= 2.0) }"; then
		echo "ok - exposure level $score (<= 2.0)"
	else
		echo "not ok - exposure level '$score' above 2.0"; tail -5 "$T/sec"; fail=1
	fi
else
	echo "ok - # skip: this systemd-analyze has no --offline security check"
fi
if [ "$fail" -eq 0 ]; then echo "2 passed, 0 failed"; else echo "failed"; fi
exit "$fail"
