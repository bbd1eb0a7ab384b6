/* A small deterministic PRNG for backends (splitmix64 seeding xoshiro256**), header-only and
   C11/C++17, so a seed gives the same lamp on every machine and no libc rand() state is shared. */
#ifndef LAVALAMP_PRNG_H
#define LAVALAMP_PRNG_H

#include <stdint.h>

typedef struct lava_prng { uint64_t s[4]; } lava_prng;

/* One splitmix64 step: also a good 64-bit hash of a counter. */
static inline uint64_t lava_prng_splitmix(uint64_t *x)
{
    uint64_t z = (*x += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

/* Uniform double in [0, 1) from one splitmix64 step of *x: a generator whose whole state is
   one counter, for a stream too small to want xoshiro's (box2d's jitter and agitation). */
static inline double lava_prng_splitmix_uniform(uint64_t *x)
{
    return (double)(lava_prng_splitmix(x) >> 11) * 0x1.0p-53;
}

/* Seeds the generator; every seed (0 included) gives a valid, distinct state. */
static inline void lava_prng_seed(lava_prng *r, uint64_t seed)
{
    for (int i = 0; i < 4; i++)
        r->s[i] = lava_prng_splitmix(&seed);
}

static inline uint64_t lava_prng_rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

/* Next 64 random bits (xoshiro256**). */
static inline uint64_t lava_prng_next(lava_prng *r)
{
    uint64_t *s = r->s;
    uint64_t result = lava_prng_rotl(s[1] * 5, 7) * 9;
    uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = lava_prng_rotl(s[3], 45);
    return result;
}

/* Uniform double in [0, 1). */
static inline double lava_prng_uniform(lava_prng *r)
{
    return (double)(lava_prng_next(r) >> 11) * 0x1.0p-53;
}

#endif
