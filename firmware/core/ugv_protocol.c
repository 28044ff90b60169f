/* The wire protocol (ugv_protocol.h, docs/protocol.md). */
#include "ugv_protocol.h"

uint16_t ugv_crc16(const uint8_t *data, size_t length) {
    uint16_t crc = 0xFFFFu;
    size_t i;
    int bit;
    for (i = 0; i < length; ++i) {
        crc ^= (uint16_t)((uint16_t)data[i] << 8);
        for (bit = 0; bit < 8; ++bit) {
            crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
        }
    }
    return crc;
}

size_t ugv_cobs_encode(const uint8_t *in, size_t length, uint8_t *out, size_t capacity) {
    size_t read, write = 1, code_at = 0;
    uint8_t code = 1;
    if (capacity == 0) return 0;
    for (read = 0; read < length; ++read) {
        if (in[read] == 0) {
            out[code_at] = code;
            code = 1;
            if (write >= capacity) return 0;
            code_at = write++;
            continue;
        }
        if (write >= capacity) return 0;
        out[write++] = in[read];
        if (++code == 0xFF && read + 1 < length) { /* a full block: the next one starts (none after the end) */
            out[code_at] = code;
            code = 1;
            if (write >= capacity) return 0;
            code_at = write++;
        }
    }
    out[code_at] = code;
    return write;
}

size_t ugv_cobs_decode(const uint8_t *in, size_t length, uint8_t *out, size_t capacity) {
    size_t read = 0, write = 0;
    while (read < length) {
        uint8_t code = in[read++];
        uint8_t k;
        if (code == 0) return 0; /* a zero inside a frame is not COBS */
        for (k = 1; k < code; ++k) {
            if (read >= length || in[read] == 0 || write >= capacity) return 0;
            out[write++] = in[read++];
        }
        if (code != 0xFF && read < length) {
            if (write >= capacity) return 0;
            out[write++] = 0;
        }
    }
    return write;
}

/* -- little-endian fields ------------------------------------------------------------------ */
static void put_u16(uint8_t *p, uint16_t v) { p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); }
static void put_u32(uint8_t *p, uint32_t v) {
    p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); p[2] = (uint8_t)(v >> 16); p[3] = (uint8_t)(v >> 24);
}
static void put_f32(uint8_t *p, float v) {
    union { float f; uint32_t u; } bits;
    bits.f = v;
    put_u32(p, bits.u);
}
static uint16_t get_u16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }
static uint32_t get_u32(const uint8_t *p) {
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}
static float get_f32(const uint8_t *p) {
    union { float f; uint32_t u; } bits;
    bits.u = get_u32(p);
    return bits.f;
}

static size_t payload_size(uint8_t type) {
    switch (type) {
    case UGV_COMMAND: return UGV_COMMAND_PAYLOAD;
    case UGV_FEEDBACK: return UGV_FEEDBACK_PAYLOAD;
    case UGV_INFO_REQUEST: return 0;
    case UGV_INFO: return UGV_INFO_PAYLOAD;
    default: return (size_t)-1;
    }
}

static void put_payload(const ugv_message *m, uint8_t *p) {
    int i;
    switch (m->type) {
    case UGV_COMMAND:
        for (i = 0; i < UGV_WHEELS; ++i) put_f32(p + 4 * i, m->as.command.wheel_speeds[i]);
        break;
    case UGV_FEEDBACK:
        for (i = 0; i < UGV_WHEELS; ++i) put_f32(p + 4 * i, m->as.feedback.wheel_speeds[i]);
        for (i = 0; i < UGV_WHEELS; ++i) put_u32(p + 16 + 4 * i, (uint32_t)m->as.feedback.encoder_counts[i]);
        put_u16(p + 32, m->as.feedback.answered_sequence);
        p[34] = m->as.feedback.flags;
        break;
    case UGV_INFO:
        p[0] = m->as.info.firmware_major; p[1] = m->as.info.firmware_minor; p[2] = m->as.info.firmware_patch;
        p[3] = m->as.info.wheels;
        put_u16(p + 4, m->as.info.watchdog_ms);
        put_u16(p + 6, m->as.info.counts_per_revolution);
        put_f32(p + 8, m->as.info.wheel_radius); put_f32(p + 12, m->as.info.lx); put_f32(p + 16, m->as.info.ly);
        for (i = 0; i < (int)UGV_NAME_SIZE; ++i) p[20 + i] = (uint8_t)m->as.info.name[i];
        break;
    default:
        break;
    }
}

