/* BalloonPlant.fmu's model: the generated functions of cosim.fmi.plant_functions over the FMI layer.
 *
 * The model library's Functions compiled to C, and its decisions: the rest-state search at initialisation
 * (src/cosim/csrc/rest_search.c, which cosim.equilibrium calls too: refusals in words and numbers), RK4 sub-steps of at most integrator.max_substep with the UGVs extrapolated at their
 * reported accelerations, and the physical limits after every step.
 *
 * State (N_STATE doubles): x [18], the UGV positions of the rest state [2 n], the UGV inputs
 * extrapolated to the step end [6 n], flags.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cosim_fmu.h"
#include "plant_generated.h"
#include "rest_search.h"

#define NQ 9
#define NX 18
#define NU (6 * N_ROBOTS)
#define NZ_MAX REST_NZ_MAX
#define MAX_SUBSTEPS 10000
#define POSITION_BOUND 1e3
#define SPEED_BOUND 1e2

enum { S_X = 0, S_REST_XY = NX, S_OUT_UGV = NX + 2 * N_ROBOTS, S_HAS_OUT_UGV = NX + 8 * N_ROBOTS, S_STEPS,
       S_HAS_X, S_RIGID };

typedef int (*Call)(const double **arg, double **res);

typedef struct {
    Call substep, outputs, hanging, resting, guess, clearances;
    int nz; /* unknowns of the rest-state search: q, and the multipliers for rigid tethers */
} Variant;

static const Variant ELASTIC = {call_plant_elastic_substep, call_plant_elastic_outputs, call_plant_elastic_hanging,
                                call_plant_elastic_resting, call_plant_elastic_guess, call_plant_elastic_clearances, NQ};
static const Variant RIGID = {call_plant_rigid_substep, call_plant_rigid_outputs, call_plant_rigid_hanging,
                              call_plant_rigid_resting, call_plant_rigid_guess, call_plant_rigid_clearances,
                              NQ + N_ROBOTS};

static const Variant *variant(const Instance *instance) { return instance->data.state[S_RIGID] ? &RIGID : &ELASTIC; }

static double real(const Instance *instance, unsigned int index) { return instance->data.reals[index]; }

/* -- the start -------------------------------------------------------------------------------- */
static void at_rest(const double *xy, double *ugv) {
    int i;
    memset(ugv, 0, sizeof(double) * NU);
    for (i = 0; i < N_ROBOTS; i++) {
        ugv[6 * i] = xy[2 * i];
        ugv[6 * i + 1] = xy[2 * i + 1];
    }
}

/* "[[x1, y1], [x2, y2], ...]" of every robot's position xy [m] (4 significant digits). */
#define POSITIONS_TEXT (32 * N_ROBOTS + 8)
static void positions_text(const double *xy, char *text, size_t size) {
    size_t used = 0;
    int i;
    text[0] = '\0';
    for (i = 0; i < N_ROBOTS && used < size; i++)
        used += (size_t)snprintf(text + used, size - used, "%s[%.4g, %.4g]", i ? ", " : "[", xy[2 * i], xy[2 * i + 1]);
    if (used < size) snprintf(text + used, size - used, "]");
}

/* The limits of csrc/rest_search.c from the parameters. */
static RestLimits rest_limits(const Instance *instance) {
    RestLimits limits;
    limits.robot_radius = real(instance, R_LIMITS_ROBOT_RADIUS);
    limits.max_tension = real(instance, R_LIMITS_MAX_TENSION);
    limits.max_stretch = real(instance, R_LIMITS_MAX_STRETCH);
    limits.tether_length = real(instance, R_TETHER_LENGTH);
    limits.radius_cos_e = 0.5 * real(instance, R_BALLOON_DIAMETER) * cos(real(instance, R_TETHER_ATTACH_ELEVATION));
    return limits;
}

/* Log each line of text, after the prefix; returns how many lines (the count given). */
static int log_lines(const Instance *instance, int count, const char *prefix, const char *text) {
    const char *line = text;
    while (count > 0 && *line) {
        const char *end = strchr(line, '\n');
        int length = end ? (int)(end - line) : (int)strlen(line);
        cosim_log(instance, fmi2Error, "%s%.*s", prefix, length, line);
        if (!end) break;
        line = end + 1;
    }
    return count;
}

