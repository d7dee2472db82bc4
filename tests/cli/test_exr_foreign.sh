#!/bin/sh
# EXR normal maps written by OpenImageIO (Debian's python3-openimageio),
# not by litblit: RGB, RGBA, named layers (N.X, N.Y, N.Z, A), half, float,
# mixed and an integer ID or alpha channel, scanline and tiled, a MIP map,
# line orders, a data window, two parts, every compression OpenImageIO
# offers; each rendered by
# `litblit render` and compared with the 16-bit PNG of the same normals
# (tests/cli/exr_foreign.py says how). Run by `make check` with $LITBLIT
# set; exits 77 (skip) when a prerequisite is missing.

if [ -z "$LITBLIT" ] || [ ! -x "$LITBLIT" ]; then
	echo "skip: \$LITBLIT is not set to the litblit binary"
	exit 77
fi
src=${top_srcdir:-$(cd "$(dirname "$0")/../.." && pwd)}
# Debian's python3 (with python3-openimageio), not another on PATH
PY=/usr/bin/python3
[ -x "$PY" ] || PY=python3
if ! "$PY" -c 'import OpenImageIO, numpy' >/dev/null 2>&1; then
	echo "skip: $PY lacks OpenImageIO or numpy: install the Debian packages python3-openimageio python3-numpy (scripts/run check installs them)"
	exit 77
fi

T=$(mktemp -d "${TMPDIR:-/tmp}/litblit-exr.XXXXXX") || exit 1
trap 'rm -rf "$T"' EXIT
"$PY" "$src/tests/cli/exr_foreign.py" oiio "$T"
