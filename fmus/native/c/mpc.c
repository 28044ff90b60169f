/* Mpc.fmu's model (native): the controller of src/cosim/csrc over the FMI layer, with no Python.
 *
 * controller.kind 'ltv' and 'nmpc' run the MPC's sample (csrc/mpc_controller.c) on the generated model
 * functions mpc_linear and mpc_shoot (cosim.mpc.controller.MpcController.model_functions, compiled by CasADi
 * into mpc_generated.c); 'baseline' the PD law (csrc/baseline.c). The sampling is the Python core's
 * (cosim.fmi.controller_component): a sample every mpc.sample_time T_s from the first doStep, the
 * communication step h fixed and dividing T_s, the command published at the end of the step, or, with
 * timing.compute_time 'measured' or 'budget', n = max(1, ceil(d / h)) steps later (status late when that is
 * after the next sample was due); the MPC models that delay, at most T_s. Each change of status other than
 * ok is logged once as a warning.
 *
 * State (N_STATE doubles): the controller's memory block (csrc/mpc_controller.h; sized for MAX_HORIZON), then
 * the sampling's scalars and the published and pending commands. What is derived from the parameters (the
 * controller's constant part, its workspace, the waypoints) is built once at setup (model_private).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "baseline.h"
#include "cosim_fmu.h"
#include "mpc_controller.h"
#include "mpc_generated.h"
#include "waypoints.h"

#define NT N_ROBOTS
#define NU (3 * N_ROBOTS)
#define NX (N_KEPT + N_D)

enum { S_MEMORY = 0, S_HAS_NEXT = MEMORY_DOUBLES, S_NEXT_SAMPLE, S_HAS_LATENCY, S_LATENCY, S_TOLD_LATENCY,
       S_LAST_STEPS, S_PENDING, S_PENDING_AT, S_PENDING_T, S_PENDING_STATUS, S_PENDING_COMMAND,
       S_PENDING_ESTIMATE = S_PENDING_COMMAND + NU, S_COMMAND = S_PENDING_ESTIMATE + N_D, S_ESTIMATE = S_COMMAND + NU,
       S_STATUS = S_ESTIMATE + N_D, S_SOLVE_TIME, S_WARNED, S_WARNED_STATUS, S_REFERENCE, S_END = S_REFERENCE + 3 };

typedef char state_fits_in_n_state[S_END <= N_STATE ? 1 : -1];

/* The string parameters' choices and their indices (KIND_*, TIMING_*, STALL_*, SOLVER_*) come from the Python
   lists, written once there (fmus/native/models.py, choice_constants). */

static const int KEPT[N_KEPT] = KEPT_INDICES;
static const int FULL_POSITION[2 * NT] = FULL_POSITION_INDICES;
static const int FULL_VELOCITY[2 * NT] = FULL_VELOCITY_INDICES;
static const int SPEED_INDEX[2 * NT] = SPEED_INDICES;
static const int POSITION_INDEX[2 * NT] = POSITION_INDICES;

typedef struct {
    int kind, timing, stall; /* indices into KIND_CHOICES, TIMING_CHOICES, STALL_CHOICES */
    CosimMpc mpc;
    CosimBaselineGains gains;
    double params[N_P], compliance[NT], output_weights[5], tension_weights[NT];
    double *accel_hessian, *accel_gradient_map, *work;
    int rows;                          /* waypoints */
    double *times, *positions;         /* rows, rows x 3 */
    char warned[COSIM_MESSAGE_SIZE];   /* the message last warned of (with S_WARNED_STATUS) */
    char pending[COSIM_MESSAGE_SIZE];  /* the pending command's message */
} Controller;

static double real(const Instance *instance, unsigned int index) { return instance->data.reals[index]; }
static double *state(Instance *instance) { return instance->data.state; }
static Controller *controller(const Instance *instance) { return (Controller *)instance->model_private; }

/* -- the waypoints: rows "t x y z" (csrc/waypoints.c, which cosim.reference calls too) ------------------------ */

static void log_waypoint_problem(void *instance, const char *message) {
    cosim_log((Instance *)instance, fmi2Error, "%s", message);
}

