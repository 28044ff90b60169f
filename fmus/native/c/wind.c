/* Wind.fmu's model: the generated functions of cosim.wind.wind_fmu_functions over the FMI layer, with the
 * normal numbers of a SplitMix64 stream (Box-Muller), seeded with the parameter seed.
 *
 * State: the gust g [3] and the generator's 64-bit state as two 32-bit halves (exact in doubles).
 */
#include <math.h>
#include <stdint.h>

#include "cosim_fmu.h"
#include "wind_generated.h"

enum { S_GUST = 0, S_RANDOM_HIGH = 3, S_RANDOM_LOW = 4 };

static uint64_t random_state(const Instance *instance) {
    return ((uint64_t)instance->data.state[S_RANDOM_HIGH] << 32) | (uint64_t)instance->data.state[S_RANDOM_LOW];
}

static void store_random_state(Instance *instance, uint64_t state) {
    instance->data.state[S_RANDOM_HIGH] = (double)(state >> 32);
    instance->data.state[S_RANDOM_LOW] = (double)(state & 0xFFFFFFFFu);
}

static double uniform(uint64_t *state) {
    uint64_t z;
    *state += 0x9E3779B97F4A7C15u;
    z = *state;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9u;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBu;
    z ^= z >> 31;
    return ((double)(z >> 11) + 0.5) * 0x1.0p-53;
}

static void normals(Instance *instance, double *n) {
    uint64_t state = random_state(instance);
    int k;
    for (k = 0; k < 3; k++) {
        double u1 = uniform(&state), u2 = uniform(&state);
        n[k] = sqrt(-2.0 * log(u1)) * cos(2.0 * 3.14159265358979323846 * u2);
    }
    store_random_state(instance, state);
}

static int model_setup(Instance *instance);
static int model_outputs(Instance *instance);

/* In initialisation mode: the wind at the start, from the parameters set so far, so that a plant connected to it starts at rest in that wind; calm air while
 * they are not valid (model_setup refuses them again, with the reason, at fmi2ExitInitializationMode). */
static int model_initial_outputs(Instance *instance) {
    static const double zeros[N_Y];
    if (model_setup(instance) != 0 || model_outputs(instance) != 0) cosim_scatter(instance, Y_INDEX, N_Y, zeros);
    return 0;
}

static int model_setup(Instance *instance) {
    double n[3], p[N_P];
    const double *arg[2];
    double *res[1];
    store_random_state(instance, (uint64_t)instance->data.integers[I_SEED]);
    normals(instance, n);
    cosim_gather(instance, P_INDEX, N_P, p, 0);
    arg[0] = n; arg[1] = p; res[0] = instance->data.state + S_GUST;
    return call_wind_start(arg, res);
}

static int model_outputs(Instance *instance) {
    double p[N_P], y[N_Y];
    const double *arg[2];
    double *res[1];
    cosim_gather(instance, P_INDEX, N_P, p, 0);
    arg[0] = instance->data.state + S_GUST; arg[1] = p; res[0] = y;
    if (call_wind_outputs(arg, res) != 0) return 1;
    cosim_scatter(instance, Y_INDEX, N_Y, y);
    return 0;
}

static int model_step(Instance *instance, double t, double h) {
    double n[3], p[N_P], next[3];
    const double *arg[4];
    double *res[1];
    int k;
    (void)t;
    normals(instance, n);
    cosim_gather(instance, P_INDEX, N_P, p, 0);
    arg[0] = instance->data.state + S_GUST; arg[1] = n; arg[2] = &h; arg[3] = p; res[0] = next;
    if (call_wind_step(arg, res) != 0) return 1;
    for (k = 0; k < 3; k++) instance->data.state[S_GUST + k] = next[k];
    return 0;
}

const ModelDefinition MODEL = {model_initial_outputs, model_setup, model_outputs, model_step};
