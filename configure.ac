AC_PREREQ([2.69])
AC_INIT([litblit], [0.1.0], [], [litblit])
AC_CONFIG_SRCDIR([src/core/plan.c])
AC_CONFIG_AUX_DIR([build-aux])
AC_CONFIG_MACRO_DIR([m4])
AC_CONFIG_HEADERS([config.h])
AM_INIT_AUTOMAKE([foreign subdir-objects -Wall -Wno-portability parallel-tests color-tests])
AM_SILENT_RULES([yes])

# Optimise for speed unless the user chose CFLAGS; no -ffast-math and no
# FMA contraction, so every machine renders the same bytes.
user_cflags_set=${CFLAGS+yes}
AC_PROG_CC
AS_IF([test "x$user_cflags_set" != xyes], [CFLAGS="-O3 -g"])
AM_PROG_AR
# liblitblit: shared and static (litblit and litblitd link the shared
# one). Its libtool version (current:revision:age) follows the ABI, not
# the release: add an interface, current+1 and age+1; change or remove
# one, current+1 and age 0 (the soname's number is current - age).
LT_INIT
AC_SUBST([LB_LT_VERSION], [0:0:0])
# LITBLIT_VERSION_NUMBER for the public header: major*10000+minor*100+patch
LB_VERSION_NUMBER=`echo "$PACKAGE_VERSION" | awk -F. '{ printf "%d", $1 * 10000 + $2 * 100 + $3 }'`
AC_SUBST([LB_VERSION_NUMBER])
PKG_PROG_PKG_CONFIG

AC_SEARCH_LIBS([sqrt], [m])
AC_SEARCH_LIBS([pthread_create], [pthread])

PKG_CHECK_MODULES([PNG], [libpng >= 1.6])
PKG_CHECK_MODULES([JANSSON], [jansson >= 2.10])
# OpenEXR input: the C library of OpenEXR 3 (OpenEXRCore) only, not the
# C++ ones OpenEXR.pc also lists; and libdeflate, whose whole-buffer zlib
# decompressor inflates ZIP chunks (src/io/exr_decode.c): each is one zlib
# stream of a size the header gives, 2-3 times zlib's inflate's speed
PKG_CHECK_MODULES([OPENEXR], [OpenEXR >= 3.1])
PKG_CHECK_MODULES([DEFLATE], [libdeflate >= 1.0])
exr_suffix=`$PKG_CONFIG --variable=libsuffix OpenEXR`
exr_libdir=`$PKG_CONFIG --variable=libdir OpenEXR`
EXR_CFLAGS="$OPENEXR_CFLAGS $DEFLATE_CFLAGS"
EXR_LIBS="-L$exr_libdir -lOpenEXRCore$exr_suffix $DEFLATE_LIBS"
AC_SUBST([EXR_CFLAGS])
AC_SUBST([EXR_LIBS])
# animation exports (src/io/anim*.c): libwebp's WebPAnimEncoder; FFmpeg's
# libraries for MP4 (libx264), WebM (libvpx-vp9) and GIF (palettegen and
# paletteuse from libavfilter)
PKG_CHECK_MODULES([WEBP], [libwebp >= 0.5 libwebpmux >= 0.5])
# libwebp's own decoder, for the unit test that reads the WebP back
PKG_CHECK_MODULES([WEBPDEMUX], [libwebpdemux >= 0.5])
PKG_CHECK_MODULES([AV], [libavcodec >= 58 libavformat >= 58 libavutil >= 56 libswscale >= 5 libavfilter >= 7])
# the daemon
PKG_CHECK_MODULES([MHD], [libmicrohttpd >= 0.9.71])
PKG_CHECK_MODULES([INIH], [inih])
PKG_CHECK_MODULES([NETTLE], [nettle >= 3.4])
PKG_CHECK_MODULES([ARCHIVE], [libarchive >= 3.3])
# the webhooks' deliveries (src/server/api/api_hooks.c)
PKG_CHECK_MODULES([CURL], [libcurl >= 7.85])
AC_CHECK_FUNCS([getrandom])
# The API's contract, doc/openapi.yaml, is compiled into the daemon as JSON
# (scripts/openapi2c.py): a python3 that has PyYAML (Debian: python3-yaml),
# the first on PATH, then Debian's own
AC_ARG_VAR([PYTHON3], [python3 with PyYAML, to convert doc/openapi.yaml])
AC_CACHE_CHECK([for python3 with PyYAML], [ac_cv_path_PYTHON3],
	[AC_PATH_PROGS_FEATURE_CHECK([PYTHON3], [python3],
		[$ac_path_PYTHON3 -c 'import yaml' >/dev/null 2>&1 &&
		 ac_cv_path_PYTHON3=$ac_path_PYTHON3 ac_path_PYTHON3_found=:],
		[AC_MSG_ERROR([no python3 with PyYAML: install python3-yaml (it turns doc/openapi.yaml into the JSON litblitd serves)])],
		[$PATH$PATH_SEPARATOR/usr/bin])])
