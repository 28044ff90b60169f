/* The MPC's QP by DAQP (mpc_qp.h). */
#include "mpc_qp.h"

#include "api.h"

int cosim_qp_solve(int n, int m, double *hessian, double *gradient, double *rows, double *upper, double *lower,
                   int *sense, int iteration_limit, double time_limit, CosimArena *arena, double *w, int *iterations) {
    DAQPProblem problem;
    DAQPSettings settings;
    DAQPResult result;
    problem.n = n;
    problem.m = n + m; /* the bounds count as constraints */
    problem.ms = n;    /* the first n are simple bounds */
    problem.H = hessian;
    problem.f = gradient;
    problem.A = m > 0 ? rows : 0;
    problem.bupper = upper;
    problem.blower = lower;
    problem.sense = sense;
    problem.break_points = 0;
    problem.nh = 0;
    problem.problem_type = 0;
    daqp_default_settings(&settings);
    if (iteration_limit > 0) settings.iter_limit = iteration_limit;
    settings.time_limit = time_limit;
    result.x = w;
    result.lam = 0;
    result.iter = 0;
    cosim_arena_use(arena);
    daqp_quadprog(&result, &problem, &settings);
    cosim_arena_use(NULL);
    *iterations = result.iter;
    return result.exitflag;
}
