#!/bin/sh
# EXR normal passes written by Blender itself (Debian's blender, 3.4, run
# headless: tests/cli/exr_blender_scene.py renders a sphere and a torus
# with Cycles on the CPU): the render as single-layer OpenEXR (RGBA, half
# and float) and multilayer OpenEXR, in several compressions, and the
# compositor's File Output node (single-layer RGB, multilayer); each
# rendered by `litblit render` and compared with the 16-bit PNG of the same
# normals (tests/cli/exr_foreign.py). Run by `make check` with $LITBLIT
# set; exits 77 (skip) when a prerequisite is missing.

. "$(dirname "$0")/exr_env.sh"
BLENDER=${BLENDER:-blender}
if ! command -v "$BLENDER" >/dev/null 2>&1; then
	echo "skip: $BLENDER is missing: install the Debian package blender (scripts/run check installs it)"
	exit 77
fi
export BLENDER
"$PY" "$src/tests/cli/exr_foreign.py" blender "$T"