/* Parse reference.waypoints into c (allocated); the number of problems logged. */
static int parse_waypoints(Instance *instance, Controller *c) {
    const char *text = instance->data.strings[S_REFERENCE_WAYPOINTS];
    int capacity = cosim_waypoint_capacity(text);
    c->times = (double *)cosim_allocate(instance, sizeof(double) * (size_t)capacity);
    c->positions = (double *)cosim_allocate(instance, sizeof(double) * 3 * (size_t)capacity);
    if (!c->times || !c->positions) {
        cosim_log(instance, fmi2Error, "reference.waypoints: out of memory for %d rows", capacity);
        return 1;
    }
    return cosim_parse_waypoints(text, "reference.waypoints", c->times, c->positions, capacity, &c->rows,
                                 log_waypoint_problem, instance);
}

/* The reference [m] at time t: the last row at or before t (the first before it). */
static const double *waypoint_at(const Controller *c, double t) {
    return c->positions + 3 * cosim_waypoint_index(c->times, c->rows, t);
}

/* -- the references the tethers and the workspace allow (cosim.mpc.reach states the rules) ------------------ */

/* The refusals (logged as errors; their count) and the warnings of every waypoint. */
static int check_reach(Instance *instance, const Controller *c) {
    double geometry[2], length = real(instance, R_TETHER_LENGTH), workspace = real(instance, R_MPC_MAX_UGV_POSITION);
    double horizontal = real(instance, R_MPC_MAX_PAYLOAD_HORIZONTAL), low = real(instance, R_MPC_PAYLOAD_MIN_Z);
    double high = real(instance, R_MPC_PAYLOAD_MAX_Z), top, pi = acos(-1.0);
    const double *arg[1];
    double *res[2];
    int k, refusals = 0;
    arg[0] = c->params;
    res[0] = geometry;
    res[1] = geometry + 1;
    call_mpc_geometry(arg, res); /* h - z_P and R cos e */
    top = length - geometry[0];
    for (k = 0; k < c->rows; k++) {
        const double *r = c->positions + 3 * k;
        double reach = fmax(fabs(r[0]), fabs(r[1])), elevation, rho, height;
        char row[256];
        snprintf(row, sizeof row, "reference.waypoints row %d (t = %g s, payload at %g, %g, %g m)", k + 1, c->times[k],
                 r[0], r[1], r[2]);
        if (r[2] > top) {
            cosim_log(instance, fmi2Error, "%s: above the highest the tethers reach, %.3f m (tether.length %g m less the "
                      "string, the balloon's radius and its anchors' height)", row, top, length);
            refusals++;
            continue;
        }
        if (!(low <= r[2] && r[2] <= high) || reach > horizontal) {
            cosim_log(instance, fmi2Error, "%s: outside the MPC's payload box (|x|, |y| <= %g m, %g <= z <= %g m)", row,
                      horizontal, low, high);
            refusals++;
            continue;
        }
        height = r[2] + geometry[0];
        elevation = asin(fmin(height / length, 1.0));
        if (elevation > STEEP_TETHER_DEG * pi / 180.0)
            cosim_log(instance, fmi2Warning, "%s: the tethers stand at %.0f deg, steeper than %.0f deg: they hold the "
                      "balloon sideways only weakly", row, elevation * 180.0 / pi, STEEP_TETHER_DEG);
        rho = sqrt(fmax(length * length - height * height, 0.0)) + geometry[1];
        if (reach + rho * cos(pi / NT) > workspace) {
            cosim_log(instance, fmi2Error, "%s: the robots' ring (radius %.2f m) leaves the workspace |x|, |y| <= %g m "
                      "(mpc.max_ugv_position)", row, rho, workspace);
            refusals++;
        } else if (reach + rho > workspace) {
            cosim_log(instance, fmi2Warning, "%s: a robot of the ring (radius %.2f m) may leave the workspace |x|, |y| "
                      "<= %g m (mpc.max_ugv_position), as the formation is turned", row, rho, workspace);
        }
    }
    return refusals;
}

/* -- the parameters ------------------------------------------------------------------------------------------ */

/* The index of ``value`` among the ``count`` words, or -1 with a logged problem naming what is allowed. */
static int choice(Instance *instance, const char *name, const char *value, const char *const *words, int count) {
    char allowed[256] = "";
    size_t used = 0;
    int k;
    for (k = 0; k < count; k++) {
        if (strcmp(value, words[k]) == 0) return k;
        used += (size_t)snprintf(allowed + used, sizeof allowed - used, "%s%s", k ? ", " : "", words[k]);
    }
    cosim_log(instance, fmi2Error, "%s = '%s': allowed: %s", name, value, allowed);
    return -1;
}

