#!/bin/sh
# The Blender add-on (etc/blender/litblit_blender.py) in real Blender:
# Debian's blender (3.4), Cycles on the CPU, 1-2 samples, denoising off,
# 72-96 px images, scenes built procedurally by tests/blender/scene.py (no
# input files from anywhere else).
#
#   1. world -> view: the add-on's EXRs (Normal, Position passes) and job
#      (guide.space world, one camera matrix per frame) give litblit's
#      guidance layer (16 bit, lighting 0) equal to Blender's own
#      camera-space normals (an AOV from the Vector Transform node, World
#      -> Camera) within 1e-3, for an orthographic and a perspective camera
#      (there in litblit's per-pixel view basis; guide.fov also reprojects
#      the Position pass onto its pixels);
#   2. a sphere seen by an orthographic camera from six oblique directions
#      gives the same frame every time;
#   3. the headless add-on against a real litblitd on loopback (bearer
#      token): frames arrive in DIR numbered by Blender frame and are
#      byte-identical to `litblit render` of the same EXRs and job; wrong
#      token, unreachable server, refused and failing jobs exit non-zero
#      with a message; settings restored;
#   4. the same in local mode (runs $LITBLIT), and the add-on installed
#      through Preferences > Add-ons > Install with its Render operator;
#   5. chunks of a 5-frame shot (an orbiting camera, 64 px, 1 sample):
#      --frames 2-3, 4-5 and 1-1, local and against litblitd, with the
#      default light sweep and with keyframes, give frames byte-identical
#      to those of the whole shot; a chunk outside the scene's range is
#      refused; --job-only writes the rendering run's job (perspective:
#      cameras and fov) without rendering; the farm recipe
#      (etc/blender/litblit_chunks.sh: the shot's job, the passes in
#      chunks, litblit in chunks) run stage by stage gives the whole shot's
#      job and frames, byte for byte, and its stages out of order or
#      outside the shot fail with the reason.
#
# Needs $LITBLIT (and $LITBLITD, else the litblitd beside it), python3, and
# a litblit that reads EXR normals with the guide object. Installs nothing:
# skips (77), naming it, when blender is missing (scripts/run check
# installs it). Blender's user config and scripts go to a temporary
# folder; the daemon it starts on a free loopback port is stopped on exit.
set -u
here=$(cd "$(dirname "$0")" && pwd)
. "$here/blender_env.sh"
blender_start
"$LITBLIT" render --help 2>&1 | grep -q -e '--space' ||
	skip "$LITBLIT has no guide object (--space): it cannot read the add-on's world-space EXRs"

# (tally, bl and the others: blender_env.sh; bl renders on one thread,
# since make check runs other tests beside this one)
# addon LOG SCENE ARGS...: the headless add-on; its status is returned
addon() {
	log=$1; sc=$2; shift 2
	bl "$log" "$sc" --python "$ADDON" -- "$@"
}
check() { python3 "$here/check.py" "$@"; }
# same_files REF OUT FIRST N NAME...: REF/NAME_000i.png == OUT/NAME_(FIRST+i)
same_files() {
	ref=$1; out=$2; first=$3; cnt=$4; shift 4
	s=0; all=0
	for name in "$@"; do
		i=0
		while [ $i -lt "$cnt" ]; do
			a=$(printf '%s/%s_%04d.png' "$ref" "$name" $i)
			b=$(printf '%s/%s_%04d.png' "$out" "$name" $((first + i)))
			all=$((all + 1))
			cmp -s "$a" "$b" && s=$((s + 1))
			i=$((i + 1))
		done
	done
	[ "$s" -eq "$all" ]
}

"$LITBLIT" sample -o "$T/in" --size 96 >/dev/null || { echo "not ok - litblit sample"; exit 1; }
EX=$T/in/exemplar.png

# the scenes
scene() {	# NAME ARGS...
	n=$1; shift
	if bl "$T/scene-$n.log" --python "$here/scene.py" -- --out "$T/$n.blend" "$@" &&
	   [ -f "$T/$n.blend" ]; then
		ok "$(grep '^scene.py: ' "$T/scene-$n.log" | sed 's/^scene.py: //')"
	else
		bad "scene.py $n $*"; tail_log "$T/scene-$n.log"
	fi
}
scene sphere --kind sphere --camera ortho --size 96 --frames 6
scene figure --kind figure --camera ortho --size 96 --frames 4
scene persp --kind figure --camera persp --size 72 --height 96 --frames 3 --start 11

