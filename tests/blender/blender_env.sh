# Sourced by the Blender tests: the add-on's path, skip(), the hang
# detectors' factor SLOW, and Debian's blender, installed when missing
# (root with apt-get) or the test skipped (77). Expects `here`.
: "${top_srcdir:=$(cd "$here/../.." && pwd)}"
ADDON=$top_srcdir/etc/blender/litblit_blender.py
skip() { echo "SKIP: $*"; exit 77; }
command -v python3 >/dev/null 2>&1 || skip "python3 is missing"
[ -f "$ADDON" ] || { echo "not ok - no add-on at $ADDON"; exit 1; }
SLOW=${LB_TEST_SLOW:-1}
case "$SLOW" in '' | *[!0-9]*) SLOW=1 ;; esac
if ! command -v blender >/dev/null 2>&1; then
	[ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1 ||
		skip "blender is not installed and this is not root with apt-get (apt-get install blender)"
	echo "# installing blender (apt-get)"
	export DEBIAN_FRONTEND=noninteractive
	apt-get install -y -qq -o DPkg::Lock::Timeout=600 blender >/dev/null 2>&1 ||
		{ apt-get update -qq -o DPkg::Lock::Timeout=600 >/dev/null 2>&1 &&
		  apt-get install -y -qq -o DPkg::Lock::Timeout=600 blender >/dev/null 2>&1; }
	command -v blender >/dev/null 2>&1 ||
		skip "blender is missing and could not be installed (Debian package blender)"
fi
