/* A flat C ABI over the firmware's codec, for the cross-tests with the Python codec (tests/test_firmware.py,
 * through ctypes). Not part of the firmware. */
#include <string.h>

#include "../core/ugv_protocol.h"

/* Encode a message given as flat fields: values[0..] holds the payload fields in wire order
 * (command: 4 speeds; feedback: 4 speeds, 4 counts, answered sequence, flags; info: 3 version numbers,
 * wheels, watchdog_ms, counts_per_revolution, radius, lx, ly). Returns the frame length, 0 if refused. */
size_t shim_encode(int type, unsigned sequence, unsigned long timestamp_us, const double *values, const char *name,
                   unsigned char *frame, size_t capacity) {
    ugv_message m;
    int i;
    memset(&m, 0, sizeof m);
    m.type = (uint8_t)type;
    m.sequence = (uint16_t)sequence;
    m.timestamp_us = (uint32_t)timestamp_us;
    if (type == UGV_COMMAND) {
        for (i = 0; i < 4; ++i) m.as.command.wheel_speeds[i] = (float)values[i];
    } else if (type == UGV_FEEDBACK) {
        for (i = 0; i < 4; ++i) m.as.feedback.wheel_speeds[i] = (float)values[i];
        for (i = 0; i < 4; ++i) m.as.feedback.encoder_counts[i] = (int32_t)values[4 + i];
        m.as.feedback.answered_sequence = (uint16_t)values[8];
        m.as.feedback.flags = (uint8_t)values[9];
    } else if (type == UGV_INFO) {
        m.as.info.firmware_major = (uint8_t)values[0];
        m.as.info.firmware_minor = (uint8_t)values[1];
        m.as.info.firmware_patch = (uint8_t)values[2];
        m.as.info.wheels = (uint8_t)values[3];
        m.as.info.watchdog_ms = (uint16_t)values[4];
        m.as.info.counts_per_revolution = (uint16_t)values[5];
        m.as.info.wheel_radius = (float)values[6];
        m.as.info.lx = (float)values[7];
        m.as.info.ly = (float)values[8];
        for (i = 0; i < (int)UGV_NAME_SIZE && name[i]; ++i) m.as.info.name[i] = name[i];
    }
    return ugv_encode(&m, frame, capacity);
}

/* Decode one frame (without its delimiter) into flat fields as shim_encode takes them, plus the header:
 * header[0] type, header[1] sequence, header[2] timestamp. Returns 1, or 0 if dropped. */
int shim_decode(const unsigned char *frame, size_t length, double *header, double *values, char *name) {
    ugv_message m;
    int i;
    if (!ugv_decode_frame(frame, length, &m)) return 0;
    header[0] = m.type;
    header[1] = m.sequence;
    header[2] = m.timestamp_us;
    if (m.type == UGV_COMMAND) {
        for (i = 0; i < 4; ++i) values[i] = m.as.command.wheel_speeds[i];
    } else if (m.type == UGV_FEEDBACK) {
        for (i = 0; i < 4; ++i) values[i] = m.as.feedback.wheel_speeds[i];
        for (i = 0; i < 4; ++i) values[4 + i] = m.as.feedback.encoder_counts[i];
        values[8] = m.as.feedback.answered_sequence;
        values[9] = m.as.feedback.flags;
    } else if (m.type == UGV_INFO) {
        values[0] = m.as.info.firmware_major;
        values[1] = m.as.info.firmware_minor;
        values[2] = m.as.info.firmware_patch;
        values[3] = m.as.info.wheels;
        values[4] = m.as.info.watchdog_ms;
        values[5] = m.as.info.counts_per_revolution;
        values[6] = m.as.info.wheel_radius;
        values[7] = m.as.info.lx;
        values[8] = m.as.info.ly;
        for (i = 0; i < (int)UGV_NAME_SIZE; ++i) name[i] = m.as.info.name[i];
    }
    return 1;
}

/* Feed a byte stream through one decoder; the types of the valid messages go to ``types`` (at most
 * ``capacity``); returns how many, and the decoder's counters. */
size_t shim_stream(const unsigned char *data, size_t length, int *types, size_t capacity, unsigned long *ok,
                   unsigned long *dropped) {
    ugv_decoder d;
    ugv_message m;
    size_t i, n = 0;
    ugv_decoder_init(&d);
    for (i = 0; i < length; ++i) {
        if (ugv_decoder_push(&d, data[i], &m) && n < capacity) types[n++] = m.type;
    }
    *ok = d.frames_ok;
    *dropped = d.frames_dropped;
    return n;
}
