/* The arena DAQP allocates from (mpc_arena.h). Compiled before DAQP in one translation unit: the macros at
 * the end send DAQP's malloc, calloc and free here. */
#undef malloc
#undef calloc
#undef free
#include "mpc_arena.h"

#include <stdlib.h>
#include <string.h>

#define ARENA_ALIGNMENT 16
#define ARENA_ALLOCATIONS 64  /* more than DAQP makes in one solve: each may lose an alignment's bytes */
#define ARENA_MARGIN 4096     /* [bytes] */

/* initial-exec: the library needs no __tls_get_addr (the dynamic loader's), only libc and libm */
static __thread CosimArena *current_arena __attribute__((tls_model("initial-exec"))) = NULL;

void cosim_arena_use(CosimArena *arena) {
    current_arena = arena;
    if (arena) arena->used = 0;
}

size_t cosim_arena_bound(int n, int m, int soft) {
    size_t nn = (size_t)n + (size_t)soft, d = sizeof(double), general = (size_t)(m > n ? m - n : 0);
    size_t workspace = 5 * (nn + 1) * d + (nn + 1) * sizeof(int) + (nn + 1) * (nn + 2) / 2 * d +
                       2 * (size_t)n * d + (size_t)n * sizeof(int);
    size_t ldp = 3 * (size_t)m * d + (size_t)n * general * d + general * d + (size_t)m * sizeof(int) +
                 ((size_t)n + 1) * (size_t)n / 2 * d + (size_t)n * d;
    size_t soft_weights = 4 * (size_t)m * d;
    return workspace + ldp + soft_weights + ARENA_ALLOCATIONS * ARENA_ALIGNMENT + ARENA_MARGIN;
}

static int in_arena(const CosimArena *arena, const void *pointer) {
    const unsigned char *p = (const unsigned char *)pointer;
    return arena && p >= arena->base && p < arena->base + arena->size;
}

void *cosim_daqp_malloc(size_t size) {
    CosimArena *arena = current_arena;
    size_t start;
    if (!arena) return malloc(size);
    start = (arena->used + ARENA_ALIGNMENT - 1) / ARENA_ALIGNMENT * ARENA_ALIGNMENT;
    if (start > arena->size || size > arena->size - start) {
        arena->heap_allocations++;
        return malloc(size);
    }
    arena->used = start + size;
    if (arena->used > arena->high_water) arena->high_water = arena->used;
    return arena->base + start;
}

void *cosim_daqp_calloc(size_t count, size_t size) {
    void *pointer;
    if (size && count > (size_t)-1 / size) return NULL;
    pointer = cosim_daqp_malloc(count * size);
    if (pointer) memset(pointer, 0, count * size);
    return pointer;
}

void cosim_daqp_free(void *pointer) {
    if (!in_arena(current_arena, pointer)) free(pointer);
}

/* DAQP, compiled after this file, allocates from the arena. */
#define malloc cosim_daqp_malloc
#define calloc cosim_daqp_calloc
#define free cosim_daqp_free
