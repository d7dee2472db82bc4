#!/bin/sh
# The Debian packages (debian/, Debian 12, debhelper 13), as a packager
# builds them and a user installs them: dpkg-buildpackage -us -uc -b on a
# copy of the tracked source exits 0 and makes litblit, litblitd,
# litblit-blender, liblitblit0 and liblitblit-dev; lintian reports no
# error (its warnings are listed); each package holds its files; dpkg -i
# installs the five; the installed litblit says its version and renders
# the sample; examples/render_one.c builds with the installed litblit.pc
# and renders; systemd-analyze verify accepts the installed unit; dpkg
# --purge removes them and their files.
#
# It installs packages, so make check runs it only when
# LB_INSTALL_PACKAGES=1 (scripts/run check sets it), as root, with
# debhelper and lintian, and when no litblit package is installed already;
# else it skips (77) saying which. Needs git (the tracked files).
set -u
: "${top_srcdir:=$(cd "$(dirname "$0")/../.." && pwd)}"
skip() { echo "SKIP: $*"; exit 77; }
[ "${LB_INSTALL_PACKAGES:-}" = 1 ] ||
	skip "builds and installs the Debian packages: scripts/run check runs it (LB_INSTALL_PACKAGES=1)"
[ "$(id -u)" -eq 0 ] || skip "dpkg -i needs root"
for t in dpkg-buildpackage dh lintian git systemd-analyze; do
	command -v "$t" >/dev/null 2>&1 ||
		skip "$t is missing (apt-get install dpkg-dev debhelper lintian git systemd, or scripts/run check)"
done
git -C "$top_srcdir" rev-parse --git-dir >/dev/null 2>&1 ||
	skip "$top_srcdir is not a git checkout (the packages are built from its tracked files)"
pkgs="litblit litblitd litblit-blender liblitblit0 liblitblit-dev"
for p in $pkgs; do
	dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" &&
		skip "the package $p is installed here already; not replacing it"
done

n=0 failed=0
ok() { n=$((n + 1)); echo "ok $n - $*"; }
bad() { n=$((n + 1)); failed=$((failed + 1)); echo "not ok $n - $*"; }
T=$(mktemp -d) || exit 99
installed=
# shellcheck disable=SC2317  # run by the trap
cleanup() {
	[ -n "$installed" ] && dpkg --purge liblitblit-dev litblit-blender litblitd litblit liblitblit0 >/dev/null 2>&1
	rm -rf "$T"
}
trap cleanup EXIT
finish() { echo "1..$n"; [ "$failed" -eq 0 ]; exit $?; }

mkdir "$T/src"
(cd "$top_srcdir" && git ls-files -z | tar --null -T - -cf -) | tar -xf - -C "$T/src" ||
	{ bad "copying the tracked files"; finish; }
if (cd "$T/src" && DEB_BUILD_OPTIONS="nocheck parallel=2" \
	dpkg-buildpackage -us -uc -b >"$T/build.log" 2>&1); then
	ok "dpkg-buildpackage -us -uc -b: exit 0"
else
	bad "dpkg-buildpackage failed:"
	tail -25 "$T/build.log" | sed 's/^/#   /'
	finish
fi
debs=$(cd "$T" && ls litblit_*.deb litblitd_*.deb litblit-blender_*.deb \
	liblitblit0_*.deb liblitblit-dev_*.deb 2>/dev/null | tr '\n' ' ')
[ "$(echo "$debs" | wc -w)" -eq 5 ] && ok "five packages: $debs" ||
	bad "the packages built: '$debs'"
