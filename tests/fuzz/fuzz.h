/* The libFuzzer entry points every fuzz_* target defines, and what the
 * targets share: with --enable-fuzzing libFuzzer's main calls them, without
 * it tests/fuzz/replay.c does, once per corpus file. */
#ifndef LB_FUZZ_H
#define LB_FUZZ_H

#include <stddef.h>
#include <stdint.h>

/* One input. Returns 0; a broken invariant is abort(), which libFuzzer
 * (and replay.c, by dying) reports with the input that caused it. */
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* Optional one-time set-up before the first input (a target that has none
 * does not define it; replay.c calls it when it is there). */
int LLVMFuzzerInitialize(int *argc, char ***argv) __attribute__((weak));

/* Print "fuzz_X: what" to stderr and abort(): a finding. */
void fz_fail(const char *fmt, ...)
	__attribute__((format(printf, 1, 2), noreturn));

#endif
