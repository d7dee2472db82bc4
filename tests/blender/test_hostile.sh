#!/bin/sh
# The Blender add-on (etc/blender/litblit_blender.py) as a careful client of
# a hostile server (issue 23, finding 8), in real Blender: Debian's blender
# (3.4), a 2-frame 16x16 sphere scene (tests/blender/scene.py), Cycles on
# the CPU, 1 sample. tests/blender/hostile.py starts a hostile "litblitd"
# and a second server on other loopback ports, runs the add-on headless
# against it once per scenario (layer names ../../escaped and absolute,
# 302 redirects to the other port, endless bodies, an endless event
# stream, a total of 1000000 frames, a frame number outside the job, a
# frame that is not a PNG or not the job's size; and a --job with an
# unknown layer) and checks: exit 1 with an error naming the problem, no
# file outside the output folder, no Authorization at the other port, the
# bytes read and Blender's peak RSS bounded; and that a well-behaved
# server still gets the frames. See the comment at the top of hostile.py.
#
# Needs python3 and blender (skips, 77, naming it when it is
# missing: scripts/run check installs it). Blender's user
# config goes to a temporary folder; the servers stop with the test.
# Arguments: scenario names to run only those (and the good one).
set -u
here=$(cd "$(dirname "$0")" && pwd)
. "$here/blender_env.sh"
command -v timeout >/dev/null 2>&1 || skip "timeout (coreutils) is missing"

blender_sandbox
mkdir -p "$T/work"
echo "# $(blender --version 2>/dev/null | head -1)"
if ! timeout -k 10 $((300 * SLOW)) blender -b -t 1 --factory-startup --python "$here/scene.py" -- \
	--kind sphere --camera ortho --size 16 --frames 2 --samples 1 --out "$T/s.blend" \
	>"$T/scene.log" 2>&1 || [ ! -f "$T/s.blend" ]; then
	echo "not ok - scene.py: the 2-frame 16x16 scene"
	tail -n 15 "$T/scene.log" | sed 's/^/#   /'
	exit 1
fi
python3 "$here/hostile.py" "$ADDON" "$T/s.blend" "$T/work" "$@"
