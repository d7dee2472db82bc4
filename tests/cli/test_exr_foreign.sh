#!/bin/sh
# EXR normal maps written by OpenImageIO (Debian's python3-openimageio),
# not by litblit: RGB, RGBA, named layers (N.X, N.Y, N.Z, A), half, float,
# mixed and an integer ID or alpha channel, scanline and tiled, a MIP map,
# line orders, a data window, two parts, every compression OpenImageIO
# offers; each rendered by
# `litblit render` and compared with the 16-bit PNG of the same normals
# (tests/cli/exr_foreign.py says how). Run by `make check` with $LITBLIT
# set; exits 77 (skip) when a prerequisite is missing.

. "$(dirname "$0")/exr_env.sh"
"$PY" "$src/tests/cli/exr_foreign.py" oiio "$T"
