/* One sample of the MPC (cosim.mpc.controller's module docstring states the problem): from a measured state to
 * the robots' next accelerations, with everything around the QP: the output offset of the measured payload,
 * the stall monitor (cosim.mpc.stall), lift-off from the ground, the formation and heading the cost holds
 * (cosim.mpc.formation), the static balance of the first sample, the disturbance observer
 * (cosim.mpc.disturbance), the nominal trajectory, the QP or the SQP (mpc_stage.h), and the fallbacks.
 *
 * Everything a later sample depends on is one block of doubles (``cosim_mpc_memory_size``): a host saves and
 * restores a controller by copying it. No allocation: a sample takes a workspace of ``cosim_mpc_work_size``.
 * The status codes are cosim.controller_status's, given at compile time (COSIM_STATUS_*). */
#ifndef COSIM_MPC_CONTROLLER_H
#define COSIM_MPC_CONTROLLER_H

#include <stddef.h>

#include "mpc_stage.h"

#define COSIM_MESSAGE_SIZE 512
#define COSIM_MAX_ROBOTS 64 /* the most robots a controller takes */

/* The controller's settings beyond the QP's (cosim.mpc.controller.MpcSettings; SI units). */
typedef struct {
    double disturbance_gain, disturbance_speed;  /* lambda, v_d [m/s] */
    double disturbance_rcond;                    /* relative singular-value cut-off of the observer's step */
    double liftoff_speed, ground_clearance;      /* [m/s], [m] */
    double min_tension;                          /* [N] */
    double stall_speed;                          /* [m/s] */
    int stall_hold;                              /* 1: hold the payload once a robot is found stopped */
    double max_speed, max_ugv_position;          /* [m/s], [m] */
    double max_payload_horizontal, payload_min_z, payload_max_z; /* [m] */
    double slack_limit_sq;                       /* (L - SLACK_MARGIN)^2 [m^2] of a tether let go slack */
    double slack_ground_force;                   /* [N]: above this the payload's string is slack */
    double rest_rate;                            /* [m/s, rad/s]: every balloon and payload rate below: at rest */
    double runaway;                              /* a nominal rollout departing further than this has run away */
    double min_radius;                           /* [m]: a robot this close to the centroid has no formation row */
    double time_budget;                          /* [s] of wall time for a sample's solve (0: none) */
    /* w / scale of the formation's sideways offsets, the yaw, the yaw rate and the robots' speeds (0: none) */
    double weight_formation, weight_heading, weight_heading_rate, weight_speed;
} CosimMpcSettings;

/* What does not change from sample to sample. The optimised state is the kept entries of the full state, then
 * the n_d disturbances; the balloon and payload (stage.split entries) come first in both. */
typedef struct {
    CosimStageModel stage;
    CosimSqpSettings sqp;           /* its shoot is also the rollout's and the observer's (ltv too) */
    int nmpc;                       /* 1: SQP iterations (nmpc), 0: one QP (ltv) */
    int n_full, n_kept, n_d;
    const int *kept;                /* n_kept: where each optimised state sits in the full state */
    int velocity_start, velocity_count; /* the balloon's and payload's rates dq (their rows of dx/dt: ddq) */
    int balloon_velocity_start;     /* dr_B (3) */
    int yaw_index, yaw_rate_index;  /* psi_B, dpsi_B/dt */
    const int *full_position, *full_velocity; /* 2 n each: x, y and vx, vy of every robot in the full state */
    const char *robot_name_format;  /* printf format of robot i's name (1-based), e.g. "ugv%d" */
    CosimMpcSettings settings;
} CosimMpc;

/* The memory block's parts (``cosim_mpc_memory_bind``); flags are 0.0 or 1.0. */
typedef struct {
    double *have_plan, *plan_u, *plan_x;          /* N x nu, N x nx: the last plan */
    double *committed;                            /* 2 n: the accelerations applying now */
    double *have_tensions, *previous_tensions;    /* n [N] */
    double *first_scaled, *first_scale, *scaled, *scale; /* the zero-order holds' balancing (split each) */
    double *have_formation, *offsets, *heading;   /* n x 2 [m], [rad]: the formation and yaw the cost holds */
    double *estimate;                             /* n_d: the disturbance estimate */
    double *have_expected, *expected;             /* nx: the plan's node next to the next measurement */
    double *have_bridge, *bridge_inputs, *expected_wind; /* nu, 3 */
    double *sensitivity;                          /* split x n_d */
    double *have_velocities, *planned_velocities; /* n x 2 [m/s]: each robot's planned velocity then */
    double *stopped;                              /* n */
    double *have_hold, *hold_point;               /* 3 [m] */
    double *output_offset;                        /* 3 [m]: measured payload less the model's, last sample */
} CosimMpcMemory;

/* One sample's measurement. */
typedef struct {
    const double *state;            /* n_full: the full model state */
    const double *references;       /* N x 3 [m]: the payload's reference at the end of each interval */
    const double *wind;             /* 3 [m/s] */
    const double *payload_position; /* 3 [m], or NULL: not measured */
    double ground_force;            /* [N] */
} CosimMpcMeasurement;

