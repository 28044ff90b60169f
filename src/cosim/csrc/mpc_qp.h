/* The MPC's QP solved by DAQP (csrc/daqp, version in its README.md):
 *     min 0.5 w'Hw + f'w  subject to  lower <= [w; A w] <= upper
 * with n variables, the first n entries of lower and upper their bounds, then m general rows A (m x n,
 * row-major); sense (n + m) is DAQP's per-constraint flag (0 inequality, 5 equality, 8 soft; DAQP may change
 * it while solving). Returns DAQP's exit flag (1 optimal, 2 optimal with soft constraints violated; < 0 failure),
 * w (n) and the iteration count. DAQP's default settings, except ``iteration_limit`` (> 0) and ``time_limit``
 * [s] (0: none). DAQP's allocations come from ``arena`` (NULL: the heap; mpc_arena.h). */
#ifndef COSIM_MPC_QP_H
#define COSIM_MPC_QP_H

#include "mpc_arena.h"

/* DAQP's exit flag when it stopped at its time limit. */
#define COSIM_QP_TIME_LIMIT (-7)

int cosim_qp_solve(int n, int m, double *hessian, double *gradient, double *rows, double *upper, double *lower,
                   int *sense, int iteration_limit, double time_limit, CosimArena *arena, double *w, int *iterations);

#endif
