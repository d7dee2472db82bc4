#!/bin/sh
# make install into a DESTDIR, as a packager runs it: every file in its
# standard folder of this build's prefix (the programs, the config, the
# unit, the man pages, the form, the Blender add-on and its farm recipe,
# the farm templates, README, LICENSE, NEWS, doc/api.md and
# doc/openapi.yaml in docdir), the installed litblitd.conf, litblitd(8)
# and unit naming this build's folders (and none of a --prefix=/usr
# build's, unless this is one), and the installed litblitd serving
# /healthz with the installed config and form; the library (shared and
# static), its headers and litblit.pc, and examples/render_one.c built
# against that installed litblit.pc both ways and run. $LB_INSTALL_DIRS
# (the build's folders) and $LB_MAKE come from the Makefile.
set -u
: "${LB_INSTALL_DIRS:?run through make check}"
for kv in $LB_INSTALL_DIRS; do
	case $kv in
	sbindir=* | bindir=* | libdir=* | includedir=* | sysconfdir=* | localstatedir=* | pkgdatadir=* | docdir=* | man8dir=* | systemdunitdir=*)
		eval "${kv%%=*}=\${kv#*=}" ;;
	esac
done
n=0 failed=0
ok() { n=$((n + 1)); echo "ok $n - $*"; }
bad() { n=$((n + 1)); failed=$((failed + 1)); echo "not ok $n - $*"; }
T=$(mktemp -d) || exit 99
dpid=
# shellcheck disable=SC2317  # run by the trap
cleanup() {
	[ -n "$dpid" ] && kill "$dpid" 2>/dev/null && wait "$dpid" 2>/dev/null
	rm -rf "$T"
}
trap cleanup EXIT
D=$T/root

${LB_MAKE:-make} -s install DESTDIR="$D" >"$T/install.log" 2>&1 &&
	ok "make install DESTDIR=... (exit 0)" ||
	{ bad "make install failed:"; sed 's/^/#   /' "$T/install.log" | tail -20; echo "1..$n"; exit 1; }

for f in "$sbindir/litblitd" "$sysconfdir/litblitd.conf" \
	"$systemdunitdir/litblitd.service" "$man8dir/litblitd.8" \
	"$pkgdatadir/www/index.html" \
	"$pkgdatadir/blender/litblit_blender.py" "$pkgdatadir/blender/README.md" \
	"$pkgdatadir/blender/litblit_chunks.sh" \
	"$pkgdatadir/farm/slurm.sbatch" "$pkgdatadir/farm/flamenco/litblit.js" \
	"$docdir/README.md" "$docdir/LICENSE" "$docdir/NEWS" \
	"$docdir/doc/api.md" "$docdir/doc/openapi.yaml" \
	"$libdir/liblitblit.so.0" "$libdir/liblitblit.so" "$libdir/liblitblit.a" \
	"$libdir/pkgconfig/litblit.pc" "$includedir/litblit/litblit.h" \
	"$includedir/litblit/version.h" "$includedir/litblit/renderer.h" \
	"$docdir/doc/library.md" "$docdir/doc/library-api.md"; do
	[ -f "$D$f" ] && ok "installed: $f" || bad "missing: $f"
done
[ -x "$D$pkgdatadir/blender/litblit_chunks.sh" ] &&
	ok "the farm recipe is executable" || bad "$pkgdatadir/blender/litblit_chunks.sh is not executable"
# the README's links into doc/ hold in docdir
miss=$(grep -o '](doc/[^)#]*' "$D$docdir/README.md" | sed 's/^](//' | sort -u |
	while read -r l; do [ -e "$D$docdir/$l" ] || echo "$l"; done)
[ -z "$miss" ] && ok "every doc/ file the installed README links is in docdir" ||
	bad "the installed README links what docdir lacks: $miss"

# the installed texts name this build's folders
grep -q "^#state_dir = $localstatedir/lib/litblit\$" "$D$sysconfdir/litblitd.conf" &&
	grep -q "^#www_dir = $pkgdatadir/www\$" "$D$sysconfdir/litblitd.conf" &&
	ok "litblitd.conf: state_dir $localstatedir/lib/litblit, www_dir $pkgdatadir/www" ||
	bad "litblitd.conf: $(grep -E '^#(state|www)_dir' "$D$sysconfdir/litblitd.conf" | tr '\n' ' ')"
grep -q "^ExecStart=$sbindir/litblitd -c $sysconfdir/litblitd.conf\$" \
	"$D$systemdunitdir/litblitd.service" &&
	ok "the unit: ExecStart=$sbindir/litblitd -c $sysconfdir/litblitd.conf" ||
	bad "the unit: $(grep '^ExecStart' "$D$systemdunitdir/litblitd.service")"
grep -q "^\.I $sysconfdir/litblitd.conf\$" "$D$man8dir/litblitd.8" &&
	grep -q "^\.I $systemdunitdir/litblitd.service\$" "$D$man8dir/litblitd.8" &&
	grep -q "^\.I $localstatedir/lib/litblit/\$" "$D$man8dir/litblitd.8" &&
	grep -q "^\.I $pkgdatadir/www/\$" "$D$man8dir/litblitd.8" &&
	ok "litblitd(8) FILES: $sysconfdir, $localstatedir/lib/litblit, $pkgdatadir/www, $systemdunitdir" ||
	bad "litblitd(8) FILES: $(sed -n '/^\.SH FILES/,/^\.SH /p' "$D$man8dir/litblitd.8" | grep '^\.I ' | tr '\n' ' ')"
