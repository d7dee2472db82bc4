# tests/soak: filled in by issue 6
