# tests/fault: filled in by issue 6