# --- 1. world -> view against Blender's camera-space normals
echo "# 1. world -> view conversion against Blender's Vector Transform"
for s in figure persp; do
	if addon "$T/t1-$s.log" "$T/$s.blend" --exemplar "$EX" --out "$T/t1-$s/out" \
		--litblit "$LITBLIT" --cache "$T/t1-$s/cache" --samples 2 --surface world; then
		ok "$s: the headless add-on rendered $(ls "$T/t1-$s/cache"/*.exr | wc -l) EXRs and ran litblit"
	else
		bad "$s: the add-on failed"; tail_log "$T/t1-$s.log"; continue
	fi
	check exr "$T/t1-$s/cache" >"$T/t1-$s.exr.txt" 2>&1; tally "$T/t1-$s.exr.txt"
	if "$LITBLIT" render "$T/t1-$s/cache/job.json" -o "$T/t1-$s/guidance" --layers guidance \
		--bit-depth 16 --theta 0 --phi 0 --progress none 2>"$T/t1-$s.err"; then
		check guidance "$T/t1-$s/cache" "$T/t1-$s/guidance" 1e-3 >"$T/t1-$s.g.txt" 2>&1
		tally "$T/t1-$s.g.txt"
	else
		bad "$s: litblit render --layers guidance failed"; tail_log "$T/t1-$s.err"
	fi
done
if [ -f "$T/t1-persp/cache/job.json" ]; then
	check fov "$T/t1-persp/cache" >"$T/t1-fov.txt" 2>&1; tally "$T/t1-fov.txt"
fi

# --- 2. a sphere from six oblique orthographic views
echo "# 2. a sphere seen from six oblique directions"
cat >"$T/t2.json" <<'JSON'
{"mode": "litsphere", "lighting": {"theta": [20, 20], "phi": [30, 30]},
 "layers": ["final", "guidance"]}
JSON
if addon "$T/t2.log" "$T/sphere.blend" --exemplar "$EX" --out "$T/t2/out" \
	--litblit "$LITBLIT" --cache "$T/t2/cache" --samples 2 --job "$T/t2.json" --surface screen; then
	ok "sphere: the add-on rendered frames 1-6 (litsphere, light at theta 20, phi 30)"
	{ check same "$T/t2/out" frame 1 0.999; check same "$T/t2/out" guidance 1 0.999; } \
		>"$T/t2.txt" 2>&1
	tally "$T/t2.txt"
	# the paper's mode on the same EXRs, and the guidance at 16 bits
	if "$LITBLIT" render "$T/t2/cache/job.json" --mode multilayer --layers final \
		-o "$T/t2/ml" --progress none 2>"$T/t2.err"; then
		check same "$T/t2/ml" frame 1 0.999 >"$T/t2m.txt" 2>&1; tally "$T/t2m.txt"
	else
		bad "sphere: litblit render --mode multilayer failed"; tail_log "$T/t2.err"
	fi
	if "$LITBLIT" render "$T/t2/cache/job.json" --layers guidance --bit-depth 16 --theta 0 \
		--phi 0 -o "$T/t2/g16" --progress none 2>"$T/t2.err"; then
		check same "$T/t2/g16" guidance 2e-4 0 >"$T/t2g.txt" 2>&1; tally "$T/t2g.txt"
	else
		bad "sphere: litblit render --layers guidance failed"; tail_log "$T/t2.err"
	fi
else
	bad "sphere: the add-on failed"; tail_log "$T/t2.log"
fi

# does this litblit warn about conventions (guide.z away on these EXRs)?
WARN=
if [ -f "$T/t1-figure/cache/job.json" ] &&
   "$LITBLIT" render "$T/t1-figure/cache/job.json" --normal-z away -o "$T/warn" \
	--progress none 2>"$T/warn.err" && grep -q 'warning:.*guide\.' "$T/warn.err"; then
	WARN=$(grep 'warning:.*guide\.' "$T/warn.err" | head -1)
else
	echo "# litblit printed no convention warning for guide.z away: the add-on's relay of warnings is not tested"
fi

