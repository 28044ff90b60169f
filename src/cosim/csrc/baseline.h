/* The baseline payload controller, a proportional-derivative law, not an MPC (cosim.controllers.baseline states
 * it): the formation follows the payload's horizontal error, its size the height error, and each robot is
 * damped towards the formation's mean velocity; clipped to |a| <= a_max per axis, no yaw acceleration. */
#ifndef COSIM_BASELINE_H
#define COSIM_BASELINE_H

typedef struct {
    double kp, kd, kz, kdz, kv, a_max; /* [1/s^2], [1/s], [1/s^2], [1/s], [1/s], [m/s^2] */
} CosimBaselineGains;

/* accelerations (n x 3) [m/s^2, m/s^2, rad/s^2] of n robots at positions and velocities (n x 2 each), for the
 * payload's reference, position and velocity (3 each). */
void cosim_baseline_command(const CosimBaselineGains *gains, int n, const double *reference, const double *payload,
                            const double *payload_velocity, const double *positions, const double *velocities,
                            double *accelerations);

#endif
