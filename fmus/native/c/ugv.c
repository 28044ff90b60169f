/* Ugv.fmu's model: the generated functions of cosim.ugv.ugv_fmu_functions over the FMI layer.
 *
 * drive = "kinematic": state s = the commanded motion [x, y, theta, vx, vy, omega] (6 doubles), one exact
 * ugv_step per doStep. drive = "wheels": the wheeled robot's state (cosim.wheels.WHEELED_STATE, N_STATE
 * doubles), ugv_wheels_substep on sub-steps of at most WHEEL_SUBSTEP.
 * Vectors (model_variables.h): P = UGV_FMU_PARAMETERS, U = ax, ay, alpha, Y = UGV_FMU_OUTPUTS.
 * Input hold (Boolean) true: the state stopped dead (ugv_hold, ugv_wheels_hold) at every step, and the
 * outputs those of a zero command.
 */
#include <math.h>
#include <string.h>

#include "cosim_fmu.h"
#include "ugv_generated.h"

static int wheeled(const Instance *instance) { return strcmp(instance->data.strings[S_DRIVE], "wheels") == 0; }

static int held(const Instance *instance) { return instance->data.booleans[B_HOLD] != 0; }

/* Outputs of the state s under the command (non-finite commands read as 0, as the Python Ugv.fmu); with
 * commanded = 0 under no command, as in initialisation mode: at rest, the command not yet applied. */
static int write_outputs(Instance *instance, const double *s, int commanded) {
    double p[N_P], u[N_U] = {0.0, 0.0, 0.0}, y[N_Y];
    const double *arg[3];
    double *res[1];
    cosim_gather(instance, P_INDEX, N_P, p, 0);
    if (commanded && !held(instance)) cosim_gather(instance, U_INDEX, N_U, u, 1);
    arg[0] = s; arg[1] = u; arg[2] = p;
    res[0] = y;
    if ((wheeled(instance) ? call_ugv_wheels_outputs(arg, res) : call_ugv_outputs(arg, res)) != 0) return 1;
    cosim_scatter(instance, Y_INDEX, N_Y, y);
    return 0;
}

static int start(Instance *instance, double *s) {
    double p[N_P];
    const double *arg[1];
    double *res[1];
    cosim_gather(instance, P_INDEX, N_P, p, 0);
    arg[0] = p;
    res[0] = s;
    return wheeled(instance) ? call_ugv_wheels_start(arg, res) : call_ugv_start(arg, res);
}

static int check_drive(Instance *instance) {
    const char *drive = instance->data.strings[S_DRIVE];
    if (strcmp(drive, "kinematic") != 0 && strcmp(drive, "wheels") != 0) {
        cosim_log(instance, fmi2Error, "drive = '%s': allowed: kinematic, wheels", drive);
        return 1;
    }
    return 0;
}

static int model_initial_outputs(Instance *instance) {
    double s0[N_STATE];
    if (check_drive(instance) != 0) return 0; /* refused with its reason at the end of initialisation */
    return start(instance, s0) != 0 || write_outputs(instance, s0, 0) != 0;
}

static int model_setup(Instance *instance) {
    if (check_drive(instance) != 0) return 1;
    return start(instance, instance->data.state);
}

static int model_outputs(Instance *instance) { return write_outputs(instance, instance->data.state, 1); }

static int model_step(Instance *instance, double t, double h) {
    double p[N_P], u[N_U], next[N_STATE], substep;
    const double *arg[4];
    double *res[1];
    int k, n = 1, failed = 0;
    if (held(instance)) {
        double current[N_STATE];
        memcpy(current, instance->data.state, sizeof current);
        arg[0] = current;
        res[0] = instance->data.state;
        return (wheeled(instance) ? call_ugv_wheels_hold(arg, res) : call_ugv_hold(arg, res)) != 0;
    }
    cosim_gather(instance, P_INDEX, N_P, p, 0);
    cosim_gather(instance, U_INDEX, N_U, u, 0);
    memcpy(next, instance->data.state, sizeof next);
    if (wheeled(instance)) n = (int)ceil(h / WHEEL_SUBSTEP - 1e-9);
    if (n < 1) n = 1;
    substep = h / n;
    arg[1] = u; arg[2] = &substep; arg[3] = p;
    for (k = 0; k < n && !failed; k++) {
        double current[N_STATE];
        memcpy(current, next, sizeof current);
        arg[0] = current;
        res[0] = next;
        failed = (wheeled(instance) ? call_ugv_wheels_substep(arg, res) : call_ugv_step(arg, res)) != 0;
    }
    if (failed) {
        cosim_log(instance, fmi2Error, "%s: the step from t = %.9g s failed", instance->name, t);
        return 1;
    }
    memcpy(instance->data.state, next, sizeof next);
    return 0;
}

const ModelDefinition MODEL = {model_initial_outputs, model_setup, model_outputs, model_step};