if [ "$sysconfdir" != /etc ]; then
	other=$(grep -l -E '(^|[^A-Za-z0-9_.-])/etc/litblitd\.' "$D$sysconfdir/litblitd.conf" "$D$man8dir/litblitd.8" \
		"$D$systemdunitdir/litblitd.service")
	[ -z "$other" ] && ok "no /etc/litblitd.* left in the installed texts (sysconfdir $sysconfdir)" ||
		bad "/etc/litblitd.* still named in: $other"
fi

# the installed programs find the installed library (not the build
# tree's, nor a system one)
LD_LIBRARY_PATH=$D$libdir${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
export LD_LIBRARY_PATH
v=$("$D$bindir/litblit" --version 2>&1)
[ "$v" = "litblit $(sed -n 's/^Version: //p' "$D$libdir/pkgconfig/litblit.pc")" ] &&
	ok "the installed litblit runs: $v" || bad "the installed litblit --version: '$v'"

# a program built against the installed litblit.pc, as a user builds one
# (PKG_CONFIG_SYSROOT_DIR puts DESTDIR before its -I and -L), shared and
# then static, each run on the built-in sample
export PKG_CONFIG_PATH="$D$libdir/pkgconfig" PKG_CONFIG_SYSROOT_DIR="$D"
ex=${top_srcdir:?}/examples/render_one.c
"$D$bindir/litblit" sample -o "$T/in" --size 96 >/dev/null 2>&1
cflags=$(pkg-config --cflags litblit) libs=$(pkg-config --libs litblit)
if cc $cflags "$ex" $libs -o "$T/render_one" 2>"$T/cc.log"; then
	ok "render_one.c builds with pkg-config --cflags --libs litblit ($cflags $libs)"
else
	bad "render_one.c against the installed litblit.pc:"; sed 's/^/#   /' "$T/cc.log" | tail -10
fi
case $(ldd "$T/render_one" 2>&1 | grep liblitblit) in
*"$D$libdir/liblitblit.so.0"*) ok "it runs with the installed liblitblit.so.0" ;;
*) bad "render_one's liblitblit: $(ldd "$T/render_one" 2>&1 | grep liblitblit)" ;;
esac
"$T/render_one" "$T/in/exemplar.png" "$T/in/normals.png" 15 -20 "$T/one.png" 2>"$T/run.log" &&
	[ -s "$T/one.png" ] && ok "render_one renders a frame" ||
	{ bad "render_one failed:"; sed 's/^/#   /' "$T/run.log"; }
# liblitblit.a, and what its Libs.private name (the libraries'
# shared objects: a static link of liblitblit alone)
static_libs=$(pkg-config --static --libs litblit | sed 's/-llitblit//')
if cc $cflags "$ex" "$D$libdir/liblitblit.a" $static_libs -o "$T/render_static" 2>"$T/cc.log"; then
	ok "render_one.c links liblitblit.a with pkg-config --static --libs litblit"
else
	bad "render_one.c against liblitblit.a:"; sed 's/^/#   /' "$T/cc.log" | tail -10
fi
ldd "$T/render_static" 2>&1 | grep -q liblitblit && bad "the static build still needs liblitblit.so" ||
	{ "$T/render_static" "$T/in/exemplar.png" "$T/in/normals.png" 15 -20 "$T/two.png" &&
	  cmp -s "$T/one.png" "$T/two.png" && ok "the static build renders the same bytes" ||
	  bad "the static build's frame differs from the shared one's"; }
unset PKG_CONFIG_PATH PKG_CONFIG_SYSROOT_DIR

# the installed daemon, with the installed config and form
port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
"$D$sbindir/litblitd" -c "$D$sysconfdir/litblitd.conf" --listen "127.0.0.1:$port" \
	--state-dir "$T/state" --www "$D$pkgdatadir/www" --workers 1 >"$T/d.log" 2>&1 &
dpid=$!
i=0 code=
while [ $i -lt 100 ]; do
	code=$(python3 - "$port" <<'PY' 2>/dev/null
import sys, urllib.request
try:
    with urllib.request.urlopen("http://127.0.0.1:%s/healthz" % sys.argv[1], timeout=1) as r:
        page = urllib.request.urlopen("http://127.0.0.1:%s/" % sys.argv[1], timeout=1)
        print(r.status, page.status)
except Exception:
    pass
PY
)
	[ -n "$code" ] && break
	sleep 0.1
	i=$((i + 1))
done
[ "$code" = "200 200" ] && ok "the installed litblitd with the installed config: /healthz 200, the form 200" ||
	{ bad "the installed litblitd: '$code'"; sed 's/^/#   /' "$T/d.log" | tail -10; }
kill "$dpid" 2>/dev/null
wait "$dpid"
st=$?
dpid=
[ $st -eq 0 ] && ok "SIGTERM: exit 0" || bad "SIGTERM: exit $st"
echo "1..$n"
[ "$failed" -eq 0 ]