static int integer_at_least_one(Instance *instance, const char *name, int value) {
    if (value >= 1) return 0;
    cosim_log(instance, fmi2Error, "%s = %d: must be an integer >= 1", name, value);
    return 1;
}

/* The choices and the checks beyond the declared ranges (cosim.mpc.controller.MpcSettings and the kinds'). */
static int check_parameters(Instance *instance, Controller *c) {
    static const char *const kinds[] = KIND_CHOICES, *const timings[] = TIMING_CHOICES;
    static const char *const responses[] = STALL_CHOICES, *const solvers[] = SOLVER_CHOICES;
    int problems = 0, horizon = instance->data.integers[I_MPC_HORIZON];
    c->kind = choice(instance, "controller.kind", instance->data.strings[S_CONTROLLER_KIND], kinds, KIND_COUNT);
    c->timing = choice(instance, "timing.compute_time", instance->data.strings[S_TIMING_COMPUTE_TIME], timings,
                       TIMING_COUNT);
    problems += (c->kind < 0) + (c->timing < 0);
    c->stall = choice(instance, "mpc.stall_response", instance->data.strings[S_MPC_STALL_RESPONSE], responses,
                      STALL_COUNT);
    problems += c->stall < 0;
    problems += choice(instance, "mpc.qp_solver", instance->data.strings[S_MPC_QP_SOLVER], solvers, SOLVER_COUNT) < 0;
    problems += integer_at_least_one(instance, "mpc.horizon", horizon);
    problems += integer_at_least_one(instance, "mpc.substeps", instance->data.integers[I_MPC_SUBSTEPS]);
    problems += integer_at_least_one(instance, "mpc.max_iterations", instance->data.integers[I_MPC_MAX_ITERATIONS]);
    if (horizon > MAX_HORIZON) {
        cosim_log(instance, fmi2Error, "mpc.horizon = %d: at most %d in this build", horizon, MAX_HORIZON);
        problems++;
    }
    if (!(real(instance, R_MPC_PAYLOAD_MIN_Z) < real(instance, R_MPC_PAYLOAD_MAX_Z))) {
        cosim_log(instance, fmi2Error, "mpc.payload_min_z = %g, payload_max_z = %g: the lowest height must be below "
                  "the highest", real(instance, R_MPC_PAYLOAD_MIN_Z), real(instance, R_MPC_PAYLOAD_MAX_Z));
        problems++;
    }
    return problems;
}

static CosimFunction casadi_function(CosimEval eval, int (*work)(casadi_int *, casadi_int *, casadi_int *,
                                                                 casadi_int *)) {
    CosimFunction f;
    casadi_int n_arg, n_res, n_iw, n_w;
    work(&n_arg, &n_res, &n_iw, &n_w);
    f.eval = eval;
    f.n_arg = (int)n_arg;
    f.n_res = (int)n_res;
    f.n_iw = (int)n_iw;
    f.n_w = (int)n_w;
    return f;
}

/* CasADi's generated signature, whose integer type is casadi_int (int here), as CosimEval's long long. */
static int linear_eval(const double **arg, double **res, long long *iw, double *w, int mem) {
    return mpc_linear(arg, res, (casadi_int *)iw, w, mem);
}
static int shoot_eval(const double **arg, double **res, long long *iw, double *w, int mem) {
    return mpc_shoot(arg, res, (casadi_int *)iw, w, mem);
}