/* Why robots at xy cannot hold a taut rest state (csrc/rest_search.c); 0 if they may. */
static int start_problems(const Instance *instance, const double *xy, const double *p, const char *where) {
    double ugv[NU], g[3 + N_ROBOTS + N_ROBOTS * (N_ROBOTS - 1) / 2];
    const double *arg[2];
    double *res[1];
    char text[4096], prefix[POSITIONS_TEXT + 96];
    RestLimits limits = rest_limits(instance);
    at_rest(xy, ugv);
    arg[0] = ugv; arg[1] = p; res[0] = g;
    if (call_plant_start_geometry(arg, res) != 0) return 1;
    snprintf(prefix, sizeof prefix, "%sno taut static equilibrium: ", where);
    return log_lines(instance, cosim_start_problems(N_ROBOTS, g, xy, &limits, text, sizeof text), prefix, text);
}

/* Clearances c (1 + 2n) of state x for the robots' inputs ugv, and tensions and stretches ts (2n) of outputs y. */
static int clearances(const Instance *instance, const double *x, const double *ugv, const double *y, const double *p,
                      double *c, double *ts) {
    const double *arg[3];
    double *res[1];
    int i;
    arg[0] = x; arg[1] = ugv; arg[2] = p; res[0] = c;
    if (variant(instance)->clearances(arg, res) != 0) return 1;
    for (i = 0; i < 2 * N_ROBOTS; i++) ts[i] = y[Y_TETHER_TENSION + i];
    return 0;
}

/* Is the state within the limits (and, at rest, taut and outwards; csrc/rest_search.c)? Logs the first problem. */
static int limit_problems(const Instance *instance, const double *x, const double *ugv, const double *y,
                          const double *p, const char *where) {
    double c[1 + 2 * N_ROBOTS], ts[2 * N_ROBOTS];
    char text[512];
    RestLimits limits = rest_limits(instance);
    if (clearances(instance, x, ugv, y, p, c, ts) != 0) return 1;
    return log_lines(instance, cosim_limit_problems(N_ROBOTS, c, ts, &limits, 0, 1, text, sizeof text), where, text);
}

/* What the rest-state search (csrc/rest_search.c) evaluates: this instance's generated functions. */
typedef struct {
    const Instance *instance;
    const Variant *v;
    const double *ugv, *wind, *p;
} RestContext;

static int rest_guess(void *context, int turns, double *z) {
    const RestContext *c = (const RestContext *)context;
    double t = turns;
    const double *arg[3];
    double *res[1];
    arg[0] = c->ugv; arg[1] = &t; arg[2] = c->p; res[0] = z;
    return c->v->guess(arg, res);
}

static int rest_residual(Call residual, const RestContext *c, const double *z, double *r, double *J) {
    const double *arg[4];
    double *res[2];
    arg[0] = z; arg[1] = c->ugv; arg[2] = c->wind; arg[3] = c->p;
    res[0] = r; res[1] = J;
    return residual(arg, res);
}

static int rest_hanging(void *context, const double *z, double *r, double *J) {
    return rest_residual(((const RestContext *)context)->v->hanging, (const RestContext *)context, z, r, J);
}

static int rest_resting(void *context, const double *z, double *r, double *J) {
    return rest_residual(((const RestContext *)context)->v->resting, (const RestContext *)context, z, r, J);
}

/* The state of unknowns z: q, at rest. */
static void rest_state(const double *z, double *x) {
    memset(x, 0, sizeof(double) * NX);
    memcpy(x, z, sizeof(double) * NQ);
}

static int rest_examine(void *context, const double *z, double *ground, double *c, double *ts) {
    const RestContext *rc = (const RestContext *)context;
    double x[NX], y[N_Y];
    const double *arg[4];
    double *res[1];
    rest_state(z, x);
    arg[0] = x; arg[1] = rc->ugv; arg[2] = rc->wind; arg[3] = rc->p; res[0] = y;
    if (rc->v->outputs(arg, res) != 0) return 1;
    *ground = y[Y_GROUND_NORMAL_FORCE];
    return clearances(rc->instance, x, rc->ugv, y, rc->p, c, ts);
}

/* The rest state for robots at xy in the wind (csrc/rest_search.c, as cosim.equilibrium) into the state. */
static int start_at_rest(Instance *instance, const double *xy, const double *wind, const char *where) {
    double ugv[NU], p[N_P], z[NZ_MAX], x[NX];
    char rejected[512], positions[POSITIONS_TEXT];
    RestLimits limits = rest_limits(instance);
    RestContext context;
    RestModel model;
    int k, found;
    cosim_gather(instance, P_INDEX, N_P, p, 0);
    if (start_problems(instance, xy, p, where) > 0) return 1;
    at_rest(xy, ugv);
    context.instance = instance; context.v = variant(instance); context.ugv = ugv; context.wind = wind; context.p = p;
    model.context = &context; model.n = N_ROBOTS; model.nz = context.v->nz; model.guess = rest_guess;
    model.residual[0] = rest_hanging; model.residual[1] = rest_resting; model.examine = rest_examine;
    found = cosim_rest_search(&model, &limits, z, rejected, sizeof rejected);
    if (found == 0) {
        rest_state(z, x);
        memcpy(instance->data.state + S_X, x, sizeof x);
        for (k = 0; k < 2 * N_ROBOTS; k++) instance->data.state[S_REST_XY + k] = xy[k];
        instance->data.state[S_HAS_X] = 1.0;
        return 0;
    }
    positions_text(xy, positions, sizeof positions);
    cosim_log(instance, fmi2Error, "%sno taut static equilibrium found for UGVs at %s m%s%s", where, positions,
              rejected[0] ? "; the rest states found are not physical: " : "", rejected);
    return 1;
}