# --- 3. against a real litblitd on loopback
echo "# 3. the headless add-on against litblitd"
freeport() {
	python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'
}
if [ ! -x "$LITBLITD" ]; then
	bad "no litblitd at $LITBLITD (set LITBLITD)"
else
	TOKEN=blender-test-token-$$
	echo "$TOKEN" >"$T/tokens"; chmod 600 "$T/tokens"
	litblitd_start "tokens_file = $T/tokens"
	echo "# litblitd on $URL (pid $dpid, bearer token)"
	cat >"$T/t3.json" <<'JSON'
{"mode": "multilayer", "params": {"k": 16, "alpha": 1.0},
 "lighting": {"theta": [0, 10], "phi": [-20, 20]}, "layers": ["final", "clusters"]}
JSON
	if addon "$T/t3.log" "$T/persp.blend" --exemplar "$EX" --out "$T/t3/out" \
		--server "$URL" --token "$TOKEN" --cache "$T/t3/cache" --samples 2 --job "$T/t3.json"; then
		ok "server: the add-on exited 0 ($(grep -c 'frames stylised' "$T/t3.log") progress lines)"
		have=$(cd "$T/t3/out" && ls | tr '\n' ' ')
		want="clusters_0011.png clusters_0012.png clusters_0013.png frame_0011.png frame_0012.png frame_0013.png "
		[ "$have" = "$want" ] && ok "server: DIR holds frames 11-13 (Blender's numbers), final and clusters" ||
			bad "server: DIR holds '$have', not '$want'"
		grep -q '"sha256:' "$T/t3/cache/job.server.json" 2>/dev/null &&
			ok "server: the submitted job names the uploaded assets by id" ||
			bad "server: no asset ids in job.server.json"
		if "$LITBLIT" render "$T/t3/cache/job.json" -o "$T/t3/ref" --progress none 2>"$T/t3.err"; then
			same_files "$T/t3/ref" "$T/t3/out" 11 3 frame clusters &&
				ok "server: the 6 downloaded files are byte-identical to litblit render of the same EXRs and job" ||
				bad "server: downloaded frames differ from litblit render"
		else
			bad "server: litblit render of the add-on's job failed"; tail_log "$T/t3.err"
		fi
	else
		bad "server: the add-on failed"; tail_log "$T/t3.log" 25; tail_log "$T/litblitd.log"
	fi
	# failures: the status, the message, nothing rendered for nothing
	fails() {	# NAME WANT-IN-MESSAGE SCENE-ARGS...
		name=$1; want=$2; shift 2
		addon "$T/t3-$name.log" "$T/figure.blend" --exemplar "$EX" --out "$T/t3-$name" \
			--samples 1 --frames 1-2 "$@"
		st=$?
		msg=$(grep 'litblit_blender: error: ' "$T/t3-$name.log" | head -1)
		if [ $st -ne 0 ] && [ $st -ne 124 ] && printf '%s' "$msg" | grep -q -e "$want"; then
			ok "$name: exit $st, '$msg'"
		else
			bad "$name: exit $st, message '$msg' (want non-zero and '$want')"
			tail_log "$T/t3-$name.log"
		fi
	}
	fails "wrong token" "401" --server "$URL" --token wrong
	grep -q 'rendered Blender frame' "$T/t3-wrong token.log" &&
		bad "wrong token: frames were rendered before the server was asked" ||
		ok "wrong token: refused before rendering anything"
	fails "unreachable server" "cannot reach litblitd" --server "http://127.0.0.1:$(freeport)"
	echo '{"params": {"k": 0}}' >"$T/badk.json"
	fails "refused job" "params.k" --server "$URL" --token "$TOKEN" --job "$T/badk.json"
	echo '{"guide": {"layer": "NoSuchLayer.Normal"}}' >"$T/badlayer.json"
	fails "failing job" "NoSuchLayer" --server "$URL" --token "$TOKEN" --job "$T/badlayer.json"
	# a convention warning (guide.z away on Blender's normals) reaches the user
	if [ -n "$WARN" ]; then
		echo '{"guide": {"z": "away"}}' >"$T/away.json"
		addon "$T/t3-warn.log" "$T/figure.blend" --exemplar "$EX" --out "$T/t3-warn" \
			--server "$URL" --token "$TOKEN" --samples 1 --frames 1-2 --job "$T/away.json"
		st=$?
		w=$(grep 'litblit_blender: warning: .*guide\.' "$T/t3-warn.log" | head -1)
		[ $st -eq 0 ] && [ -n "$w" ] && ok "server: the job's warning is shown, exit 0: '$w'" ||
			{ bad "server: exit $st, warning '$w'"; tail_log "$T/t3-warn.log"; }
	fi
	# every render setting is back, after success and after a failure
	for r in "0 --server $URL --token $TOKEN" "1 --server http://127.0.0.1:$(freeport)" \
		"1 --server $URL --token $TOKEN --job $T/badk.json"; do
		set -- $r
		e=$1; shift
		bl "$T/t3-restore.log" "$T/figure.blend" --python "$here/restore.py" -- "$ADDON" "$e" \
			--exemplar "$EX" --out "$T/t3-restore" --samples 1 --frames 1-2 "$@"
		tally "$T/t3-restore.log"
		grep -q '^ok - all' "$T/t3-restore.log" || tail_log "$T/t3-restore.log"
	done
