# tests/fuzz: libFuzzer targets and their corpora (issue 6). Each fuzz_X
# is a check program: built by make check, not by make. Without
# --enable-fuzzing it links replay.c, a main that runs the target once on
# every file of tests/fuzz/corpus/X/ (tests/fuzz/replay.sh does that in
# make check); with --enable-fuzzing (CC=clang) it links libFuzzer's main
# instead ($(FUZZ_LDFLAGS)). tests/fuzz/README.md: how to run them.

fuzz_targets = tests/fuzz/fuzz_png tests/fuzz/fuzz_exr tests/fuzz/fuzz_job \
	tests/fuzz/fuzz_http tests/fuzz/fuzz_multipart
check_PROGRAMS += $(fuzz_targets)
fuzz_tests = tests/fuzz/replay.sh
full_tests += $(fuzz_tests)

if FUZZING
fuzz_main =
else
fuzz_main = tests/fuzz/replay.c
endif
fuzz_common = tests/fuzz/fuzz.h tests/fuzz/fuzz_util.c tests/fuzz/fuzz_util.h \
	$(fuzz_main)
fuzz_daemon = tests/fuzz/fuzz_daemon.c tests/fuzz/fuzz_daemon.h

FUZZ_CFLAGS = $(AM_CFLAGS) $(PNG_CFLAGS) $(JANSSON_CFLAGS)
FUZZ_LIBS = libio.la libcore.la $(PNG_LIBS) $(EXR_LIBS) $(JANSSON_LIBS) $(ANIM_LIBS)
FUZZ_SERVER_CFLAGS = $(FUZZ_CFLAGS) $(SERVER_CFLAGS)
FUZZ_SERVER_LIBS = libserver.la $(FUZZ_LIBS) $(SERVER_LIBS)

tests_fuzz_fuzz_png_SOURCES = tests/fuzz/fuzz_png.c $(fuzz_common)
tests_fuzz_fuzz_png_CFLAGS = $(FUZZ_CFLAGS)
tests_fuzz_fuzz_png_LDFLAGS = $(FUZZ_LDFLAGS)
tests_fuzz_fuzz_png_LDADD = $(FUZZ_LIBS)

tests_fuzz_fuzz_exr_SOURCES = tests/fuzz/fuzz_exr.c $(fuzz_common)
tests_fuzz_fuzz_exr_CFLAGS = $(FUZZ_CFLAGS) $(EXR_CFLAGS)
tests_fuzz_fuzz_exr_LDFLAGS = $(FUZZ_LDFLAGS)
tests_fuzz_fuzz_exr_LDADD = $(FUZZ_LIBS)

# the CLI's resolver (src/cli/inputs.c) and the daemon's store
tests_fuzz_fuzz_job_SOURCES = tests/fuzz/fuzz_job.c src/cli/inputs.c \
	$(fuzz_common)
tests_fuzz_fuzz_job_CFLAGS = $(FUZZ_SERVER_CFLAGS)
tests_fuzz_fuzz_job_LDFLAGS = $(FUZZ_LDFLAGS)
tests_fuzz_fuzz_job_LDADD = $(FUZZ_SERVER_LIBS)

tests_fuzz_fuzz_http_SOURCES = tests/fuzz/fuzz_http.c $(fuzz_daemon) \
	$(fuzz_common)
tests_fuzz_fuzz_http_CFLAGS = $(FUZZ_SERVER_CFLAGS)
tests_fuzz_fuzz_http_LDFLAGS = $(FUZZ_LDFLAGS)
tests_fuzz_fuzz_http_LDADD = $(FUZZ_SERVER_LIBS)

tests_fuzz_fuzz_multipart_SOURCES = tests/fuzz/fuzz_multipart.c \
	$(fuzz_daemon) $(fuzz_common)
tests_fuzz_fuzz_multipart_CFLAGS = $(FUZZ_SERVER_CFLAGS)
tests_fuzz_fuzz_multipart_LDFLAGS = $(FUZZ_LDFLAGS)
tests_fuzz_fuzz_multipart_LDADD = $(FUZZ_SERVER_LIBS)

# the corpora (folders are copied whole), dictionaries, the seed generator
EXTRA_DIST += tests/fuzz/replay.sh tests/fuzz/README.md tests/fuzz/seed.py \
	tests/fuzz/seed_exr.sh \
	tests/fuzz/corpus tests/fuzz/png.dict tests/fuzz/job.dict \
	tests/fuzz/http.dict tests/fuzz/multipart.dict
