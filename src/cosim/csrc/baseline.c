/* The baseline PD law (baseline.h). */
#include "baseline.h"

#include <math.h>

#define MIN_OFFSET 1e-9 /* [m]: a robot at the centroid gets no radial direction */

static double mean_of(int n, const double *v, int axis) {
    double sum = 0.0;
    int i;
    for (i = 0; i < n; i++) sum += v[2 * i + axis];
    return sum / n;
}

void cosim_baseline_command(const CosimBaselineGains *g, int n, const double *reference, const double *payload,
                            const double *payload_velocity, const double *positions, const double *velocities,
                            double *accelerations) {
    double error[3], formation[2], vertical, centroid[2], mean_velocity[2];
    int i, axis;
    for (axis = 0; axis < 3; axis++) error[axis] = reference[axis] - payload[axis];
    for (axis = 0; axis < 2; axis++) {
        formation[axis] = g->kp * error[axis] - g->kd * payload_velocity[axis];
        centroid[axis] = mean_of(n, positions, axis);
        mean_velocity[axis] = mean_of(n, velocities, axis);
    }
    vertical = -(g->kz * error[2] - g->kdz * payload_velocity[2]);
    for (i = 0; i < n; i++) {
        double dx = positions[2 * i] - centroid[0], dy = positions[2 * i + 1] - centroid[1];
        double length = fmax(sqrt(dx * dx + dy * dy), MIN_OFFSET), radial[2];
        radial[0] = dx / length;
        radial[1] = dy / length;
        for (axis = 0; axis < 2; axis++) {
            double a = formation[axis] + vertical * radial[axis] - g->kv * (velocities[2 * i + axis] - mean_velocity[axis]);
            accelerations[3 * i + axis] = fmin(fmax(a, -g->a_max), g->a_max);
        }
        accelerations[3 * i + 2] = 0.0;
    }
}