typedef struct {
    double *accelerations;          /* out: n x 3, ax, ay [m/s^2] and alpha = 0 [rad/s^2] */
    int status;                     /* COSIM_STATUS_* */
    int iterations;                 /* QP or SQP iterations */
    int out_of_time;                /* the time budget ended the solve */
    int heap_allocations;           /* the QP solver's allocations that did not fit its arena (0 expected) */
    char message[COSIM_MESSAGE_SIZE];
} CosimMpcResult;

size_t cosim_mpc_memory_size(const CosimMpc *mpc);
void cosim_mpc_memory_bind(const CosimMpc *mpc, double *block, CosimMpcMemory *memory);
size_t cosim_mpc_work_size(const CosimMpc *mpc);

/* One sample: the result, the memory updated. 0, or nonzero when the sizes are out of range. */
int cosim_mpc_sample(const CosimMpc *mpc, double *memory, const CosimMpcMeasurement *measured,
                     CosimMpcResult *result, double *work);

/* The parts a host or a test may call alone (each as the sample does):
 * the tensions [N] (n, at least min_tension) and disturbances (n_d) that hold the balloon and payload still in
 * the full state x (MpcController._static_balance); 0 or a model function's failure. */
int cosim_mpc_static_balance(const CosimMpc *mpc, const double *x, const double *wind, double *tensions,
                             double *disturbance, double *work);
/* The formation and heading of the full state x, held from now on (MpcController.hold_formation). */
void cosim_mpc_hold_formation(const CosimMpc *mpc, double *memory, const double *x);
/* The state cost's weighted rows (at most cosim_mpc_max_state_rows x nx) and targets; their count. */
int cosim_mpc_max_state_rows(const CosimMpc *mpc);
int cosim_mpc_state_cost(const CosimMpc *mpc, const double *memory, double *rows, double *targets);
/* The stall monitor's check (cosim.mpc.stall) of the full state x against the planned velocities: robots whose
 * measured speed falls short of the plan's by more than max(stall_speed, half the plan's) join the stopped; the
 * first found sets the hold point to ``payload`` [m]. */
void cosim_mpc_check_stalls(const CosimMpc *mpc, double *memory, const double *x, const double *payload);
/* The nominal trajectory from the optimised state z0 (MpcController._nominal): u N x nu, x N x nx. */
int cosim_mpc_nominal(const CosimMpc *mpc, const double *memory, const double *z0, const double *t_prev,
                      const double *wind, double *u, double *x, double *work);

/* The QP (ltv) or the SQP (nmpc) of a sample, as the sample runs it after its estimate: from the optimised
 * start z0, the previous tensions t_prev (nt), the QP's references refs (N x ny, the output offset taken off),
 * the wind and the nominal u_nom (N x nu), x_nom (N x nx); the state cost and the stopped robots from memory,
 * whose balancing it updates. Out: u, x (if *solved), the squared lengths the taut rows held (nt), *softened,
 * result's iterations and message. 0 or a C status (COSIM_SINGULAR: a singular system). */
int cosim_mpc_plan(const CosimMpc *mpc, double *memory, const double *z0, const double *t_prev, const double *refs,
                   const double *wind, const double *u_nom, const double *x_nom, double *u, double *x,
                   double *lengths_sq, int *solved, int *softened, CosimMpcResult *result, double *work);

/* The cost's weights (cosim.mpc.controller.MpcSettings: weight / scale of each). */
typedef struct {
    double position, swing_rate, tension_change, accel_change;
} CosimMpcWeights;

/* The QP's constant parts for horizon N and nt robots (na = 2 nt accelerations per interval, nf = (N - 1) na):
 * output_weights (5: W_y of the payload position, then the swing rates), tension_weights (nt), and, with
 * c = accel_change and D the difference (D w)_k = a_k - a_{k-1} over w = a_1..a_{N-1} (a_0 committed),
 * accel_hessian = c^2 D'D (nf x nf) and accel_gradient_map = c^2 D' [I; 0; ...] (nf x na). */
void cosim_mpc_qp_constants(int N, int nt, const CosimMpcWeights *weights, double *output_weights,
                            double *tension_weights, double *accel_hessian, double *accel_gradient_map);
/* e_i [m^2/N] (nt): how much tether i's squared length grows per newton in the taut rows: 0 for at most three
 * tethers (statics fixes their tensions), else 2 L / k (cosim.mpc.prediction.taut_compliance states why). */
void cosim_mpc_compliance(int nt, double length, double stiffness, double *compliance);

/* Minimum-norm least squares: x (n) minimising |A x - b| (A m x n, row-major), singular values below
 * rcond times the largest left out; by one-sided Jacobi. ``work``: cosim_lstsq_work_size doubles. */
size_t cosim_lstsq_work_size(int m, int n);
void cosim_lstsq(int m, int n, const double *a, const double *b, double rcond, double *x, double *work);
/* P = I - A A^+ (m x m): the projector onto what A's columns cannot reach, singular values below rcond times
 * the largest counting as zero. */
void cosim_untaken_projector(int m, int n, const double *a, double rcond, double *p, double *work);

#endif
