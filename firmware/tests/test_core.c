/* Unit tests of the firmware core (firmware/core), run by `make -C firmware test` and tests/test_firmware.py.
 * A failed check prints its file, line and expression; the exit code is the number of failures. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "../core/ugv_firmware.h"

static int failures = 0, checks = 0;
#define CHECK(expr)                                                                    \
    do {                                                                               \
        ++checks;                                                                      \
        if (!(expr)) {                                                                 \
            ++failures;                                                                \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #expr); \
        }                                                                              \
    } while (0)
#define NEAR(a, b, tol) (fabs((double)(a) - (double)(b)) <= (tol))

static void test_crc_check_value(void) {
    CHECK(ugv_crc16((const uint8_t *)"123456789", 9) == 0x29B1);
    CHECK(ugv_crc16((const uint8_t *)"", 0) == 0xFFFF);
}

static int cobs_round_trip(const uint8_t *data, size_t n) {
    uint8_t encoded[400], decoded[400];
    size_t e = ugv_cobs_encode(data, n, encoded, sizeof encoded), d, i;
    if (e == 0) return 0;
    for (i = 0; i < e; ++i) if (encoded[i] == 0) return 0; /* no zero byte survives */
    d = ugv_cobs_decode(encoded, e, decoded, sizeof decoded);
    return d == n && memcmp(decoded, data, n) == 0;
}

static void test_cobs_edge_cases(void) {
    uint8_t data[300], out[8];
    size_t i;
    uint32_t seed = 12345;
    static const uint8_t zero_encoded[] = {0x01, 0x01}, bad_zero[] = {0x03, 0x11, 0x00}, truncated[] = {0x05, 0x11};
    memset(data, 0, sizeof data);
    CHECK(ugv_cobs_encode(data, 1, out, sizeof out) == 2 && memcmp(out, zero_encoded, 2) == 0); /* one zero */
    CHECK(cobs_round_trip(data, 1));
    CHECK(cobs_round_trip(data, 200));                           /* all zeros */
    for (i = 0; i < sizeof data; ++i) data[i] = (uint8_t)(1 + i % 255);
    CHECK(cobs_round_trip(data, 253));
    CHECK(cobs_round_trip(data, 254));                           /* one full block */
    CHECK(cobs_round_trip(data, 255));
    CHECK(cobs_round_trip(data, 300));
    {
        uint8_t encoded[400];
        CHECK(ugv_cobs_encode(data, 254, encoded, sizeof encoded) == 255); /* no code byte after a final full block */
        CHECK(encoded[0] == 0xFF);
    }
    for (i = 0; i < 200; ++i) { /* random data with zeros */
        size_t n = 1 + (seed = seed * 1103515245u + 12345u) % 280, k;
        for (k = 0; k < n; ++k) data[k] = (uint8_t)((seed = seed * 1103515245u + 12345u) >> 16) & ((k % 3) ? 0xFF : 0x0F);
        CHECK(cobs_round_trip(data, n));
    }
    CHECK(ugv_cobs_decode(bad_zero, sizeof bad_zero, out, sizeof out) == 0);
    CHECK(ugv_cobs_decode(truncated, sizeof truncated, out, sizeof out) == 0);
    CHECK(ugv_cobs_encode(data, 100, out, sizeof out) == 0); /* does not fit: nothing */
}

static ugv_message command_message(void) {
    ugv_message m;
    m.type = UGV_COMMAND;
    m.sequence = 1;
    m.timestamp_us = 50000;
    m.as.command.wheel_speeds[0] = 1.0f;
    m.as.command.wheel_speeds[1] = -1.0f;
    m.as.command.wheel_speeds[2] = 2.5f;
    m.as.command.wheel_speeds[3] = 0.0f;
    return m;
}