/* The controller's constant part from the parameters (cosim.mpc.controller.MpcController's). */
static int build_mpc(Instance *instance, Controller *c) {
    CosimMpc *m = &c->mpc;
    CosimStageModel *s = &m->stage;
    CosimMpcSettings *g = &m->settings;
    CosimMpcWeights weights;
    int N = instance->data.integers[I_MPC_HORIZON], nf = (N - 1) * 2 * NT;
    double payload_weight = real(instance, R_PAYLOAD_MASS) * real(instance, R_ENV_G);
    cosim_gather(instance, P_INDEX, N_P, c->params, 0);
    memset(m, 0, sizeof *m);
    s->N = N;
    s->nx = NX;
    s->nt = NT;
    s->ny = 5;
    s->split = SPLIT;
    s->sample_time = real(instance, R_MPC_SAMPLE_TIME);
    s->latency = s->sample_time; /* until the first step tells the communication step */
    s->params = c->params;
    s->linear = casadi_function(linear_eval, mpc_linear_work);
    cosim_mpc_compliance(NT, real(instance, R_TETHER_LENGTH), real(instance, R_TETHER_STIFFNESS), c->compliance);
    s->compliance = c->compliance;
    s->tether_length = real(instance, R_TETHER_LENGTH);
    s->tether_stiffness = real(instance, R_TETHER_STIFFNESS);
    s->length_band = LENGTH_BAND;
    weights.position = real(instance, R_MPC_WEIGHT_POSITION) / real(instance, R_MPC_POSITION_SCALE);
    weights.swing_rate = real(instance, R_MPC_WEIGHT_SWING_RATE) / real(instance, R_MPC_SWING_RATE_SCALE);
    weights.tension_change = real(instance, R_MPC_WEIGHT_TENSION_CHANGE) / real(instance, R_MPC_TENSION_SCALE);
    weights.accel_change = real(instance, R_MPC_WEIGHT_ACCEL_CHANGE) / real(instance, R_MPC_ACCEL_SCALE);
    c->accel_hessian = (double *)cosim_allocate(instance, sizeof(double) * ((size_t)nf * nf + 1));
    c->accel_gradient_map = (double *)cosim_allocate(instance, sizeof(double) * ((size_t)nf * 2 * NT + 1));
    if (!c->accel_hessian || !c->accel_gradient_map) return 1;
    cosim_mpc_qp_constants(N, NT, &weights, c->output_weights, c->tension_weights, c->accel_hessian,
                           c->accel_gradient_map);
    s->output_weights = c->output_weights;
    s->tension_weights = c->tension_weights;
    s->accel_hessian = c->accel_hessian;
    s->accel_gradient_map = c->accel_gradient_map;
    s->a_max = real(instance, R_A_MAX);
    s->speed_index = SPEED_INDEX;
    s->position_index = POSITION_INDEX;
    m->sqp.shoot = casadi_function(shoot_eval, mpc_shoot_work);
    m->sqp.substeps = instance->data.integers[I_MPC_SUBSTEPS];
    m->sqp.max_iterations = instance->data.integers[I_MPC_MAX_ITERATIONS];
    m->sqp.defect_tolerance = real(instance, R_MPC_DEFECT_TOLERANCE);
    m->sqp.step_damping = real(instance, R_MPC_STEP_DAMPING);
    m->nmpc = c->kind == KIND_NMPC;
    m->n_full = N_FULL;
    m->n_kept = N_KEPT;
    m->n_d = N_D;
    m->kept = KEPT;
    m->velocity_start = VELOCITY_START;
    m->velocity_count = VELOCITY_COUNT;
    m->balloon_velocity_start = BALLOON_VELOCITY_START;
    m->yaw_index = YAW_INDEX;
    m->yaw_rate_index = YAW_RATE_INDEX;
    m->full_position = FULL_POSITION;
    m->full_velocity = FULL_VELOCITY;
    m->robot_name_format = ROBOT_NAME_FORMAT;
    g->disturbance_gain = real(instance, R_MPC_DISTURBANCE_GAIN);
    g->disturbance_speed = real(instance, R_MPC_DISTURBANCE_SPEED);
    g->disturbance_rcond = DISTURBANCE_RCOND;
    g->liftoff_speed = real(instance, R_MPC_LIFTOFF_SPEED);
    g->ground_clearance = real(instance, R_MPC_GROUND_CLEARANCE);
    g->min_tension = real(instance, R_MPC_MIN_TENSION);
    g->stall_speed = real(instance, R_MPC_STALL_SPEED);
    g->stall_hold = c->stall == STALL_HOLD;
    g->max_speed = real(instance, R_MPC_MAX_SPEED);
    g->max_ugv_position = real(instance, R_MPC_MAX_UGV_POSITION);
    g->max_payload_horizontal = real(instance, R_MPC_MAX_PAYLOAD_HORIZONTAL);
    g->payload_min_z = real(instance, R_MPC_PAYLOAD_MIN_Z);
    g->payload_max_z = real(instance, R_MPC_PAYLOAD_MAX_Z);
    g->slack_limit_sq = (s->tether_length - SLACK_MARGIN) * (s->tether_length - SLACK_MARGIN);
    g->slack_ground_force = SLACK_GROUND_SHARE * payload_weight;
    g->rest_rate = REST_RATE;
    g->runaway = RUNAWAY;
    g->min_radius = MIN_RADIUS;
    g->time_budget = real(instance, R_MPC_TIME_BUDGET);
    g->weight_formation = real(instance, R_MPC_WEIGHT_FORMATION) / real(instance, R_MPC_FORMATION_SCALE);
    g->weight_heading = real(instance, R_MPC_WEIGHT_HEADING) / real(instance, R_MPC_HEADING_SCALE);
    g->weight_heading_rate = real(instance, R_MPC_WEIGHT_HEADING) / real(instance, R_MPC_HEADING_RATE_SCALE);
    g->weight_speed = real(instance, R_MPC_WEIGHT_UGV_SPEED) / real(instance, R_MPC_UGV_SPEED_SCALE);
    if (cosim_mpc_memory_size(m) > MEMORY_DOUBLES) {
        cosim_log(instance, fmi2Error, "the controller's memory (%d doubles) exceeds this build's %d",
                  (int)cosim_mpc_memory_size(m), MEMORY_DOUBLES);
        return 1;
    }
    c->work = (double *)cosim_allocate(instance, sizeof(double) * cosim_mpc_work_size(m));
    return c->work ? 0 : 1;
}