fi

# --- 4. local mode
echo "# 4. the headless add-on running litblit"
cat >"$T/t4.json" <<'JSON'
{"params": {"k": 24}, "lighting": {"theta": [5, 5], "phi": [-20, 20]},
 "layers": ["final", "base", "detail"]}
JSON
if addon "$T/t4.log" "$T/figure.blend" --exemplar "$EX" --out "$T/t4/out" \
	--litblit "$LITBLIT" --cache "$T/t4/cache" --samples 2 --job "$T/t4.json" --frames 2-4; then
	ok "local: the add-on exited 0 ($(grep -c 'frames stylised' "$T/t4.log") progress lines)"
	have=$(cd "$T/t4/out" && ls | tr '\n' ' ')
	want="base_0002.png base_0003.png base_0004.png detail_0002.png detail_0003.png detail_0004.png frame_0002.png frame_0003.png frame_0004.png "
	[ "$have" = "$want" ] && ok "local: DIR holds frames 2-4 (--frames 2-4), final, base and detail" ||
		bad "local: DIR holds '$have', not '$want'"
	python3 - "$T/t4/cache/job.json" >"$T/t4-job.txt" 2>&1 <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
g = j["guide"]
c = g["camera"]
good = (g["space"] == "world" and g["projection"] == "orthographic"
        and "fov" not in g and len(c) == 3 and len(j["normals"]) == 3
        and all(len(m) == 4 and all(len(r) == 4 for r in m) for m in c)
        and j["frames"] == 3 and j["params"]["k"] == 24
        and g["layer"] == "ViewLayer.Normal")
print(("ok - " if good else "not ok - ") + "local: job.json: space %s, %d 4x4 cameras, "
      "projection %s, layer %s, frames %d, the partial job's k %d"
      % (g["space"], len(c), g["projection"], g["layer"], j["frames"],
         j["params"]["k"]))
PY
	tally "$T/t4-job.txt"
	if "$LITBLIT" render "$T/t4/cache/job.json" -o "$T/t4/ref" --progress none 2>"$T/t4.err"; then
		same_files "$T/t4/ref" "$T/t4/out" 2 3 frame base detail &&
			ok "local: the 9 files are byte-identical to litblit render of the same EXRs and job" ||
			bad "local: the add-on's frames differ from litblit render"
	else
		bad "local: litblit render of the add-on's job failed"; tail_log "$T/t4.err"
	fi
else
	bad "local: the add-on failed"; tail_log "$T/t4.log" 25
fi
if [ -n "$WARN" ]; then
	echo '{"guide": {"z": "away"}}' >"$T/away.json"
	addon "$T/t4-warn.log" "$T/figure.blend" --exemplar "$EX" --out "$T/t4-warn" \
		--litblit "$LITBLIT" --samples 1 --frames 1-2 --job "$T/away.json"
	st=$?
	w=$(grep 'litblit_blender: warning: .*guide\.' "$T/t4-warn.log" | head -1)
	[ $st -eq 0 ] && [ -n "$w" ] && ok "local: litblit's warning is shown, exit 0: '$w'" ||
		{ bad "local: exit $st, warning '$w'"; tail_log "$T/t4-warn.log"; }
