#!/bin/sh
# The soak as `make check` runs it: 60 s of load (LB_SOAK_SECONDS to change
# it), then the checks of tests/soak/soak.py. By hand: python3
# tests/soak/soak.py (10 minutes; --help for the options).
exec python3 "${top_srcdir:-.}/tests/soak/soak.py" \
	--seconds "${LB_SOAK_SECONDS:-60}" "$@"
