# tests/fault: fault-injection tests of litblitd (issue 6), each a program
# against the real daemon on loopback: a full disk and a read-only state dir
# (a tmpfs in a private mount namespace), a worker failing mid-frame (the
# LD_PRELOAD shim below), clients that disconnect mid-upload, mid-download
# and mid-stream, slow clients, thousands of idle connections.
fault_tests = \
	tests/fault/test_disk_full.py \
	tests/fault/test_readonly.py \
	tests/fault/test_worker.py \
	tests/fault/test_disconnect.py \
	tests/fault/test_slow.py \
	tests/fault/test_idle.py
full_tests += $(fault_tests)
EXTRA_DIST += $(fault_tests) tests/fault/faultkit.py

# The shim test_worker.py preloads into the daemon (failing allocations and
# frame writes on demand): a check program linked by $(CC) -shared, not
# by libtool (a preloaded shim needs no libtool archive, soname or
# install): built by make check, removed by make clean.
check_PROGRAMS += tests/fault/libfaultshim.so
tests_fault_libfaultshim_so_SOURCES = tests/fault/shim.c
tests_fault_libfaultshim_so_CFLAGS = $(AM_CFLAGS) -fPIC
tests_fault_libfaultshim_so_LINK = $(CCLD) $(tests_fault_libfaultshim_so_CFLAGS) \
	$(CFLAGS) -shared $(LDFLAGS) -o $@
AM_TESTS_ENVIRONMENT += \
	LBFAULT_SHIM=$(abs_top_builddir)/tests/fault/libfaultshim.so; \
	export LBFAULT_SHIM;