static void test_reference_frames_of_the_protocol_document(void) {
    /* docs/protocol.md, "Test vectors" (python -m cosim.wire) */
    static const uint8_t command[] = {0x04, 0x01, 0x01, 0x01, 0x03, 0x50, 0xc3, 0x01, 0x01, 0x01, 0x03, 0x80, 0x3f, 0x01,
                                      0x03, 0x80, 0xbf, 0x01, 0x03, 0x20, 0x40, 0x01, 0x01, 0x01, 0x03, 0x99, 0x99, 0x00};
    static const uint8_t feedback[] = {0x04, 0x01, 0x02, 0x07, 0x03, 0x4a, 0xc4, 0x01, 0x01, 0x01, 0x01, 0x02, 0x3f, 0x01,
                                       0x01, 0x02, 0xbf, 0x01, 0x03, 0x10, 0x40, 0x01, 0x01, 0x01, 0x02, 0x64, 0x01, 0x01,
                                       0x07, 0x9c, 0xff, 0xff, 0xff, 0xc2, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x02, 0x01,
                                       0x04, 0x01, 0x24, 0x57, 0x00};
    uint8_t frame[UGV_MAX_FRAME + 1];
    ugv_message m = command_message(), f;
    size_t n = ugv_encode(&m, frame, sizeof frame);
    CHECK(n == sizeof command && memcmp(frame, command, n) == 0);
    f.type = UGV_FEEDBACK;
    f.sequence = 7;
    f.timestamp_us = 50250;
    f.as.feedback.wheel_speeds[0] = 0.5f;
    f.as.feedback.wheel_speeds[1] = -0.5f;
    f.as.feedback.wheel_speeds[2] = 2.25f;
    f.as.feedback.wheel_speeds[3] = 0.0f;
    f.as.feedback.encoder_counts[0] = 100;
    f.as.feedback.encoder_counts[1] = -100;
    f.as.feedback.encoder_counts[2] = 450;
    f.as.feedback.encoder_counts[3] = 0;
    f.as.feedback.answered_sequence = 1;
    f.as.feedback.flags = UGV_FLAG_WATCHDOG;
    n = ugv_encode(&f, frame, sizeof frame);
    CHECK(n == sizeof feedback && memcmp(frame, feedback, n) == 0);
}

static void test_every_message_type_round_trips(void) {
    uint8_t frame[UGV_MAX_FRAME + 1];
    ugv_message in, out;
    int type, i;
    for (type = UGV_COMMAND; type <= UGV_INFO; ++type) {
        size_t n;
        memset(&in, 0, sizeof in);
        in.type = (uint8_t)type;
        in.sequence = 0xFFFE;
        in.timestamp_us = 0xFFFFFFF0u;
        for (i = 0; i < UGV_WHEELS; ++i) {
            in.as.feedback.wheel_speeds[i] = -3.25f * (float)(i + 1); /* the same bytes as the command's */
            in.as.feedback.encoder_counts[i] = -2000000000 + i;
        }
        if (type == UGV_FEEDBACK) {
            in.as.feedback.answered_sequence = 0xABCD;
            in.as.feedback.flags = UGV_FLAG_WATCHDOG | UGV_FLAG_FAULT;
        }
        if (type == UGV_INFO) {
            in.as.info.firmware_major = 1; in.as.info.firmware_minor = 2; in.as.info.firmware_patch = 3;
            in.as.info.wheels = 4; in.as.info.watchdog_ms = 250; in.as.info.counts_per_revolution = 4096;
            in.as.info.wheel_radius = 0.05f; in.as.info.lx = 0.15f; in.as.info.ly = 0.125f;
            memcpy(in.as.info.name, "robot-2", 8);
        }
        n = ugv_encode(&in, frame, sizeof frame);
        CHECK(n > 0 && frame[n - 1] == 0);
        memset(&out, 0x55, sizeof out);
        CHECK(ugv_decode_frame(frame, n - 1, &out) == 1);
        CHECK(out.type == type && out.sequence == 0xFFFE && out.timestamp_us == 0xFFFFFFF0u);
        if (type == UGV_COMMAND) CHECK(memcmp(out.as.command.wheel_speeds, in.as.command.wheel_speeds, 16) == 0);
        if (type == UGV_FEEDBACK) { /* field by field: the struct has padding */
            CHECK(memcmp(out.as.feedback.wheel_speeds, in.as.feedback.wheel_speeds, 16) == 0);
            CHECK(memcmp(out.as.feedback.encoder_counts, in.as.feedback.encoder_counts, 16) == 0);
            CHECK(out.as.feedback.answered_sequence == 0xABCD && out.as.feedback.flags == 3);
        }
        if (type == UGV_INFO) CHECK(memcmp(&out.as.info, &in.as.info, sizeof in.as.info) == 0);
    }
    in.type = 9;
    CHECK(ugv_encode(&in, frame, sizeof frame) == 0); /* an unknown type is not encoded */
    in = command_message();
    CHECK(ugv_encode(&in, frame, 10) == 0);            /* nor one that does not fit */
}

