/* The robot's firmware (ugv_firmware.h). */
#include "ugv_firmware.h"

#define TWO_PI 6.28318530717958647692f

ugv_config ugv_default_config(void) {
    ugv_config c;
    int i;
    c.gains.kp = 5.0f;      /* cosim.wheels.WheelParams: kp, ki, max_voltage */
    c.gains.ki = 100.0f;
    c.gains.max_output = 24.0f;
    c.geometry.wheel_radius = 0.05f; /* cosim.parameters.UgvParams: wheel_radius, lx, ly */
    c.geometry.lx = 0.15f;
    c.geometry.ly = 0.15f;
    c.counts_per_revolution = 4096;
    c.watchdog_ms = 250;
    c.control_period_ms = 1;
    c.speed_window = 10;
    for (i = 0; i < (int)UGV_NAME_SIZE; ++i) c.name[i] = 0;
    return c;
}

static int finite_positive(float v) { return v > 0.0f && v < 1e30f; }

int ugv_config_valid(const ugv_config *c) {
    return finite_positive(c->gains.kp) && c->gains.ki >= 0.0f && c->gains.ki < 1e30f &&
           finite_positive(c->gains.max_output) && finite_positive(c->geometry.wheel_radius) &&
           finite_positive(c->geometry.lx + c->geometry.ly) && c->counts_per_revolution > 0 && c->watchdog_ms > 0 &&
           c->control_period_ms > 0 && c->speed_window >= 1 && c->speed_window <= UGV_MAX_SPEED_WINDOW;
}

static uint32_t now_ms(ugv_firmware *f) { return f->hal.millis(f->hal.context); }

static void stop_wheels(ugv_firmware *f) {
    int i;
    for (i = 0; i < UGV_WHEELS; ++i) {
        f->reference[i] = 0.0f;
        ugv_pi_reset(&f->loop[i]);
        f->hal.set_motor(f->hal.context, i, 0.0f);
    }
}

void ugv_firmware_init(ugv_firmware *f, const ugv_config *config, const ugv_hal *hal) {
    int i, k;
    f->config = *config;
    f->hal = *hal;
    ugv_decoder_init(&f->decoder);
    f->counters.commands = f->counters.feedbacks = f->counters.infos = f->counters.watchdog_trips = 0;
    f->sequence = 0;
    f->last_command_ms = f->last_control_ms = f->feedback_ms = now_ms(f);
    f->watchdog_tripped = 0;
    f->report_watchdog = 0;
    f->history_at = 0;
    f->history_filled = 0;
    for (i = 0; i < UGV_WHEELS; ++i) {
        f->speed[i] = 0.0f;
        f->feedback_counts[i] = hal->read_encoder(hal->context, i);
        for (k = 0; k < UGV_MAX_SPEED_WINDOW; ++k) f->history[k][i] = f->feedback_counts[i];
    }
    stop_wheels(f);
}

static void send(ugv_firmware *f, const ugv_message *m) {
    uint8_t frame[UGV_MAX_FRAME + 1];
    size_t length = ugv_encode(m, frame, sizeof frame);
    if (length > 0) f->hal.serial_write(f->hal.context, frame, length);
}

static float radians(const ugv_firmware *f, int32_t counts) {
    return (float)counts * TWO_PI / (float)f->config.counts_per_revolution;
}

static void answer_command(ugv_firmware *f, const ugv_message *command, uint32_t now) {
    ugv_message m;
    uint32_t elapsed = now - f->feedback_ms;
    int i;
    m.type = UGV_FEEDBACK;
    m.sequence = ++f->sequence;
    m.timestamp_us = now * 1000u;
    for (i = 0; i < UGV_WHEELS; ++i) {
        int32_t counts = f->hal.read_encoder(f->hal.context, i);
        m.as.feedback.encoder_counts[i] = counts;
        /* the mean speed since the previous feedback; the loop's estimate if no time has passed */
        m.as.feedback.wheel_speeds[i] = elapsed > 0 ? radians(f, counts - f->feedback_counts[i]) * 1000.0f / (float)elapsed
                                                    : f->speed[i];
        f->feedback_counts[i] = counts;
    }
    f->feedback_ms = now;
    m.as.feedback.answered_sequence = command->sequence;
    m.as.feedback.flags = f->report_watchdog ? UGV_FLAG_WATCHDOG : 0u;
    f->report_watchdog = 0;
    send(f, &m);
    f->counters.feedbacks++;
}

