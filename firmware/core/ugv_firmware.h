/* The robot's firmware: wire protocol in, four PI wheel loops, watchdog, feedback out.
 *
 * A board implements ``ugv_hal`` (motors, encoders, serial link, millisecond clock) and calls
 * ``ugv_firmware_poll`` as often as it can (every loop() on an Arduino). Each poll:
 *
 *   1. reads the serial bytes waiting and decodes them (ugv_protocol.h); a valid COMMAND sets the four
 *      wheel speed references [rad/s] and is answered with one FEEDBACK; an INFO_REQUEST with INFO;
 *   2. if ``control_period_ms`` has passed: measures each wheel's speed from its encoder (counts over
 *      the last ``speed_window`` control periods), runs the PI loops and sets the motor outputs;
 *   3. if no valid command arrived for ``watchdog_ms`` (250 ms by default, as cosim.wheels): sets the
 *      references to zero, clears the integrators and reports UGV_FLAG_WATCHDOG in the next feedback.
 *
 * The feedback's wheel speeds are the mean speeds since the previous feedback (encoder counts over
 * that interval), so a PC integrating them recovers the encoders' travel; its timestamp is the robot's
 * clock [us] (from the millisecond clock, wrapping), its sequence the robot's own counter.
 * No heap, no stdio: everything lives in ``ugv_firmware``.
 */
#ifndef UGV_FIRMWARE_H
#define UGV_FIRMWARE_H

#include <stddef.h>
#include <stdint.h>

#include "ugv_kinematics.h"
#include "ugv_protocol.h"
#include "ugv_wheel_loop.h"

#define UGV_FIRMWARE_MAJOR 1
#define UGV_FIRMWARE_MINOR 0
#define UGV_FIRMWARE_PATCH 0
#define UGV_MAX_SPEED_WINDOW 32

/* What a board provides. Every function gets ``context`` back. */
typedef struct {
    void *context;
    void (*set_motor)(void *context, int wheel, float output); /* wheel 0..3 (FL, FR, RL, RR), |output| <= max */
    int32_t (*read_encoder)(void *context, int wheel);         /* cumulative counts, positive forwards */
    size_t (*serial_read)(void *context, uint8_t *buffer, size_t capacity); /* what is waiting; never blocks */
    void (*serial_write)(void *context, const uint8_t *data, size_t length);
    uint32_t (*millis)(void *context);                         /* a millisecond clock, wrapping */
} ugv_hal;

typedef struct {
    ugv_pi_gains gains;
    ugv_geometry geometry;            /* reported by INFO; the PC's kinematics must match */
    uint16_t counts_per_revolution;   /* encoder counts per wheel revolution */
    uint16_t watchdog_ms;             /* stop without a valid command for this long [ms] */
    uint16_t control_period_ms;       /* PI loop period [ms] */
    uint16_t speed_window;            /* control periods the speed estimate spans, 1..UGV_MAX_SPEED_WINDOW */
    char name[UGV_NAME_SIZE];         /* reported by INFO */
} ugv_config;

typedef struct {
    uint32_t commands, feedbacks, infos, watchdog_trips;
} ugv_counters;

typedef struct {
    ugv_config config;
    ugv_hal hal;
    ugv_decoder decoder;
    ugv_counters counters;
    float reference[UGV_WHEELS];      /* [rad/s] */
    float speed[UGV_WHEELS];          /* estimated [rad/s] */
    ugv_pi loop[UGV_WHEELS];
    int32_t history[UGV_MAX_SPEED_WINDOW][UGV_WHEELS]; /* counts at the last control ticks */
    uint16_t history_at, history_filled;
    int32_t feedback_counts[UGV_WHEELS]; /* counts at the previous feedback */
    uint32_t feedback_ms, last_control_ms, last_command_ms;
    uint16_t sequence;
    uint8_t watchdog_tripped, report_watchdog;
} ugv_firmware;

/* A configuration with the defaults of cosim.wheels.WheelParams and cosim.parameters.UgvParams. */
ugv_config ugv_default_config(void);
/* 1 if ``config`` is usable (gains finite, limits > 0, window within bounds), else 0. */
int ugv_config_valid(const ugv_config *config);
/* Start: references zero, motors off; the watchdog runs from now. */
void ugv_firmware_init(ugv_firmware *firmware, const ugv_config *config, const ugv_hal *hal);
void ugv_firmware_poll(ugv_firmware *firmware);

#endif