static size_t push_all(ugv_decoder *d, const uint8_t *bytes, size_t n, ugv_message *last) {
    size_t i, got = 0;
    for (i = 0; i < n; ++i) got += (size_t)ugv_decoder_push(d, bytes[i], last);
    return got;
}

static void test_decoder_drops_and_counts_bad_frames_and_resynchronises(void) {
    uint8_t frame[UGV_MAX_FRAME + 1], bad[UGV_MAX_FRAME + 1], garbage[300];
    ugv_message m = command_message(), out;
    ugv_decoder d;
    size_t n = ugv_encode(&m, frame, sizeof frame), i;
    ugv_decoder_init(&d);
    CHECK(push_all(&d, frame, n, &out) == 1 && out.sequence == 1 && d.frames_ok == 1);
    memcpy(bad, frame, n);
    bad[9] ^= 0x40;                                     /* one bit of the payload: the CRC fails */
    CHECK(push_all(&d, bad, n, &out) == 0 && d.frames_dropped == 1);
    CHECK(push_all(&d, frame + 5, n - 5, &out) == 0 && d.frames_dropped == 2); /* truncated at the front */
    memcpy(bad, frame, n);
    bad[n - 3] = 0;                                      /* cut short: ends early, then a stray tail */
    CHECK(push_all(&d, bad, n, &out) == 0 && d.frames_dropped == 4);
    for (i = 0; i < sizeof garbage; ++i) garbage[i] = (uint8_t)(1 + i % 250); /* 300 bytes, no delimiter */
    CHECK(push_all(&d, garbage, sizeof garbage, &out) == 0 && d.frames_dropped == 5); /* one drop, then skipped */
    CHECK(push_all(&d, (const uint8_t *)"\0", 1, &out) == 0 && d.frames_dropped == 5); /* ends the discarded run */
    CHECK(push_all(&d, (const uint8_t *)"\0\0", 2, &out) == 0 && d.frames_dropped == 5); /* empty frames: nothing */
    CHECK(push_all(&d, frame, n, &out) == 1 && d.frames_ok == 2);  /* resynchronised */
    {   /* a valid CRC over a wrong version, and over an unknown type */
        uint8_t raw[UGV_HEADER_SIZE + UGV_COMMAND_PAYLOAD + 2];
        size_t e;
        uint16_t crc;
        size_t length = ugv_cobs_decode(frame, n - 1, raw, sizeof raw);
        int variant;
        for (variant = 0; variant < 3; ++variant) {
            uint8_t copy[sizeof raw], encoded[UGV_MAX_FRAME];
            size_t body = length - 2;
            memcpy(copy, raw, length);
            if (variant == 0) copy[0] = 2;               /* version 2 */
            if (variant == 1) copy[1] = 7;               /* type 7 */
            if (variant == 2) body -= 4;                 /* a command 4 bytes short */
            crc = ugv_crc16(copy, body);
            copy[body] = (uint8_t)(crc >> 8);
            copy[body + 1] = (uint8_t)crc;
            e = ugv_cobs_encode(copy, body + 2, encoded, sizeof encoded);
            CHECK(e > 0 && ugv_decode_frame(encoded, e, &out) == 0);
        }
    }
}