fi
# stdout's Saved: lines (what farm tooling reads) name the outputs only
timeout -k 10 "$TMO" blender -b -t 1 --factory-startup "$T/figure.blend" --python "$ADDON" -- \
	--exemplar "$EX" --out "$T/t4-saved" --litblit "$LITBLIT" --samples 1 --frames 3 \
	>"$T/t4-saved.out" 2>"$T/t4-saved.err"
saved=$(grep "^Saved: '" "$T/t4-saved.out" | tr '\n' ' ')
[ "$saved" = "Saved: '$T/t4-saved/frame_0003.png' " ] &&
	ok "local: stdout's only Saved: line is the output frame (Blender's EXR ones go to stderr)" ||
	bad "local: Saved: lines on stdout: '$saved'"
addon "$T/t4-false.log" "$T/figure.blend" --exemplar "$EX" --out "$T/t4-false" \
	--litblit "/bin/false" --samples 1 --frames 1
st=$?
[ $st -eq 1 ] && grep -q 'error: litblit render exited with status 1' "$T/t4-false.log" &&
	ok "local: a failing litblit: exit 1, '$(grep 'error: ' "$T/t4-false.log" | head -1)'" ||
	{ bad "local: a failing litblit: exit $st"; tail_log "$T/t4-false.log"; }
addon "$T/t4-noex.log" "$T/figure.blend" --exemplar "$T/missing.png" --out "$T/t4-noex" \
	--litblit "$LITBLIT"
st=$?
[ $st -eq 1 ] && grep -q 'error: exemplar .*missing.png: no such file' "$T/t4-noex.log" &&
	ok "local: a missing exemplar: exit 1 before rendering" ||
	{ bad "local: a missing exemplar: exit $st"; tail_log "$T/t4-noex.log"; }
addon "$T/t4-usage.log" "$T/figure.blend" --out "$T/t4-usage"
st=$?
[ $st -eq 2 ] && grep -q 'required: --exemplar' "$T/t4-usage.log" &&
	ok "local: no --exemplar: usage error, exit 2" ||
	{ bad "local: no --exemplar: exit $st"; tail_log "$T/t4-usage.log"; }
for r in "0 --litblit $LITBLIT" "1 --litblit /bin/false" "1 --break-render --litblit $LITBLIT"; do
	set -- $r
	e=$1; shift
	bl "$T/t4-restore.log" "$T/figure.blend" --python "$here/restore.py" -- "$ADDON" "$e" \
		--exemplar "$EX" --out "$T/t4-restore" --samples 1 --frames 1-2 "$@"
	tally "$T/t4-restore.log"
	grep -q '^ok - all' "$T/t4-restore.log" || tail_log "$T/t4-restore.log"
	case "$r" in
	*--break-render*)
		m=$(grep 'litblit_blender: error: ' "$T/t4-restore.log" | head -1)
		case "$m" in
		*"rendering Blender frame 1 failed"*) ok "a failing Blender render: '$m'" ;;
		"") grep -q '^# this Blender has OpenImageDenoise' "$T/t4-restore.log" ||
			bad "a failing Blender render: no message" ;;
		*) bad "a failing Blender render: message '$m'"; tail_log "$T/t4-restore.log" ;;
		esac ;;
	esac
done
# installed as an add-on: Preferences > Install, the panel, the operator
bl "$T/t4-addon.log" "$T/persp.blend" --python "$here/addon.py" -- "$ADDON" "$LITBLIT" \
	"$EX" "$T/t4-addon"
tally "$T/t4-addon.log"
grep -q '^ok - disabling' "$T/t4-addon.log" || tail_log "$T/t4-addon.log"

# the panel in an interactive Blender, when there is an X server to have
if command -v xvfb-run >/dev/null 2>&1; then
	for m in local server; do
		[ $m = server ] && [ -z "$dpid" ] && continue
		srv=; [ $m = server ] && srv="$URL $TOKEN"
		# shellcheck disable=SC2086  # srv: two words or none
		timeout -k 10 "$TMO" xvfb-run -a -s "-screen 0 1024x768x24" blender -t 1 --factory-startup \
			--enable-event-simulate "$T/figure.blend" --python "$here/ui.py" -- "$ADDON" \
			"$LITBLIT" "$EX" "$T/ui-$m" "$T/ui-$m.txt" $srv >"$T/ui-$m.log" 2>&1
		if [ -s "$T/ui-$m.txt" ]; then
			tally "$T/ui-$m.txt"
		else
			bad "UI ($m): the interactive run wrote no results"; tail_log "$T/ui-$m.log"
		fi
	done
