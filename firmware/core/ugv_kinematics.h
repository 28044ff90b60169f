/* Mecanum kinematics, with the conventions of src/cosim/ugv.py (docs/model.md).
 *
 * Wheels FL, FR, RL, RR; rollers towards the centre; body velocity (vx, vy) [m/s] in the robot frame
 * (x forward, y left), wz [rad/s] counter-clockwise; k = lx + ly, r the wheel radius [m]:
 *
 *   w_FL = (vx - vy - k wz)/r,  w_FR = (vx + vy + k wz)/r,
 *   w_RL = (vx + vy - k wz)/r,  w_RR = (vx - vy + k wz)/r,
 *
 * and the forward kinematics, its pseudo-inverse:
 *   vx = r/4 (w_FL + w_FR + w_RL + w_RR),  vy = r/4 (-w_FL + w_FR + w_RL - w_RR),
 *   wz = r/(4k) (-w_FL + w_FR - w_RL + w_RR).
 */
#ifndef UGV_KINEMATICS_H
#define UGV_KINEMATICS_H

typedef struct {
    float wheel_radius; /* r [m] */
    float lx;           /* half wheelbase [m] */
    float ly;           /* half track [m] */
} ugv_geometry;

/* Wheel speeds [rad/s] (FL, FR, RL, RR) for a body velocity. */
void ugv_inverse_kinematics(const ugv_geometry *g, float vx, float vy, float wz, float wheels[4]);
/* Body velocity (vx, vy [m/s], wz [rad/s]) from four wheel speeds [rad/s]. */
void ugv_forward_kinematics(const ugv_geometry *g, const float wheels[4], float body[3]);

#endif
