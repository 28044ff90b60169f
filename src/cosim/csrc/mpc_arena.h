/* DAQP takes its workspace from malloc at every solve (daqp_quadprog), and its sources are kept unchanged
 * (csrc/daqp). Compiled after this header, its malloc, calloc and free are this arena's: memory a caller
 * gives (``cosim_arena_use``, on this thread), bumped and never freed within a solve, reset before the next.
 * An allocation the arena cannot hold falls back to the heap and is counted (``heap_allocations``): a test
 * checks that closed loops make none, so a solve allocates nothing. */
#ifndef COSIM_MPC_ARENA_H
#define COSIM_MPC_ARENA_H

#include <stddef.h>

typedef struct {
    unsigned char *base;
    size_t size, used, high_water; /* bytes */
    int heap_allocations;          /* allocations that did not fit and came from the heap */
} CosimArena;

/* The arena this thread's DAQP allocations come from from now on (NULL: the heap); ``used`` set to 0. */
void cosim_arena_use(CosimArena *arena);
/* An upper bound of DAQP's allocations [bytes] for n variables, m constraints (the n bounds included) of which
 * ``soft`` may be soft (allocate_daqp_workspace, allocate_daqp_ldp and the soft weights of its api.c). */
size_t cosim_arena_bound(int n, int m, int soft);

void *cosim_daqp_malloc(size_t size);
void *cosim_daqp_calloc(size_t count, size_t size);
void cosim_daqp_free(void *pointer);

#endif