else
	echo "# no xvfb-run (Debian package xvfb): the interactive panel is not tested"
fi

# --- 5. chunks of a shot: --frames A-B renders those frames of the shot's job
echo "# 5. chunks of a shot (--frames A-B, local and server, and the farm recipe)"
scene chunks --kind orbit --camera ortho --size 64 --frames 5 --step 9 --samples 1
# chunk NAME DIR ARGS...: the add-on on the 5-frame shot, 1 sample
chunk() {
	n=$1; d=$2; shift 2
	addon "$T/t5-$n.log" "$T/chunks.blend" --exemplar "$EX" --out "$d" --samples 1 "$@" ||
		{ bad "chunks: the add-on failed ($n: $*): $(grep 'litblit_blender: error: ' "$T/t5-$n.log" | head -1)"
		  tail_log "$T/t5-$n.log"; return 1; }
}
# the default light sweep (phi -30..30 over the shot), and keyframes
echo '{"lighting": {"keyframes": [{"frame": 0, "theta": -20, "phi": 40}, {"frame": 2, "theta": 10, "phi": 0}, {"frame": 4, "theta": 25, "phi": -35}]}}' \
	>"$T/t5-kf.json"
for lt in sweep kf; do
	jarg=; [ $lt = kf ] && jarg="--job $T/t5-kf.json"
	# shellcheck disable=SC2086  # jarg: two words or none
	chunk "$lt-whole" "$T/t5/$lt/whole" --litblit "$LITBLIT" --cache "$T/t5/$lt/cache" $jarg ||
		continue
	# a chunk's job has no surface positions (--surface falls back to
	# screen, with a warning): the whole shot with screen clusters is
	# what its frames equal (the farm recipe below renders the shot's
	# job, with rest coordinates, and equals whole/)
	# shellcheck disable=SC2086
	chunk "$lt-whole-screen" "$T/t5/$lt/whole-screen" --litblit "$LITBLIT" --surface screen $jarg ||
		continue
	for r in 2-3 4-5 1-1; do
		# shellcheck disable=SC2086
		chunk "$lt-$r" "$T/t5/$lt/local-$r" --litblit "$LITBLIT" --frames "$r" $jarg &&
			{ check chunk "$T/t5/$lt/whole-screen" "$T/t5/$lt/local-$r" \
				"local, $lt, --frames $r" >"$T/t5.txt" 2>&1; tally "$T/t5.txt"; }
	done
	[ -n "$dpid" ] || continue
	for r in 2-3 4-5; do
		# shellcheck disable=SC2086
		chunk "$lt-srv-$r" "$T/t5/$lt/server-$r" --server "$URL" --token "$TOKEN" \
			--frames "$r" $jarg &&
			{ check chunk "$T/t5/$lt/whole-screen" "$T/t5/$lt/server-$r" \
				"server, $lt, --frames $r" >"$T/t5.txt" 2>&1; tally "$T/t5.txt"; }
	done
done
# a chunk outside the shot is refused, naming the range
addon "$T/t5-out.log" "$T/chunks.blend" --exemplar "$EX" --out "$T/t5/out" --samples 1 \
	--litblit "$LITBLIT" --frames 6-7
st=$?
msg=$(grep 'litblit_blender: error: ' "$T/t5-out.log" | head -1)
[ $st -eq 1 ] && printf '%s' "$msg" | grep -q "frame 6 is outside the scene's frame range 1-5" &&
	[ ! -e "$T/t5/out/frame_0006.png" ] &&
	ok "chunks: --frames 6-7 of a 1-5 shot: exit 1, '$msg'" ||
	{ bad "chunks: --frames 6-7 of a 1-5 shot: exit $st, '$msg'"; tail_log "$T/t5-out.log"; }
