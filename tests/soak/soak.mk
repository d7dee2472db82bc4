# tests/soak: the daemon under concurrent submits, polls, event streams,
# downloads and cancels for 60 s (LB_SOAK_SECONDS), then job states, frame
# bytes against the CLI, RSS, fds and threads checked (issue 6).
soak_tests = tests/soak/run.sh
TESTS += $(soak_tests)
EXTRA_DIST += $(soak_tests) tests/soak/soak.py
