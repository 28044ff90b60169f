/* PI wheel speed loop (ugv_wheel_loop.h). */
#include "ugv_wheel_loop.h"

float ugv_pi_update(const ugv_pi_gains *gains, ugv_pi *state, float reference, float measured, float dt) {
    float error = reference - measured;
    float output = gains->kp * error + gains->ki * state->integral;
    int saturated = output >= gains->max_output || output <= -gains->max_output;
    int same_direction = (output > 0.0f && error > 0.0f) || (output < 0.0f && error < 0.0f);
    if (!(saturated && same_direction)) state->integral += error * dt;
    if (output > gains->max_output) output = gains->max_output;
    if (output < -gains->max_output) output = -gains->max_output;
    return output;
}

void ugv_pi_reset(ugv_pi *state) { state->integral = 0.0f; }