static void input_xy(const Instance *instance, double *xy) {
    double ugv[NU];
    int i;
    cosim_gather(instance, UGV_INDEX, NU, ugv, 0);
    for (i = 0; i < N_ROBOTS; i++) { xy[2 * i] = ugv[6 * i]; xy[2 * i + 1] = ugv[6 * i + 1]; }
}

/* -- the model functions -------------------------------------------------------------------- */
static int model_initial_outputs(Instance *instance) { (void)instance; return 0; }

static int model_setup(Instance *instance) {
    const char *tethers = instance->data.strings[S_TETHER_MODEL];
    double rho_air = real(instance, R_ENV_RHO_AIR), rho_gas = real(instance, R_ENV_RHO_GAS);
    double diameter = real(instance, R_BALLOON_DIAMETER), mass = real(instance, R_BALLOON_MASS);
    double g = real(instance, R_ENV_G), xy[2 * N_ROBOTS], wind[3], ugv[NU], p[N_P], lift;
    double geometry[3 + N_ROBOTS + N_ROBOTS * (N_ROBOTS - 1) / 2];
    const double *arg[2];
    double *res[1];
    char positions[POSITIONS_TEXT], where[POSITIONS_TEXT + 64];
    int k;
    if (strcmp(tethers, "elastic") != 0 && strcmp(tethers, "rigid") != 0) {
        cosim_log(instance, fmi2Error, "tether.model = '%s': allowed: rigid, elastic", tethers);
        return 1;
    }
    instance->data.state[S_RIGID] = strcmp(tethers, "rigid") == 0;
    if (!(rho_gas < rho_air)) {
        cosim_log(instance, fmi2Error, "env.rho_gas = %g: must be < rho_air = %g (the gas must be lighter than the "
                  "atmosphere)", rho_gas, rho_air);
        return 1;
    }
    cosim_gather(instance, UGV_INDEX, NU, ugv, 1);
    cosim_gather(instance, P_INDEX, N_P, p, 0);
    arg[0] = ugv; arg[1] = p; res[0] = geometry;
    if (call_plant_start_geometry(arg, res) != 0) return 1;
    lift = geometry[0];
    if (!(lift > 0.0)) {
        cosim_log(instance, fmi2Error, "balloon.mass = %g kg: the balloon cannot lift its own structure (net buoyancy "
                  "%.3g N must be > 0); at diameter %g m the mass must be < %.4g kg", mass, lift, diameter,
                  lift / g + mass);
        return 1;
    }
    for (k = 0; k < NU; k++)
        if (!isfinite(instance->data.reals[UGV_INDEX[k]])) {
            cosim_log(instance, fmi2Error, "the start: input %s = %g: must be a finite number",
                      VARIABLES[VR_UGV1_X + k].name, instance->data.reals[UGV_INDEX[k]]);
            return 1;
        }
    input_xy(instance, xy);
    cosim_gather(instance, WIND_INDEX, 3, wind, 1);
    positions_text(xy, positions, sizeof positions);
    snprintf(where, sizeof where, "the start at the UGV positions %s m: ", positions);
    instance->data.state[S_STEPS] = 0.0;
    instance->data.state[S_HAS_OUT_UGV] = 0.0;
    return start_at_rest(instance, xy, wind, where);
}

static int model_outputs(Instance *instance) {
    double ugv[NU], wind[3], p[N_P], y[N_Y];
    const double *arg[4];
    double *res[1];
    int k;
    if (!instance->data.state[S_HAS_X]) return 0;
    if (instance->data.state[S_HAS_OUT_UGV]) memcpy(ugv, instance->data.state + S_OUT_UGV, sizeof ugv);
    else cosim_gather(instance, UGV_INDEX, NU, ugv, 1);
    cosim_gather(instance, WIND_INDEX, 3, wind, 1);
    cosim_gather(instance, P_INDEX, N_P, p, 0);
    arg[0] = instance->data.state + S_X; arg[1] = ugv; arg[2] = wind; arg[3] = p; res[0] = y;
    if (variant(instance)->outputs(arg, res) != 0) return 1;
    cosim_scatter(instance, Y_INDEX, N_Y, y);
    return 0;
}