AC_SUBST([PYTHON3], [$ac_cv_path_PYTHON3])

PKG_CHECK_MODULES([CMOCKA], [cmocka >= 1.1], [have_cmocka=yes], [have_cmocka=no])
AM_CONDITIONAL([HAVE_CMOCKA], [test "x$have_cmocka" = xyes])
AS_IF([test "x$have_cmocka" != xyes],
      [AC_MSG_WARN([cmocka not found: unit tests will not be built])])

AC_ARG_ENABLE([werror],
	[AS_HELP_STRING([--enable-werror], [treat compiler warnings as errors (CI)])],
	[], [enable_werror=no])
WARN_CFLAGS="-Wall -Wextra -Wshadow -Wpointer-arith -Wstrict-prototypes -Wmissing-prototypes -Wformat=2"
AS_IF([test "x$enable_werror" = xyes], [WARN_CFLAGS="$WARN_CFLAGS -Werror"])
AC_SUBST([WARN_CFLAGS])
# Sanitizer builds (CI runs the unit and integration tests in two of them):
# --enable-sanitizers = address,undefined; --enable-sanitizers=thread.
AC_ARG_ENABLE([sanitizers],
	[AS_HELP_STRING([--enable-sanitizers@<:@=LIST@:>@],
		[build with -fsanitize=LIST (default address,undefined; or thread)])],
	[], [enable_sanitizers=no])
AS_CASE([$enable_sanitizers],
	[no], [SAN_CFLAGS=""],
	[yes], [SAN_CFLAGS="-fsanitize=address,undefined"],
	[SAN_CFLAGS="-fsanitize=$enable_sanitizers"])
AS_IF([test -n "$SAN_CFLAGS"],
	[SAN_CFLAGS="$SAN_CFLAGS -fno-omit-frame-pointer -fno-sanitize-recover=all"
	 CFLAGS="$CFLAGS $SAN_CFLAGS"
	 LDFLAGS="$LDFLAGS $SAN_CFLAGS"])
AC_SUBST([SAN_CFLAGS])
AM_CONDITIONAL([SANITIZERS], [test -n "$SAN_CFLAGS"])

# make check's quick subset (make distcheck configures with it): the
# unit, layering, CLI, install and fuzz-replay tests; the full suite is
# scripts/run check.
AC_ARG_ENABLE([quick-check],
	[AS_HELP_STRING([--enable-quick-check],
		[make check runs a quick subset of the tests (make distcheck)])],
	[], [enable_quick_check=no])
AM_CONDITIONAL([QUICK_CHECK], [test "x$enable_quick_check" = xyes])

# libFuzzer targets (tests/fuzz): ./configure --enable-fuzzing CC=clang.
# Everything is built with coverage and ASan/UBSan; the fuzz_* programs
# link libFuzzer. Without it they link tests/fuzz/replay.c and replay
# their corpus in make check.
AC_ARG_ENABLE([fuzzing],
	[AS_HELP_STRING([--enable-fuzzing], [build libFuzzer targets (needs clang)])],
	[], [enable_fuzzing=no])
FUZZ_LDFLAGS=""
AS_IF([test "x$enable_fuzzing" = xyes], [
	AS_CASE([$CC], [*clang*], [],
		[AC_MSG_ERROR([--enable-fuzzing needs clang: ./configure --enable-fuzzing CC=clang])])
	CFLAGS="$CFLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer"
	LDFLAGS="$LDFLAGS -fsanitize=address,undefined"
	FUZZ_LDFLAGS="-fsanitize=fuzzer"])
AC_SUBST([FUZZ_LDFLAGS])
AM_CONDITIONAL([FUZZING], [test "x$enable_fuzzing" = xyes])

AC_SUBST([LB_CFLAGS], ["-std=c11 -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE -pthread -ffp-contract=off -fno-math-errno"])

# litblit.pc's Libs.private: what liblitblit.a needs besides itself, as
# plain -l flags (the public headers include none of these libraries', so
# a program built against the shared library needs none of them; a
# static link needs their shared or static libraries)
LB_PRIVATE_LIBS=`echo "$PNG_LIBS $JANSSON_LIBS $EXR_LIBS $WEBP_LIBS $AV_LIBS $NETTLE_LIBS $LIBS -lpthread" |
	tr ' ' '\n' | grep -v '^-L/usr/lib' | awk 'NF && !seen[[$0]]++' | tr '\n' ' ' | sed 's/ $//'`
AC_SUBST([LB_PRIVATE_LIBS])
AC_CONFIG_FILES([Makefile litblit.pc include/litblit/version.h])
AC_OUTPUT
