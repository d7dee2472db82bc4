# tests/soak: the daemon under concurrent submits, polls, event streams,
# downloads and cancels for 60 s (LB_SOAK_SECONDS), then job states, frame
# bytes against the CLI, RSS, fds and threads checked (issue 6). Its load
# is its own: it runs after the parallel tests (alone_tests, Makefile.am).
soak_tests = tests/soak/run.sh
alone_tests += $(soak_tests)
EXTRA_DIST += $(soak_tests) tests/soak/soak.py
