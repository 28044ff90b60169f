/* Ugv.fmu's model: the generated functions of cosim.ugv.ugv_fmu_functions over the FMI layer.
 *
 * State: the commanded (wheel) motion s = [x, y, theta, vx, vy, omega] (6 doubles).
 * Vectors (model_variables.h): P = UGV_FMU_PARAMETERS, U = ax, ay, alpha, Y = UGV_FMU_OUTPUTS.
 */
#include <math.h>

#include "cosim_fmu.h"
#include "ugv_generated.h"

/* Outputs of the motion s under the command (non-finite commands read as 0, as the Python Ugv.fmu); with
 * commanded = 0 under no command, as in initialisation mode: at rest, the command not yet applied. */
static int write_outputs(Instance *instance, const double *s, int commanded) {
    double p[N_P], u[N_U] = {0.0, 0.0, 0.0}, y[N_Y];
    const double *arg[3];
    double *res[1];
    cosim_gather(instance, P_INDEX, N_P, p, 0);
    if (commanded) cosim_gather(instance, U_INDEX, N_U, u, 1);
    arg[0] = s; arg[1] = u; arg[2] = p;
    res[0] = y;
    if (call_ugv_outputs(arg, res) != 0) return 1;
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
    return call_ugv_start(arg, res);
}

static int model_initial_outputs(Instance *instance) {
    double s0[6];
    return start(instance, s0) != 0 || write_outputs(instance, s0, 0) != 0;
}

static int model_setup(Instance *instance) { return start(instance, instance->data.state); }

static int model_outputs(Instance *instance) { return write_outputs(instance, instance->data.state, 1); }

static int model_step(Instance *instance, double t, double h) {
    double p[N_P], u[N_U], next[6];
    const double *arg[4];
    double *res[1];
    (void)t;
    cosim_gather(instance, P_INDEX, N_P, p, 0);
    cosim_gather(instance, U_INDEX, N_U, u, 0);
    arg[0] = instance->data.state; arg[1] = u; arg[2] = &h; arg[3] = p;
    res[0] = next;
    if (call_ugv_step(arg, res) != 0) {
        cosim_log(instance, fmi2Error, "%s: the step from t = %.9g s failed", instance->name, t);
        return 1;
    }
    for (int k = 0; k < 6; k++) instance->data.state[k] = next[k];
    return 0;
}

const ModelDefinition MODEL = {model_initial_outputs, model_setup, model_outputs, model_step};