/* -- the FMI model functions --------------------------------------------------------------------------------- */

static int model_initial_outputs(Instance *instance) { (void)instance; return 0; }

static void model_release(Instance *instance) {
    Controller *c = controller(instance);
    (void)sizeof(state_fits_in_n_state);
    if (!c) return;
    cosim_free(instance, c->accel_hessian);
    cosim_free(instance, c->accel_gradient_map);
    cosim_free(instance, c->work);
    cosim_free(instance, c->times);
    cosim_free(instance, c->positions);
    cosim_free(instance, c);
    instance->model_private = NULL;
}

static int model_setup(Instance *instance) {
    Controller *c;
    int problems;
    model_release(instance);
    c = (Controller *)cosim_allocate(instance, sizeof(Controller));
    if (!c) {
        cosim_log(instance, fmi2Error, "out of memory for the controller");
        return 1;
    }
    instance->model_private = c;
    problems = check_parameters(instance, c);
    problems += parse_waypoints(instance, c);
    if (problems) return 1;
    c->gains.kp = real(instance, R_BASELINE_KP);
    c->gains.kd = real(instance, R_BASELINE_KD);
    c->gains.kz = real(instance, R_BASELINE_KZ);
    c->gains.kdz = real(instance, R_BASELINE_KDZ);
    c->gains.kv = real(instance, R_BASELINE_KV);
    c->gains.a_max = real(instance, R_BASELINE_A_MAX);
    if (build_mpc(instance, c)) {
        cosim_log(instance, fmi2Error, "the controller could not be set up (out of memory)");
        return 1;
    }
    if (check_reach(instance, c)) return 1;
    memset(state(instance), 0, sizeof(double) * N_STATE);
    state(instance)[S_WARNED_STATUS] = -1.0;
    memcpy(state(instance) + S_REFERENCE, waypoint_at(c, instance->data.time), 3 * sizeof(double));
    return 0;
}

static int model_outputs(Instance *instance) {
    const Controller *c = controller(instance);
    const double *x = state(instance);
    cosim_scatter(instance, CMD_INDEX, N_CMD, x + S_COMMAND);
    cosim_scatter(instance, EST_INDEX, N_EST, x + S_ESTIMATE);
    cosim_scatter(instance, REF_INDEX, N_REF, x + S_REFERENCE);
    instance->data.reals[R_SOLVE_TIME] = x[S_SOLVE_TIME];
    instance->data.integers[I_STATUS] = (int)x[S_STATUS];
    return 0;
}

