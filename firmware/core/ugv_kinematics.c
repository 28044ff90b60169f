/* Mecanum kinematics (ugv_kinematics.h). */
#include "ugv_kinematics.h"

void ugv_inverse_kinematics(const ugv_geometry *g, float vx, float vy, float wz, float wheels[4]) {
    float k = g->lx + g->ly, r = g->wheel_radius;
    wheels[0] = (vx - vy - k * wz) / r;
    wheels[1] = (vx + vy + k * wz) / r;
    wheels[2] = (vx + vy - k * wz) / r;
    wheels[3] = (vx - vy + k * wz) / r;
}

void ugv_forward_kinematics(const ugv_geometry *g, const float wheels[4], float body[3]) {
    float k = g->lx + g->ly, q = g->wheel_radius / 4.0f;
    body[0] = q * (wheels[0] + wheels[1] + wheels[2] + wheels[3]);
    body[1] = q * (-wheels[0] + wheels[1] + wheels[2] - wheels[3]);
    body[2] = q / k * (-wheels[0] + wheels[1] - wheels[2] + wheels[3]);
}