for d in "$T"/*.deb; do
	echo "# $(basename "$d"):"
	dpkg-deb -c "$d" | awk '$6 !~ /\/$/ { print "#   " $6 }'
done

lintian --fail-on error "$T"/*.changes >"$T/lintian.log" 2>&1
st=$?
w=$(grep -c '^W: ' "$T/lintian.log")
[ $st -eq 0 ] && ! grep -q '^E: ' "$T/lintian.log" &&
	ok "lintian: no error ($w warnings)" ||
	bad "lintian: exit $st: $(grep '^E: ' "$T/lintian.log" | head -5 | tr '\n' ' ')"
grep -E '^[WI]: ' "$T/lintian.log" | sed 's/^/#   /'

# what each package holds (dh_compress gzips the docs)
has() {	# PKG PATH...
	pkg=$1; shift
	list=$(dpkg-deb -c "$T/$pkg"_*.deb | awk '{print $6}' | sed 's|^\./|/|')
	for f in "$@"; do
		echo "$list" | grep -qx "$f" || { echo "$f"; return 1; }
	done
}
m=$(has litblit /usr/bin/litblit /usr/share/man/man1/litblit.1.gz \
	/usr/share/doc/litblit/README.md.gz /usr/share/doc/litblit/doc/api.md.gz \
	/usr/share/doc/litblit/doc/openapi.yaml.gz /usr/share/doc/litblit/copyright \
	/usr/share/litblit/farm/slurm.sbatch) &&
	ok "litblit: the CLI, litblit(1), the docs, the farm templates" || bad "litblit lacks $m"
m=$(has litblitd /usr/sbin/litblitd /etc/litblitd.conf /lib/systemd/system/litblitd.service \
	/usr/share/man/man8/litblitd.8.gz /usr/share/litblit/www/index.html) &&
	ok "litblitd: the daemon, its config, its unit, litblitd(8), the form" || bad "litblitd lacks $m"
m=$(has litblit-blender /usr/share/litblit/blender/litblit_blender.py \
	/usr/share/litblit/blender/litblit_chunks.sh) &&
	ok "litblit-blender: the add-on and the farm recipe" || bad "litblit-blender lacks $m"
ma=$(dpkg-architecture -qDEB_HOST_MULTIARCH)
m=$(has liblitblit0 "/usr/lib/$ma/liblitblit.so.0" "/usr/lib/$ma/liblitblit.so.0.0.0") &&
	ok "liblitblit0: liblitblit.so.0 in /usr/lib/$ma" || bad "liblitblit0 lacks $m"
m=$(has liblitblit-dev /usr/include/litblit/litblit.h /usr/include/litblit/version.h \
	"/usr/lib/$ma/liblitblit.so" "/usr/lib/$ma/liblitblit.a" "/usr/lib/$ma/pkgconfig/litblit.pc") &&
	ok "liblitblit-dev: the headers, liblitblit.so and .a, litblit.pc" || bad "liblitblit-dev lacks $m"
dpkg-deb -c "$T"/liblitblit-dev_*.deb | grep -q '\.la$' && bad "liblitblit-dev ships a libtool archive" ||
	ok "no libtool archive"
for p in litblit litblitd; do
	dpkg-deb -f "$T/$p"_*.deb Depends | grep -q 'liblitblit0 (= ' &&
		ok "$p depends on the same liblitblit0 (it calls LITBLIT_PRIVATE)" ||
		bad "$p's Depends: $(dpkg-deb -f "$T/$p"_*.deb Depends)"
done
dpkg-deb -f "$T"/litblitd_*.deb Depends | grep -q 'litblit (= ' &&
	ok "litblitd depends on the same litblit" || bad "litblitd's Depends: $(dpkg-deb -f "$T"/litblitd_*.deb Depends)"

# installed
installed=1
if dpkg -i "$T"/liblitblit0_*.deb "$T"/liblitblit-dev_*.deb "$T"/litblit_*.deb \
	"$T"/litblitd_*.deb "$T"/litblit-blender_*.deb >"$T/dpkg.log" 2>&1; then
	ok "dpkg -i of the five: exit 0"
else
	bad "dpkg -i failed:"; tail -15 "$T/dpkg.log" | sed 's/^/#   /'; finish
fi
v=$(/usr/bin/litblit --version 2>&1 | head -1)
echo "$v" | grep -q "0\.1\.0" && ok "/usr/bin/litblit --version: '$v'" || bad "litblit --version: '$v'"
if /usr/bin/litblit sample -o "$T/in" --size 64 >/dev/null 2>&1 &&
   /usr/bin/litblit render -e "$T/in/exemplar.png" -n "$T/in/normals.png" --frames 1 \
	-o "$T/out" >"$T/render.log" 2>&1 && [ -s "$T/out/frame_0000.png" ]; then
	ok "the installed litblit renders the sample (frame_0000.png)"
else
	bad "the installed litblit did not render:"; tail -5 "$T/render.log" | sed 's/^/#   /'
fi
# a program against the installed liblitblit-dev, as its users build one
if cc "$top_srcdir/examples/render_one.c" $(pkg-config --cflags --libs litblit) \
	-o "$T/render_one" >"$T/cc.log" 2>&1 &&
   "$T/render_one" "$T/in/exemplar.png" "$T/in/normals.png" 10 20 "$T/one.png" >"$T/one.log" 2>&1 &&
   [ -s "$T/one.png" ]; then
	ok "examples/render_one.c: built with pkg-config --cflags --libs litblit, renders"
else
	bad "render_one against the installed package:"; cat "$T/cc.log" "$T/one.log" | tail -8 | sed 's/^/#   /'
fi
if systemd-analyze verify /lib/systemd/system/litblitd.service >"$T/verify.log" 2>&1; then
	ok "systemd-analyze verify /lib/systemd/system/litblitd.service: no complaint"
else
	bad "systemd-analyze verify:"; sed 's/^/#   /' "$T/verify.log" | head -10
fi
grep -q '^ExecStart=/usr/sbin/litblitd -c /etc/litblitd.conf$' /lib/systemd/system/litblitd.service &&
	ok "the unit runs /usr/sbin/litblitd -c /etc/litblitd.conf" ||
	bad "the unit: $(grep '^ExecStart' /lib/systemd/system/litblitd.service)"

# removed
if dpkg --purge liblitblit-dev litblit-blender litblitd litblit liblitblit0 >"$T/purge.log" 2>&1; then
	installed=
	left=""
	for f in /usr/bin/litblit /usr/sbin/litblitd /etc/litblitd.conf \
		/lib/systemd/system/litblitd.service /usr/share/litblit \
		/usr/include/litblit "/usr/lib/$ma/liblitblit.so.0"; do
		[ -e "$f" ] && left="$left $f"
	done
	[ -z "$left" ] && ok "dpkg --purge: exit 0, nothing left" || bad "left after purge:$left"
else
	bad "dpkg --purge failed:"; tail -10 "$T/purge.log" | sed 's/^/#   /'
fi
finish