static void test_kinematics_match_cosim_ugv(void) {
    ugv_geometry g = {0.05f, 0.15f, 0.15f};
    float w[4], body[3];
    ugv_inverse_kinematics(&g, 0.1f, 0.0f, 0.0f, w);    /* straight ahead: all wheels alike */
    CHECK(NEAR(w[0], 2.0, 1e-6) && NEAR(w[1], 2.0, 1e-6) && NEAR(w[2], 2.0, 1e-6) && NEAR(w[3], 2.0, 1e-6));
    ugv_inverse_kinematics(&g, 0.0f, 0.1f, 0.0f, w);    /* sideways left: FL and RR backwards */
    CHECK(NEAR(w[0], -2.0, 1e-6) && NEAR(w[1], 2.0, 1e-6) && NEAR(w[2], 2.0, 1e-6) && NEAR(w[3], -2.0, 1e-6));
    ugv_inverse_kinematics(&g, 0.0f, 0.0f, 1.0f, w);    /* turning left: the left wheels back, k/r = 6 */
    CHECK(NEAR(w[0], -6.0, 1e-5) && NEAR(w[1], 6.0, 1e-5) && NEAR(w[2], -6.0, 1e-5) && NEAR(w[3], 6.0, 1e-5));
    ugv_inverse_kinematics(&g, 0.03f, -0.02f, 0.4f, w);
    ugv_forward_kinematics(&g, w, body);                 /* the forward kinematics inverts it */
    CHECK(NEAR(body[0], 0.03, 1e-6) && NEAR(body[1], -0.02, 1e-6) && NEAR(body[2], 0.4, 1e-6));
}

static void test_pi_loop_does_not_wind_up(void) {
    ugv_pi_gains gains = {5.0f, 100.0f, 24.0f};
    ugv_pi pi = {0.0f};
    int k;
    for (k = 0; k < 1000; ++k) CHECK(ugv_pi_update(&gains, &pi, 100.0f, 0.0f, 1e-3f) == 24.0f); /* saturated */
    CHECK(pi.integral == 0.0f);                          /* the integrator held still while saturated */
    CHECK(NEAR(ugv_pi_update(&gains, &pi, 1.0f, 1.0f, 1e-3f), 0.0, 1e-9)); /* no error, no integral: 0 */
    CHECK(ugv_pi_update(&gains, &pi, 1.0f, 0.5f, 0.1f) > 2.5f - 1e-6f && NEAR(pi.integral, 0.05, 1e-7));
}

/* -- the firmware on a fake board ---------------------------------------------------------- */
typedef struct {
    uint32_t now;
    float motor[4];
    int32_t counts[4];
    uint8_t in[512], out[2048];
    size_t in_length, in_at, out_length;
} fake_board;

static void fake_set_motor(void *c, int wheel, float output) { ((fake_board *)c)->motor[wheel] = output; }
static int32_t fake_read_encoder(void *c, int wheel) { return ((fake_board *)c)->counts[wheel]; }
static size_t fake_read(void *c, uint8_t *buffer, size_t capacity) {
    fake_board *b = c;
    size_t n = b->in_length - b->in_at;
    if (n > capacity) n = capacity;
    memcpy(buffer, b->in + b->in_at, n);
    b->in_at += n;
    return n;
}
static void fake_write(void *c, const uint8_t *data, size_t length) {
    fake_board *b = c;
    if (b->out_length + length <= sizeof b->out) {
        memcpy(b->out + b->out_length, data, length);
        b->out_length += length;
    }
}
static uint32_t fake_millis(void *c) { return ((fake_board *)c)->now; }

static void send_to(fake_board *b, const ugv_message *m) {
    b->in_length = ugv_encode(m, b->in, sizeof b->in);
    b->in_at = 0;
}

static int last_reply(fake_board *b, ugv_message *reply) {
    ugv_decoder d;
    size_t i;
    int got = 0;
    ugv_decoder_init(&d);
    for (i = 0; i < b->out_length; ++i) got |= ugv_decoder_push(&d, b->out[i], reply);
    b->out_length = 0;
    return got;
}