/* Make a command the outputs; warn of a status other than ok once per change. */
static void publish(Instance *instance, const double *command, const double *estimate, int status, const char *message,
                    double t) {
    Controller *c = controller(instance);
    double *x = state(instance);
    memcpy(x + S_COMMAND, command, sizeof(double) * NU);
    memcpy(x + S_ESTIMATE, estimate, sizeof(double) * N_D);
    x[S_STATUS] = status;
    if (status != COSIM_STATUS_OK && !(x[S_WARNED] != 0.0 && (int)x[S_WARNED_STATUS] == status &&
                                       strcmp(c->warned, message) == 0))
        cosim_log(instance, fmi2Warning, "t = %.6g s: controller status %d: %s", t, status, message);
    x[S_WARNED] = status != COSIM_STATUS_OK;
    x[S_WARNED_STATUS] = status;
    snprintf(c->warned, sizeof c->warned, "%s", message);
}

/* Communication steps of h from a measurement to its command (at least one). */
static int steps_for(double delay, double h) {
    int steps = (int)ceil(delay / h - STEP_TOLERANCE);
    return steps < 1 ? 1 : steps;
}

static double delay_of(const Instance *instance, int timing, double solve_time) {
    return timing == TIMING_MEASURED ? solve_time : (timing == TIMING_BUDGET ? real(instance, R_TIMING_COMPUTE_BUDGET)
                                                                            : 0.0);
}

/* A communication step that does not divide T_s, or differs from the first: an error. */
static int check_step(Instance *instance, double t, double h, double sample_time) {
    const double *x = state(instance);
    double ratio = sample_time / h;
    if (ratio < 1.0 - STEP_TOLERANCE || fabs(ratio - floor(ratio + 0.5)) > STEP_TOLERANCE * ratio) {
        cosim_log(instance, fmi2Error, "communication step %g s at t = %.6g s: must divide mpc.sample_time = %g s (the "
                  "controller samples every mpc.sample_time)", h, t, sample_time);
        return 1;
    }
    if (x[S_HAS_LATENCY] != 0.0 && fabs(h - x[S_LATENCY]) > STEP_TOLERANCE * x[S_LATENCY]) {
        cosim_log(instance, fmi2Error, "communication step %g s at t = %.6g s: the controller models the latency of its "
                  "first step, %g s; keep the communication step fixed", h, t, x[S_LATENCY]);
        return 1;
    }
    return 0;
}

/* The delay the MPC models for this sample: the steps its computation takes, at most one sample. */
static void model_latency(Instance *instance, Controller *c, double h, double sample_time) {
    double *x = state(instance);
    int steps = c->timing == TIMING_BUDGET ? steps_for(real(instance, R_TIMING_COMPUTE_BUDGET), h)
                                            : (x[S_LAST_STEPS] > 0.0 ? (int)x[S_LAST_STEPS] : 1);
    double latency = fmin(steps * h, sample_time);
    if (latency != x[S_TOLD_LATENCY]) {
        CosimMpcMemory memory;
        cosim_mpc_memory_bind(&c->mpc, x + S_MEMORY, &memory);
        *memory.first_scaled = 0.0; /* the first interval's balancing starts anew */
        x[S_TOLD_LATENCY] = latency;
    }
    c->mpc.stage.latency = x[S_TOLD_LATENCY];
}

/* One sample of the kind chosen: the command (n x 3), its status and message. */
static int sample(Instance *instance, Controller *c, double t, double h, CosimMpcResult *result) {
    double full[N_FULL], refs[3 * MAX_HORIZON], payload[3], wind[3], *x = state(instance);
    int N = c->mpc.stage.N, k;
    cosim_gather(instance, X_INDEX, N_X, full, 0);
    cosim_gather(instance, PAYLOAD_INDEX, N_PAYLOAD, payload, 0);
    cosim_gather(instance, WIND_INDEX, N_WIND, wind, 0);
    if (c->kind == KIND_BASELINE) {
        double payload_velocity[3], positions[2 * NT], velocities[2 * NT];
        cosim_gather(instance, PAYLOAD_VELOCITY_INDEX, N_PAYLOAD_VELOCITY, payload_velocity, 0);
        for (k = 0; k < 2 * NT; k++) {
            positions[k] = full[FULL_POSITION[k]];
            velocities[k] = full[FULL_VELOCITY[k]];
        }
        cosim_baseline_command(&c->gains, NT, waypoint_at(c, t + h), payload, payload_velocity, positions, velocities,
                               result->accelerations);
        result->status = COSIM_STATUS_OK;
        result->message[0] = '\0';
        return 0;
    }
    for (k = 0; k < N; k++) memcpy(refs + 3 * k, waypoint_at(c, t + h + c->mpc.stage.sample_time * k), 3 * sizeof(double));
    {
        CosimMpcMeasurement measured;
        measured.state = full;
        measured.references = refs;
        measured.wind = wind;
        measured.payload_position = payload;
        measured.ground_force = real(instance, R_GROUND_NORMAL_FORCE);
        if (cosim_mpc_sample(&c->mpc, x + S_MEMORY, &measured, result, c->work) != 0) {
            cosim_log(instance, fmi2Error, "t = %.6g s: the controller's model functions failed", t);
            return 1;
        }
    }
    return 0;
}