# --job-only on the perspective shot of part 3: the same job (cameras and
# fov) without rendering, and no EXR
if [ -f "$T/t3/cache/job.json" ]; then
	if addon "$T/t5-jo.log" "$T/persp.blend" --exemplar "$EX" --cache "$T/t5/jo" \
		--job "$T/t3.json" --job-only; then
		set -- "$T/t5/jo"/*.exr
		cmp -s "$T/t5/jo/job.json" "$T/t3/cache/job.json" && [ ! -e "$1" ] &&
			[ "$(tr '\n' ' ' <"$T/t5/jo/frames.txt")" = "11 12 13 " ] &&
			ok "--job-only (perspective, frames 11-13): job.json is the rendering run's, frames.txt 11 12 13, no EXR" ||
			bad "--job-only (perspective): job.json differs from the rendering run's, or EXRs were rendered"
	else
		bad "--job-only failed"; tail_log "$T/t5-jo.log"
	fi
fi
# the farm recipe, its three stages run by hand as a farm would: the
# shot's job once, the passes in chunks, litblit in chunks (out of order)
RECIPE=$top_srcdir/etc/blender/litblit_chunks.sh
rec() {	# LOG STAGE ARGS...: stdout to LOG, stderr to LOG.err
	log=$1; shift
	BLENDER=blender BLENDER_ARGS="-t 1 --factory-startup" LITBLIT_BLENDER=$ADDON SAMPLES=1 \
		timeout -k 10 "$TMO" sh "$RECIPE" "$@" >"$log" 2>"$log.err" ||
		{ bad "recipe: litblit_chunks.sh $* failed"; tail_log "$log.err"; return 1; }
}
if [ -f "$T/t5/sweep/cache/job.json" ]; then
	S=$T/t5/farm/shared
	if rec "$T/t5-rjob.log" job "$T/chunks.blend" "$S" "$EX"; then
		cmp -s "$S/job.json" "$T/t5/sweep/cache/job.json" &&
			ok "recipe: the shot's job (cameras only, nothing rendered) is the add-on's whole-shot job.json" ||
			bad "recipe: the shot's job differs from the add-on's whole-shot job.json"
		set -- "$S"/*.exr
		[ -e "$1" ] && bad "recipe: the job stage rendered EXRs ($*)"
		# out of order, or outside the shot: exit 1 and why
		for c in "1 2:normals\[0\]: no file" "6 7:frames 6-7: not frames of the shot"; do
			LITBLIT=$LITBLIT sh "$RECIPE" stylise "$S" "$T/t5/farm/bad" ${c%%:*} \
				>"$T/t5-rbad.log" 2>&1
			st=$?
			if [ $st -eq 1 ] && grep -q -e "${c#*:}" "$T/t5-rbad.log"; then
				ok "recipe: stylise ${c%%:*} (before the passes, or outside the shot): exit 1, '$(grep -e "${c#*:}" "$T/t5-rbad.log" | head -1)'"
			else
				bad "recipe: stylise ${c%%:*}: exit $st"; tail_log "$T/t5-rbad.log"
			fi
		done
		for c in "1 2" "3 3" "4 5"; do
			# shellcheck disable=SC2086  # c: two words
			rec "$T/t5-rpass.log" passes "$T/chunks.blend" "$S" $c
		done
		for c in "4 5" "1 2" "3 3"; do
			# shellcheck disable=SC2086
			rec "$T/t5-rsty.log" stylise "$S" "$T/t5/farm/out" $c
		done
		saved=$(grep -c "^Saved: '$T/t5/farm/out/frame_000[1-5].png'" "$T/t5-rsty.log")
		[ "$saved" -eq 1 ] && ! grep -q '^Saved: .*\.chunk' "$T/t5-rsty.log" &&
			ok "recipe: stylise's stdout names its frame in OUT only" ||
			bad "recipe: stylise's Saved: lines: $(grep '^Saved:' "$T/t5-rsty.log" | tr '\n' ' ')"
		check chunk "$T/t5/sweep/whole" "$T/t5/farm/out" "recipe, chunks 1-2, 3-3, 4-5" \
			>"$T/t5.txt" 2>&1
		tally "$T/t5.txt"
		have=$(cd "$T/t5/farm/out" && ls -A | tr '\n' ' ')
		[ "$have" = "frame_0001.png frame_0002.png frame_0003.png frame_0004.png frame_0005.png " ] &&
			ok "recipe: OUT holds frames 1-5, numbered by Blender frame, nothing else" ||
			bad "recipe: OUT holds '$have'"
	fi
fi

echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
