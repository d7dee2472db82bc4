# Sourced by test_exr_foreign.sh and test_exr_blender.sh: what both need
# ($LITBLIT; Debian's python3 with python3-openimageio and python3-numpy,
# not another python3 on PATH), each missing one a skip (exit 77) naming
# it; then $src (the source tree), $PY and a temporary folder $T, removed
# at exit.

if [ -z "$LITBLIT" ] || [ ! -x "$LITBLIT" ]; then
	echo "skip: \$LITBLIT is not set to the litblit binary"
	exit 77
fi
src=${top_srcdir:-$(cd "$(dirname "$0")/../.." && pwd)}
PY=/usr/bin/python3
[ -x "$PY" ] || PY=python3
if ! "$PY" -c 'import OpenImageIO, numpy' >/dev/null 2>&1; then
	echo "skip: $PY lacks OpenImageIO or numpy: install the Debian packages python3-openimageio python3-numpy (scripts/run check installs them)"
	exit 77
fi
T=$(mktemp -d "${TMPDIR:-/tmp}/litblit-exr.XXXXXX") || exit 1
trap 'rm -rf "$T"' EXIT