static void get_payload(const uint8_t *p, ugv_message *m) {
    int i;
    switch (m->type) {
    case UGV_COMMAND:
        for (i = 0; i < UGV_WHEELS; ++i) m->as.command.wheel_speeds[i] = get_f32(p + 4 * i);
        break;
    case UGV_FEEDBACK:
        for (i = 0; i < UGV_WHEELS; ++i) m->as.feedback.wheel_speeds[i] = get_f32(p + 4 * i);
        for (i = 0; i < UGV_WHEELS; ++i) m->as.feedback.encoder_counts[i] = (int32_t)get_u32(p + 16 + 4 * i);
        m->as.feedback.answered_sequence = get_u16(p + 32);
        m->as.feedback.flags = p[34];
        break;
    case UGV_INFO:
        m->as.info.firmware_major = p[0]; m->as.info.firmware_minor = p[1]; m->as.info.firmware_patch = p[2];
        m->as.info.wheels = p[3];
        m->as.info.watchdog_ms = get_u16(p + 4);
        m->as.info.counts_per_revolution = get_u16(p + 6);
        m->as.info.wheel_radius = get_f32(p + 8); m->as.info.lx = get_f32(p + 12); m->as.info.ly = get_f32(p + 16);
        for (i = 0; i < (int)UGV_NAME_SIZE; ++i) m->as.info.name[i] = (char)p[20 + i];
        break;
    default:
        break;
    }
}

size_t ugv_encode(const ugv_message *message, uint8_t *frame, size_t capacity) {
    uint8_t raw[UGV_MAX_BODY + 2];
    size_t payload = payload_size(message->type), body, encoded;
    uint16_t crc;
    if (payload == (size_t)-1) return 0;
    body = UGV_HEADER_SIZE + payload;
    raw[0] = (uint8_t)UGV_PROTOCOL_VERSION;
    raw[1] = message->type;
    put_u16(raw + 2, message->sequence);
    put_u32(raw + 4, message->timestamp_us);
    put_payload(message, raw + UGV_HEADER_SIZE);
    crc = ugv_crc16(raw, body);
    raw[body] = (uint8_t)(crc >> 8);
    raw[body + 1] = (uint8_t)crc;
    if (capacity < 2) return 0;
    encoded = ugv_cobs_encode(raw, body + 2, frame, capacity - 1);
    if (encoded == 0) return 0;
    frame[encoded] = 0;
    return encoded + 1;
}

int ugv_decode_frame(const uint8_t *frame, size_t length, ugv_message *message) {
    uint8_t raw[UGV_MAX_BODY + 2];
    size_t size, body, payload;
    if (length == 0 || length > UGV_MAX_FRAME) return 0;
    size = ugv_cobs_decode(frame, length, raw, sizeof raw);
    if (size < UGV_HEADER_SIZE + 2) return 0;
    body = size - 2;
    if (ugv_crc16(raw, body) != (uint16_t)((raw[body] << 8) | raw[body + 1])) return 0;
    if (raw[0] != UGV_PROTOCOL_VERSION) return 0;
    payload = payload_size(raw[1]);
    if (payload == (size_t)-1 || body != UGV_HEADER_SIZE + payload) return 0;
    message->type = raw[1];
    message->sequence = get_u16(raw + 2);
    message->timestamp_us = get_u32(raw + 4);
    get_payload(raw + UGV_HEADER_SIZE, message);
    return 1;
}

void ugv_decoder_init(ugv_decoder *decoder) {
    decoder->length = 0;
    decoder->skipping = 0;
    decoder->frames_ok = 0;
    decoder->frames_dropped = 0;
}

int ugv_decoder_push(ugv_decoder *decoder, uint8_t byte, ugv_message *message) {
    if (byte != 0) {
        if (decoder->skipping) return 0;
        if (decoder->length >= UGV_MAX_FRAME) { /* too long without a delimiter: garbage */
            decoder->frames_dropped++;
            decoder->skipping = 1;
            decoder->length = 0;
            return 0;
        }
        decoder->buffer[decoder->length++] = byte;
        return 0;
    }
    if (decoder->skipping) { /* the delimiter that ends the discarded run */
        decoder->skipping = 0;
        return 0;
    }
    if (decoder->length == 0) return 0; /* an empty frame (two delimiters) carries nothing */
    {
        size_t length = decoder->length;
        decoder->length = 0;
        if (ugv_decode_frame(decoder->buffer, length, message)) {
            decoder->frames_ok++;
            return 1;
        }
        decoder->frames_dropped++;
        return 0;
    }
}