static int model_step(Instance *instance, double t, double h) {
    Controller *c = controller(instance);
    double *x = state(instance), sample_time = real(instance, R_MPC_SAMPLE_TIME), started, accelerations[NU];
    double estimate[N_D];
    CosimMpcResult result;
    CosimMpcMemory memory;
    int steps;
    if (check_step(instance, t, h, sample_time)) return 1;
    memcpy(x + S_REFERENCE, waypoint_at(c, t), 3 * sizeof(double)); /* the reference now (at the step's start) */
    if (x[S_PENDING] != 0.0 && t + h >= x[S_PENDING_AT] - STEP_TOLERANCE * h) {
        publish(instance, x + S_PENDING_COMMAND, x + S_PENDING_ESTIMATE, (int)x[S_PENDING_STATUS], c->pending,
                x[S_PENDING_T]);
        x[S_PENDING] = 0.0;
    }
    if (x[S_HAS_NEXT] != 0.0 && t < x[S_NEXT_SAMPLE] - STEP_TOLERANCE * sample_time) return 0;
    if (x[S_HAS_LATENCY] == 0.0) {
        x[S_LATENCY] = h;
        x[S_HAS_LATENCY] = 1.0;
    }
    x[S_NEXT_SAMPLE] = t + sample_time;
    x[S_HAS_NEXT] = 1.0;
    if (x[S_PENDING] != 0.0) return 0; /* still computing the previous sample's command: this sample is skipped */
    model_latency(instance, c, h, sample_time);
    result.accelerations = accelerations;
    started = cosim_clock();
    if (sample(instance, c, t, h, &result)) return 1;
    x[S_SOLVE_TIME] = cosim_clock() - started;
    steps = steps_for(delay_of(instance, c->timing, x[S_SOLVE_TIME]), h);
    x[S_LAST_STEPS] = steps;
    if (steps * h > sample_time * (1.0 + STEP_TOLERANCE)) {
        char own[COSIM_MESSAGE_SIZE];
        snprintf(own, sizeof own, "%s", result.message);
        snprintf(result.message, sizeof result.message, "the command took effect %.6g s after its measurement, after "
                 "the next sample was due (solve %.3g s, timing.compute_time = '%.20s'); its own status %d: %.300s",
                 steps * h, delay_of(instance, c->timing, x[S_SOLVE_TIME]),
                 instance->data.strings[S_TIMING_COMPUTE_TIME], result.status, own);
        result.status = COSIM_STATUS_LATE;
    }
    cosim_mpc_memory_bind(&c->mpc, x + S_MEMORY, &memory);
    memcpy(estimate, memory.estimate, sizeof estimate);
    if (c->kind == KIND_BASELINE) memset(estimate, 0, sizeof estimate);
    if (steps == 1) {
        publish(instance, accelerations, estimate, result.status, result.message, t);
    } else {
        memcpy(x + S_PENDING_COMMAND, accelerations, sizeof accelerations);
        memcpy(x + S_PENDING_ESTIMATE, estimate, sizeof estimate);
        x[S_PENDING_STATUS] = result.status;
        x[S_PENDING_T] = t;
        x[S_PENDING_AT] = t + steps * h;
        x[S_PENDING] = 1.0;
        snprintf(c->pending, sizeof c->pending, "%s", result.message);
    }
    return 0;
}

const ModelDefinition MODEL = {model_initial_outputs, model_setup, model_outputs, model_step, model_release};
