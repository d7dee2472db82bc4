#!/bin/sh
# End-to-end test of the browser form: the real litblitd on a loopback port
# serving $top_srcdir/www, and form.test.mjs then gizmo.test.mjs (the
# Lighting card's light gizmo) driving Debian's chromium with
# the playwright-core pinned in package.json / package-lock.json.
# The OpenEXR inputs are made with tests/exrgen ($EXRGEN, else beside
# $LITBLIT in tests/).
# Installs nothing: skips (77), naming what to install, when node and npm,
# chromium or the pinned playwright-core (npm ci in tests/browser) is
# missing; scripts/run check installs them all. Screenshots and downloads
# go to ./tests/browser/out/ under the build dir.
set -u
here=$(cd "$(dirname "$0")" && pwd)
: "${top_srcdir:=$(cd "$here/../.." && pwd)}"
skip() { echo "SKIP: $*"; exit 77; }
if [ -z "${LITBLITD:-}" ] || [ ! -x "$LITBLITD" ]; then
	skip "LITBLITD is not set to the built daemon (run through make check)"
fi
: "${LITBLIT:=$(dirname "$LITBLITD")/litblit}"
[ -x "$LITBLIT" ] || skip "no litblit CLI beside $LITBLITD (set LITBLIT)"

# Node and npm: whatever is on PATH
command -v node >/dev/null 2>&1 && command -v npm >/dev/null 2>&1 ||
	skip "node and npm are not installed (Debian packages nodejs npm, or scripts/run check, which installs every test's tools)"
node -e 'process.exit(+process.versions.node.split(".")[0] >= 18 ? 0 : 1)' ||
	skip "node $(node --version) is older than 18 (playwright-core needs 18 or later)"
[ -x /usr/bin/chromium ] ||
	skip "/usr/bin/chromium is not installed (Debian package chromium, or scripts/run check)"

