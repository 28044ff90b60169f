/* One QP of the MPC about a nominal trajectory, built and solved in C (cosim.mpc.controller.QpStage states it):
 * the model linearised at x_0 = x0, x_1^nom..x_N^nom by the CasADi-generated function ``linear``, discretised
 * exactly over the latency (the first interval) and the sample time, the tensions eliminated through the taut
 * tethers, the states condensed out, the cost and the rows assembled (mpc_numerics.h), and the QP solved by
 * DAQP with the rows near a bound first, all rows if the solution breaks one left out, and, where allowed,
 * all rows with the tension rows soft. Row-major arrays; no allocation (the workspace of
 * cosim_stage_work_size). */
#ifndef COSIM_MPC_STAGE_H
#define COSIM_MPC_STAGE_H

#include <stddef.h>

#include "mpc_numerics.h"

/* A function in CasADi's calling convention (its generated C, or a host's callback): 0 on success. */
typedef int (*CosimEval)(const double **arg, double **res, long long *iw, double *w, int mem);

typedef struct {
    CosimEval eval;
    int n_arg, n_res, n_iw, n_w; /* its work sizes (the generated *_work) */
} CosimFunction;

/* What does not change from sample to sample. */
typedef struct {
    int N, nx, nt, ny, split;    /* horizon, optimised states, tethers (= robots), outputs, the batched rows */
    double sample_time, latency; /* [s] */
    const double *params;        /* p of the model functions */
    /* linear (x, u, wind, p) -> ([A, B, c]', y, (dy/dx)', K, (dK/dx)') of dx/dt = A x + B u + c (dense) */
    CosimFunction linear;
    const double *compliance;    /* nt [m^2/N]; any nonzero: more than three tethers share the load */
    double tether_length, tether_stiffness, length_band; /* [m], [N/m], the plausible band of a measured length */
    const double *output_weights, *tension_weights;      /* ny, nt */
    const double *accel_hessian, *accel_gradient_map;    /* nf x nf, nf x 2 nt */
    double a_max;                                        /* [m/s^2] */
    const int *speed_index, *position_index;             /* 2 nt each, into the optimised states */
} CosimStageModel;

/* One sample's data. */
typedef struct {
    const double *x0, *u_nom, *x_nom; /* nx, N x nu, N x nx */
    const double *shooting;           /* N x nx: F(x_k, u_k) (nmpc), or NULL (ltv: the exact affine term) */
    int rolled_out;                   /* 1: x_nom is the shooting of u_nom from x0 (cosim_sqp_solve's first gaps
                                       * are zero: not shot again) */
    const double *wind, *refs, *t_prev, *committed; /* 3, N x ny, nt, 2 nt */
    const unsigned char *stopped;     /* nt: robots found stopped (cosim.mpc.stall) */
    const double *state_rows, *state_targets; /* ns x nx, ns */
    int ns;
    CosimRowLimits limits;
    double damping;                   /* Levenberg-Marquardt weight (0: none) */
    /* carried from call to call within a sample: the squared lengths the taut rows hold, set at the first */
    double *lengths_sq;               /* nt */
    int have_lengths, plausible;
    /* the zero-order holds' balancing, carried from sample to sample (cosim_zoh) */
    double *first_scale, *scale;      /* split each */
    int first_scaled, scaled;
    double deadline;                  /* [s] of cosim_clock: no QP runs past it (0: none) */
} CosimStageInput;

typedef struct {
    double *u, *x, *transitions;      /* out: N x 3 nt, N x nx, and the first two dx_{k+1}/dx_k (min(N, 2) x nx x nx,
                                       * tensions eliminated: what the observer needs) */
    int flag, iterations;             /* DAQP's on the rows near a bound */
    int all_rows, all_flag, all_iterations;     /* re-solved with every row */
    int softened, retry_flag, retry_iterations; /* re-solved with the tension rows soft */
    int solved;                       /* 1: u, x hold the plan */
    int out_of_time;                  /* a QP stopped at the deadline (or was not started: it had passed) */
    int heap_allocations;             /* DAQP allocations that did not fit its arena (mpc_arena.h; 0 expected) */
} CosimStageResult;

size_t cosim_stage_work_size(const CosimStageModel *model, int ns);

/* A monotonic clock [s] (the deadlines'). */
double cosim_clock(void);

/* 0 (result->solved tells whether a plan was found), COSIM_SINGULAR (a singular system: no plan), or
 * another nonzero status (a model function failed, or sizes out of range). */
int cosim_stage_solve(const CosimStageModel *model, CosimStageInput *in, CosimStageResult *result, double *work);

/* The nmpc formulation: sequential quadratic programming on the multiple-shooting NLP (cosim.mpc.controller,
 * MpcController._sqp). The shooting over an interval dt is ``substeps`` RK4 steps of dt / substeps. */
typedef struct {
    CosimFunction shoot;        /* (x, u, wind, h, p) -> one RK4 step of h [s] */
    int substeps;               /* RK4 steps per interval (cosim_shoot) */
    int max_iterations;         /* >= 1 (1: a real-time iteration) */
    double defect_tolerance;    /* the largest shooting gap of a converged solution */
    double step_damping;        /* the proximal weight after a step that widened the gaps (0: none) */
} CosimSqpSettings;

typedef struct {
    int iterations, converged;
    int out_of_time;            /* the deadline stopped the iterations */
    int heap_allocations;       /* over every QP (CosimStageResult) */
    double gap;                 /* the largest shooting gap |F(x_k, u_k) - x_{k+1}| of the last iterate */
} CosimSqpResult;

size_t cosim_sqp_work_size(const CosimStageModel *model, const CosimSqpSettings *sqp, int ns);

/* The shooting of x (nx) under u over dt [s]: sqp->substeps RK4 steps into next (nx), through ``between``
 * (nx; neither is x); the generated function's arg, res, iw and w given. 0, or nonzero when it failed. */
int cosim_shoot(const CosimStageModel *model, const CosimSqpSettings *sqp, const double *x, const double *u,
                const double *wind, double dt, double *next, double *between, const double **arg, double **res,
                long long *iw, double *w);

/* QP steps about the latest iterate (u_nom N x nu, x_nom N x nx, both in/out) until the largest shooting gap is
 * below defect_tolerance or max_iterations or in->deadline: after a step that widened the largest gap, the next ones are damped
 * by step_damping (ten times more after each further widening, a tenth after each narrowing, none below a
 * hundredth). ``in->shooting`` is the workspace's. result->solved 0: a QP had no solution (the iterate is the
 * last one that had). Returns as cosim_stage_solve. */
int cosim_sqp_solve(const CosimStageModel *model, const CosimSqpSettings *sqp, CosimStageInput *in, double *u_nom,
                    double *x_nom, CosimStageResult *result, CosimSqpResult *progress, double *work);

#endif
