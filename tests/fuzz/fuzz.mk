# tests/fuzz: filled in by issue 6