/* Before the first step: restart from the rest state of the UGV positions now received (a master that
 * sets inputs only after initialisation); hold (a warning) while they all stand on one point. */
static int start_from_inputs(Instance *instance, double t, int *hold) {
    double xy[2 * N_ROBOTS], wind[3], spread = 0.0;
    char where[320];
    int k, same = instance->data.state[S_HAS_X] != 0.0;
    input_xy(instance, xy);
    for (k = 0; k < 2 * N_ROBOTS; k++) {
        same = same && fabs(xy[k] - instance->data.state[S_REST_XY + k]) <= 1e-12;
        spread = fmax(spread, fabs(xy[k] - xy[k % 2]));
    }
    *hold = 0;
    if (same) return 0;
    if (spread == 0.0) {
        cosim_log(instance, fmi2Warning, "t = %.6g s: holding the start state: all UGV inputs stand on one point "
                  "[%g, %g]", t, xy[0], xy[1]);
        *hold = 1;
        return 0;
    }
    cosim_gather(instance, WIND_INDEX, 3, wind, 1);
    snprintf(where, sizeof where, "t = %.6g s: the UGV positions first received admit no start: ", t);
    return start_at_rest(instance, xy, wind, where);
}

static int model_step(Instance *instance, double t, double h) {
    const Variant *v = variant(instance);
    double max_substep = real(instance, R_INTEGRATOR_MAX_SUBSTEP), acc[NX + 1], ugv[NU], ugv_end[NU], wind[3];
    double p[N_P], y[N_Y], step;
    const double *arg[5];
    double *res[1];
    char where[320];
    int n, k, hold;
    if (h > MAX_SUBSTEPS * max_substep) {
        cosim_log(instance, fmi2Error, "communication step size = %g s at t = %.6g s: longer than this FMU integrates "
                  "in one doStep (%g s); use shorter communication steps", h, t, MAX_SUBSTEPS * max_substep);
        return 1;
    }
    if (instance->data.state[S_STEPS] == 0.0) {
        if (start_from_inputs(instance, t, &hold) != 0) return 1;
        if (hold) return 0;
    }
    cosim_gather(instance, UGV_INDEX, NU, ugv, 0);
    cosim_gather(instance, WIND_INDEX, 3, wind, 0);
    cosim_gather(instance, P_INDEX, N_P, p, 0);
    n = (int)ceil(h / max_substep - 1e-9);
    if (n < 1) n = 1;
    step = h / n;
    memcpy(acc, instance->data.state + S_X, sizeof(double) * NX);
    acc[NX] = 0.0;
    arg[1] = ugv; arg[2] = wind; arg[3] = &step; arg[4] = p;
    for (k = 0; k < n; k++) {
        double next[NX + 1];
        arg[0] = acc; res[0] = next;
        if (v->substep(arg, res) != 0) return 1;
        memcpy(acc, next, sizeof acc);
    }
    for (k = 0; k < NX; k++) {
        double bound = k < NQ ? POSITION_BOUND : SPEED_BOUND;
        if (!isfinite(acc[k]) || fabs(acc[k]) > bound) {
            cosim_log(instance, fmi2Error, "%s: integration diverged from t = %.6g s to %.6g s: %s = %g (finite and "
                      "|value| <= %g required); reduce integrator.max_substep or check the inputs", instance->name, t, t + h,
                      VARIABLES[VR_BALLOON_X + k].name, acc[k], bound);
            return 1;
        }
    }
    arg[0] = ugv; arg[1] = &h; res[0] = ugv_end;
    if (call_plant_extrapolate(arg, res) != 0) return 1;
    arg[0] = acc; arg[1] = ugv_end; arg[2] = wind; arg[3] = p; res[0] = y;
    if (v->outputs(arg, res) != 0) return 1;
    snprintf(where, sizeof where, "%s: non-physical state at t = %.6g s: ", instance->name, t + h);
    if (limit_problems(instance, acc, ugv_end, y, p, where) != 0) return 1;
    memcpy(instance->data.state + S_X, acc, sizeof(double) * NX);
    memcpy(instance->data.state + S_OUT_UGV, ugv_end, sizeof ugv_end);
    instance->data.state[S_HAS_OUT_UGV] = 1.0;
    instance->data.state[S_STEPS] += 1.0;
    return 0;
}

const ModelDefinition MODEL = {model_initial_outputs, model_setup, model_outputs, model_step};
