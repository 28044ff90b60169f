/* The per-wheel PI speed loop with anti-windup, as cosim.wheels.WheelDrive runs it:
 *
 *   e = w_ref - w,   u = k_p e + k_i I,   I += e dt unless u is saturated in the direction of e,
 *   output = clip(u, -u_max, u_max)   (motor voltage or PWM duty, the board's unit)
 */
#ifndef UGV_WHEEL_LOOP_H
#define UGV_WHEEL_LOOP_H

typedef struct {
    float kp;         /* [output per rad/s] */
    float ki;         /* [output per rad] */
    float max_output; /* the actuator's limit, > 0 */
} ugv_pi_gains;

typedef struct {
    float integral; /* [rad] */
} ugv_pi;

/* One loop update over dt [s]: the actuator output for reference and measured speed [rad/s]. */
float ugv_pi_update(const ugv_pi_gains *gains, ugv_pi *state, float reference, float measured, float dt);
void ugv_pi_reset(ugv_pi *state);

#endif
