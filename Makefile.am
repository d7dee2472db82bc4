ACLOCAL_AMFLAGS = -I m4
AM_CPPFLAGS = -I$(top_srcdir)/src -I$(top_builddir)
AM_CFLAGS = $(LB_CFLAGS) $(WARN_CFLAGS)

noinst_LTLIBRARIES = libcore.la libio.la

# src/core: the method on in-memory buffers; no I/O, no globals, no threads.
libcore_la_SOURCES = \
	src/core/error.c src/core/error.h \
	src/core/image.c src/core/image.h \
	src/core/spec.c src/core/spec.h \
	src/core/guide.c src/core/guide.h \
	src/core/rng.h \
	src/core/lighting.c src/core/lighting.h \
	src/core/separate.c src/core/separate.h \
	src/core/litsphere.c src/core/litsphere.h \
	src/core/kmeans.c src/core/kmeans.h \
	src/core/kmeans_normals.c \
	src/core/edits.c src/core/edits.h \
	src/core/styleblit.c src/core/styleblit.h \
	src/core/layers.c src/core/layers.h \
	src/core/plan.c src/core/plan.h \
	src/core/sample.c src/core/sample.h

# src/io: PNG (libpng), the job document (jansson), files.
libio_la_SOURCES = \
	src/io/file.c src/io/file.h \
	src/io/png.c src/io/png.h \
	src/io/job.c src/io/job.h \
	src/io/job_dump.c
libio_la_CFLAGS = $(AM_CFLAGS) $(PNG_CFLAGS) $(JANSSON_CFLAGS)
libio_la_LIBADD = libcore.la $(PNG_LIBS) $(JANSSON_LIBS)

bin_PROGRAMS = litblit
litblit_SOURCES = \
	src/cli/main.c src/cli/cli.h \
	src/cli/options.c src/cli/options.h \
	src/cli/render.c src/cli/render.h \
	src/cli/pool.c src/cli/pool.h \
	src/cli/progress.c src/cli/progress.h \
	src/cli/inputs.c src/cli/inputs.h \
	src/cli/sample_cmd.c
litblit_CFLAGS = $(AM_CFLAGS) $(PNG_CFLAGS) $(JANSSON_CFLAGS)
litblit_LDADD = libio.la libcore.la $(PNG_LIBS) $(JANSSON_LIBS)

dist_man_MANS = doc/litblit.1

# Tests: cmocka unit tests per module, shell tests of the CLI.
TEST_CFLAGS = $(AM_CFLAGS) $(CMOCKA_CFLAGS) $(PNG_CFLAGS) $(JANSSON_CFLAGS)
TEST_LIBS = libio.la libcore.la $(CMOCKA_LIBS) $(PNG_LIBS) $(JANSSON_LIBS)

unit_tests = \
	tests/unit/test_spec \
	tests/unit/test_separate \
	tests/unit/test_lighting \
	tests/unit/test_litsphere \
	tests/unit/test_kmeans \
	tests/unit/test_edits \
	tests/unit/test_styleblit \
	tests/unit/test_plan \
	tests/unit/test_sample \
	tests/unit/test_png \
	tests/unit/test_job

if HAVE_CMOCKA
check_PROGRAMS = $(unit_tests)
endif
EXTRA_PROGRAMS = tests/bench/bench
tests_bench_bench_SOURCES = tests/bench/bench.c
tests_bench_bench_CFLAGS = $(AM_CFLAGS) $(PNG_CFLAGS) $(JANSSON_CFLAGS)
tests_bench_bench_LDADD = libio.la libcore.la $(PNG_LIBS) $(JANSSON_LIBS)

tests_unit_test_spec_SOURCES = tests/unit/test_spec.c tests/unit/testutil.h
tests_unit_test_separate_SOURCES = tests/unit/test_separate.c tests/unit/testutil.h
tests_unit_test_lighting_SOURCES = tests/unit/test_lighting.c tests/unit/testutil.h
tests_unit_test_litsphere_SOURCES = tests/unit/test_litsphere.c tests/unit/testutil.h
tests_unit_test_kmeans_SOURCES = tests/unit/test_kmeans.c tests/unit/testutil.h
tests_unit_test_edits_SOURCES = tests/unit/test_edits.c tests/unit/testutil.h
tests_unit_test_styleblit_SOURCES = tests/unit/test_styleblit.c tests/unit/testutil.h
tests_unit_test_plan_SOURCES = tests/unit/test_plan.c tests/unit/testutil.h
tests_unit_test_sample_SOURCES = tests/unit/test_sample.c tests/unit/testutil.h
tests_unit_test_png_SOURCES = tests/unit/test_png.c tests/unit/testutil.h
tests_unit_test_job_SOURCES = tests/unit/test_job.c tests/unit/testutil.h
tests_unit_test_spec_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_separate_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_lighting_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_litsphere_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_kmeans_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_edits_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_styleblit_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_plan_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_sample_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_png_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_job_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_spec_LDADD = $(TEST_LIBS)
tests_unit_test_separate_LDADD = $(TEST_LIBS)
tests_unit_test_lighting_LDADD = $(TEST_LIBS)
tests_unit_test_litsphere_LDADD = $(TEST_LIBS)
tests_unit_test_kmeans_LDADD = $(TEST_LIBS)
tests_unit_test_edits_LDADD = $(TEST_LIBS)
tests_unit_test_styleblit_LDADD = $(TEST_LIBS)
tests_unit_test_plan_LDADD = $(TEST_LIBS)
tests_unit_test_sample_LDADD = $(TEST_LIBS)
tests_unit_test_png_LDADD = $(TEST_LIBS)
tests_unit_test_job_LDADD = $(TEST_LIBS)

cli_tests = tests/cli/test_cli.sh

TESTS = $(cli_tests)
if HAVE_CMOCKA
TESTS += $(unit_tests)
endif
AM_TESTS_ENVIRONMENT = \
	LITBLIT=$(abs_top_builddir)/litblit; export LITBLIT; \
	top_srcdir=$(abs_top_srcdir); export top_srcdir;

EXTRA_DIST = $(cli_tests) README.md etc www systemd

bench: tests/bench/bench$(EXEEXT)
	./tests/bench/bench$(EXEEXT) $(BENCH_ARGS)
.PHONY: bench
