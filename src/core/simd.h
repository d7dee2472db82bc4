/* LB_SIMD_CLONES: compile a function for AVX2 as well as the baseline and
 * pick one at load time (GCC/clang function multiversioning, x86-64 with
 * ifunc support). For loops the compiler vectorises across independent
 * elements: each element's arithmetic is the same in every clone (no FMA:
 * the build sets -ffp-contract=off and the clone does not enable it), so
 * results are bit-identical whichever clone runs. Empty elsewhere. */
#ifndef LB_SIMD_H
#define LB_SIMD_H

/* ThreadSanitizer instruments the ifunc resolver, which runs before its
 * runtime is up: no clones under it. */
#if defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define LB_TSAN 1
#endif
#endif
#if defined(__SANITIZE_THREAD__)
#define LB_TSAN 1
#endif

#if defined(__x86_64__) && defined(__GNUC__) && defined(__ELF__) && \
	!defined(LB_NO_SIMD_CLONES) && !defined(LB_TSAN)
#define LB_SIMD_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define LB_SIMD_CLONES
#endif

#endif
