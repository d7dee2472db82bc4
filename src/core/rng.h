/* Deterministic, stateless random numbers: every random choice is a hash of
 * the job's seed and the choice's own coordinates, so results do not depend
 * on evaluation order, thread count or frame range. */
#ifndef LB_RNG_H
#define LB_RNG_H

#include <stdint.h>

/* splitmix64 finaliser: a bijective 64-bit mix. */
static inline uint64_t
lb_mix64(uint64_t z)
{
	z += 0x9e3779b97f4a7c15ull;
	z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
	z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
	return z ^ (z >> 31);
}

/* Hash of a seed and up to three integer coordinates. */
static inline uint64_t
lb_hash4(uint64_t seed, uint64_t a, uint64_t b, uint64_t c)
{
	return lb_mix64(lb_mix64(lb_mix64(lb_mix64(seed) ^ a) ^ b) ^ c);
}

/* Uniform double in [0, 1) from 53 bits of a hash. */
static inline double
lb_unit(uint64_t h)
{
	return (double)(h >> 11) * (1.0 / 9007199254740992.0);
}

#endif