out=$PWD/tests/browser/out
rm -rf "$out"
mkdir -p "$out" || { echo "cannot create $out"; exit 99; }
T=$(mktemp -d) || exit 99
pid=
dpid=
stop() {
	[ -n "$1" ] || return 0
	kill "$1" 2>/dev/null
	i=0
	while kill -0 "$1" 2>/dev/null && [ "$i" -lt 50 ]; do sleep 0.1; i=$((i + 1)); done
	kill -9 "$1" 2>/dev/null
	wait "$1" 2>/dev/null
}
# shellcheck disable=SC2317  # run by the trap
cleanup() {
	stop "$pid"
	stop "$dpid"
	[ -f "$T/litblitd.log" ] && cp "$T/litblitd.log" "$out/litblitd-stderr.txt"
	[ -f "$T/demo.log" ] && cp "$T/demo.log" "$out/litblitd-demo-stderr.txt"
	rm -rf "$T"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# playwright-core, exactly as pinned, in the source dir's node_modules
npmdir=$here
want=$(node -p 'require(process.argv[1]).packages["node_modules/playwright-core"].version' \
	"$npmdir/package-lock.json")
have=$(node -p 'require(process.argv[1]).version' \
	"$npmdir/node_modules/playwright-core/package.json" 2>/dev/null || true)
[ "$have" = "$want" ] ||
	skip "playwright-core $want is not in $npmdir/node_modules${have:+ (it has $have)} (PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci there, or scripts/run check)"
echo "# node $(node --version), playwright-core $want, $(/usr/bin/chromium --version 2>/dev/null)"

"$LITBLIT" sample -o "$T/in" --size 192 >/dev/null || { echo "litblit sample failed"; exit 99; }

# OpenEXR normal passes of the same map (tests/exrgen, a check program of
# this build): a DirectX-style one (y down, half floats), and one in world
# space seen by camera.json (a camera-to-world matrix: turned 150 degrees
# about y and tilted 20 degrees, so that without it most normals face away)
: "${EXRGEN:=$(dirname "$LITBLIT")/tests/exrgen}"
export EXRGEN # form.test.mjs makes an EXR exemplar normal map with it
if [ ! -x "$EXRGEN" ]; then
	echo "not ok - no exrgen at $EXRGEN (make tests/exrgen, or set EXRGEN)"
	exit 99
fi
cat >"$T/in/camera.json" <<'EOF'
[[-0.866025, 0.17101, 0.469846, 4.0],
 [0.0, 0.939693, -0.34202, 1.5],
 [-0.5, -0.296198, -0.813798, -7.0],
 [0.0, 0.0, 0.0, 1.0]]
EOF
if ! "$EXRGEN" "$T/in/normals.png" "$T/in/normals-dx.exr" --flip-y --half >/dev/null ||
   ! "$EXRGEN" "$T/in/normals.png" "$T/in/normals-world.exr" --camera "$T/in/camera.json" >/dev/null; then
	echo "exrgen failed"
	exit 99
fi

# a port that was free a moment ago; litblitd says so if it is taken since
port=$(node -e 'const s=require("net").createServer();s.listen(0,"127.0.0.1",()=>{console.log(s.address().port);s.close()})')
url=http://127.0.0.1:$port
"$LITBLITD" --listen "127.0.0.1:$port" --state-dir "$T/state" --www "$top_srcdir/www" \
	--workers 2 </dev/null >"$T/litblitd.log" 2>&1 &
pid=$!
i=0
until node -e 'fetch(process.argv[1]).then(r=>process.exit(r.ok?0:1),()=>process.exit(1))' "$url/healthz"; do
	i=$((i + 1))
	if ! kill -0 "$pid" 2>/dev/null || [ "$i" -ge 50 ]; then
		echo "not ok - litblitd on $url did not answer /healthz"
		sed 's/^/#   /' "$T/litblitd.log" | tail -20
		exit 1
	fi
	sleep 0.2
done
echo "# litblitd on $url, www $top_srcdir/www, output in $out"

# a second daemon as the README's first command starts it: --demo, which
# prints the demo job's link on its standard output
dport=$(node -e 'const s=require("net").createServer();s.listen(0,"127.0.0.1",()=>{console.log(s.address().port);s.close()})')
"$LITBLITD" --listen "127.0.0.1:$dport" --state-dir "$T/demo-state" --www "$top_srcdir/www" \
	--workers 2 --demo </dev/null >"$T/demo.out" 2>"$T/demo.log" &
dpid=$!
i=0
until grep -q '^litblitd: the demo job: open http' "$T/demo.out" 2>/dev/null; do
	i=$((i + 1))
	if ! kill -0 "$dpid" 2>/dev/null || [ "$i" -ge 100 ]; then
		echo "not ok - litblitd --demo printed no demo link on its standard output"
		sed 's/^/#   /' "$T/demo.out" "$T/demo.log" | tail -20
		exit 1
	fi
	sleep 0.1
done
demo_link=$(sed -n 's/^litblitd: the demo job: open //p' "$T/demo.out" | head -1)
echo "ok - litblitd --demo printed the demo job's link: $demo_link"

# each test file with its own arguments; artist.test.mjs also gets the
# demo link; a file that hangs is cut off after its limit
failed=0
for t in form gizmo artist; do
	echo "# $t.test.mjs"
	case $t in
	artist) set -- "$url" "$demo_link" "$out" "$T/in"; limit=210 ;;
	*) set -- "$url" "$out" "$T/in"; limit=250 ;;
	esac
	status=0
	if command -v timeout >/dev/null 2>&1; then
		timeout -k 5 "$limit" node "$npmdir/$t.test.mjs" "$@" || status=$?
	else
		node "$npmdir/$t.test.mjs" "$@" || status=$?
	fi
	if [ "$status" -ne 0 ]; then
		[ "$status" -eq 124 ] && echo "not ok - $t.test.mjs did not end within $limit s (a hang)"
		failed=1
	fi
done
if [ "$failed" -ne 0 ]; then
	echo "# the daemon's log, last lines:"
	sed 's/^/#   /' "$T/litblitd.log" | tail -20
	exit 1
fi
exit 0