static void test_firmware_answers_commands_runs_the_loops_and_trips_its_watchdog(void) {
    fake_board board;
    ugv_hal hal = {0};
    ugv_config config = ugv_default_config();
    ugv_firmware fw;
    ugv_message command = command_message(), reply, request;
    int k;
    memset(&board, 0, sizeof board);
    board.now = 1000;
    hal.context = &board; hal.set_motor = fake_set_motor; hal.read_encoder = fake_read_encoder;
    hal.serial_read = fake_read; hal.serial_write = fake_write; hal.millis = fake_millis;
    CHECK(ugv_config_valid(&config));
    ugv_firmware_init(&fw, &config, &hal);
    send_to(&board, &command);
    ugv_firmware_poll(&fw);
    CHECK(last_reply(&board, &reply) && reply.type == UGV_FEEDBACK && reply.as.feedback.answered_sequence == 1);
    CHECK(reply.as.feedback.flags == 0 && fw.counters.commands == 1);
    board.now += 5;
    ugv_firmware_poll(&fw);                              /* 5 control periods: the loops drive the motors */
    CHECK(board.motor[0] > 0.0f && board.motor[1] < 0.0f && board.motor[2] > 0.0f && board.motor[3] == 0.0f);
    for (k = 0; k < 4; ++k) board.counts[k] = 4096;      /* one revolution in the next 50 ms */
    board.now += 50;
    command.sequence = 2;
    send_to(&board, &command);
    ugv_firmware_poll(&fw);
    CHECK(last_reply(&board, &reply) && reply.as.feedback.encoder_counts[0] == 4096);
    CHECK(NEAR(reply.as.feedback.wheel_speeds[0], 6.2831853 / 0.055, 1e-3)); /* mean since the last feedback */
    board.now += 251;                                    /* no command for 251 ms */
    ugv_firmware_poll(&fw);
    CHECK(fw.counters.watchdog_trips == 1 && fw.watchdog_tripped);
    CHECK(board.motor[0] == 0.0f && board.motor[1] == 0.0f && board.motor[2] == 0.0f && fw.reference[0] == 0.0f);
    board.now += 100;
    ugv_firmware_poll(&fw);
    CHECK(board.motor[0] == 0.0f && fw.counters.watchdog_trips == 1); /* held, counted once */
    command.sequence = 3;
    command.as.command.wheel_speeds[0] = NAN;            /* never acted on */
    send_to(&board, &command);
    ugv_firmware_poll(&fw);
    CHECK(!last_reply(&board, &reply) && fw.watchdog_tripped && fw.counters.commands == 2);
    command = command_message();
    command.sequence = 4;
    send_to(&board, &command);
    ugv_firmware_poll(&fw);
    CHECK(last_reply(&board, &reply) && (reply.as.feedback.flags & UGV_FLAG_WATCHDOG)); /* reported once */
    CHECK(!fw.watchdog_tripped && fw.reference[0] == 1.0f);
    command.sequence = 5;
    send_to(&board, &command);
    ugv_firmware_poll(&fw);
    CHECK(last_reply(&board, &reply) && reply.as.feedback.flags == 0);
    memset(&request, 0, sizeof request);
    request.type = UGV_INFO_REQUEST;
    request.sequence = 9;
    send_to(&board, &request);
    ugv_firmware_poll(&fw);
    CHECK(last_reply(&board, &reply) && reply.type == UGV_INFO && reply.as.info.watchdog_ms == 250);
    CHECK(reply.as.info.firmware_major == UGV_FIRMWARE_MAJOR && reply.as.info.counts_per_revolution == 4096);
    CHECK(NEAR(reply.as.info.wheel_radius, 0.05, 1e-7) && NEAR(reply.as.info.lx, 0.15, 1e-7));
    board.in[0] = 0x42;                                  /* garbage is dropped and counted */
    board.in[1] = 0x00;
    board.in_length = 2;
    board.in_at = 0;
    ugv_firmware_poll(&fw);
    CHECK(fw.decoder.frames_dropped == 1 && !last_reply(&board, &reply));
    config.speed_window = 0;
    CHECK(!ugv_config_valid(&config));
}

int main(void) {
    test_crc_check_value();
    test_cobs_edge_cases();
    test_reference_frames_of_the_protocol_document();
    test_every_message_type_round_trips();
    test_decoder_drops_and_counts_bad_frames_and_resynchronises();
    test_kinematics_match_cosim_ugv();
    test_pi_loop_does_not_wind_up();
    test_firmware_answers_commands_runs_the_loops_and_trips_its_watchdog();
    printf("%d checks, %d failed\n", checks, failures);
    return failures;
}