static void answer_info(ugv_firmware *f, uint32_t now) {
    ugv_message m;
    int i;
    m.type = UGV_INFO;
    m.sequence = ++f->sequence;
    m.timestamp_us = now * 1000u;
    m.as.info.firmware_major = UGV_FIRMWARE_MAJOR;
    m.as.info.firmware_minor = UGV_FIRMWARE_MINOR;
    m.as.info.firmware_patch = UGV_FIRMWARE_PATCH;
    m.as.info.wheels = UGV_WHEELS;
    m.as.info.watchdog_ms = f->config.watchdog_ms;
    m.as.info.counts_per_revolution = f->config.counts_per_revolution;
    m.as.info.wheel_radius = f->config.geometry.wheel_radius;
    m.as.info.lx = f->config.geometry.lx;
    m.as.info.ly = f->config.geometry.ly;
    for (i = 0; i < (int)UGV_NAME_SIZE; ++i) m.as.info.name[i] = f->config.name[i];
    send(f, &m);
    f->counters.infos++;
}

static int finite(float v) { return v == v && v < 1e30f && v > -1e30f; }

static void on_message(ugv_firmware *f, const ugv_message *m, uint32_t now) {
    int i, ok = 1;
    if (m->type == UGV_INFO_REQUEST) {
        answer_info(f, now);
        return;
    }
    if (m->type != UGV_COMMAND) return; /* a feedback or info sent to the robot: ignored */
    for (i = 0; i < UGV_WHEELS; ++i) ok = ok && finite(m->as.command.wheel_speeds[i]);
    if (!ok) return; /* a NaN or infinite reference is never acted on */
    for (i = 0; i < UGV_WHEELS; ++i) f->reference[i] = m->as.command.wheel_speeds[i];
    f->counters.commands++;
    f->last_command_ms = now;
    if (f->watchdog_tripped) f->report_watchdog = 1;
    f->watchdog_tripped = 0;
    answer_command(f, m, now);
}

static void read_serial(ugv_firmware *f) {
    uint8_t buffer[64];
    ugv_message message;
    size_t n, i;
    while ((n = f->hal.serial_read(f->hal.context, buffer, sizeof buffer)) > 0) {
        for (i = 0; i < n; ++i) {
            if (ugv_decoder_push(&f->decoder, buffer[i], &message)) on_message(f, &message, now_ms(f));
        }
        if (n < sizeof buffer) break;
    }
}

/* One control period: the speed estimate from the encoders, then (unless the watchdog holds the wheels)
 * the PI loops and the motor outputs. */
static void control(ugv_firmware *f, int drive) {
    uint16_t window = f->config.speed_window, oldest, span;
    float dt = (float)f->config.control_period_ms / 1000.0f;
    int i;
    f->history_at = (uint16_t)((f->history_at + 1) % UGV_MAX_SPEED_WINDOW);
    if (f->history_filled < window) f->history_filled++;
    span = f->history_filled;
    oldest = (uint16_t)((f->history_at + UGV_MAX_SPEED_WINDOW - span) % UGV_MAX_SPEED_WINDOW);
    for (i = 0; i < UGV_WHEELS; ++i) {
        int32_t counts = f->hal.read_encoder(f->hal.context, i);
        float output = 0.0f;
        f->history[f->history_at][i] = counts;
        f->speed[i] = radians(f, counts - f->history[oldest][i]) / ((float)span * dt);
        if (drive) output = ugv_pi_update(&f->config.gains, &f->loop[i], f->reference[i], f->speed[i], dt);
        f->hal.set_motor(f->hal.context, i, output);
    }
}

void ugv_firmware_poll(ugv_firmware *f) {
    uint32_t now;
    read_serial(f);
    now = now_ms(f);
    if ((uint32_t)(now - f->last_command_ms) > f->config.watchdog_ms && !f->watchdog_tripped) {
        f->watchdog_tripped = 1;
        f->counters.watchdog_trips++;
        stop_wheels(f);
    }
    while ((uint32_t)(now - f->last_control_ms) >= f->config.control_period_ms) {
        f->last_control_ms += f->config.control_period_ms;
        control(f, !f->watchdog_tripped);
    }
}
