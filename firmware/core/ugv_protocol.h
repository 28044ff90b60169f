/* The PC <-> UGV wire protocol of docs/protocol.md, for the robot's side.
 *
 * A frame on the wire is COBS(body || crc16) || 0x00. The body is
 *   version u8 | type u8 | sequence u16 | timestamp_us u32 | payload   (little-endian)
 * and crc16 is CRC-16/CCITT-FALSE of the body, big-endian.
 *
 * Freestanding C99: no heap, no stdio, fixed-size buffers. Every function is
 * total: bad input gives 0 (nothing encoded, frame dropped), never undefined behaviour.
 */
#ifndef UGV_PROTOCOL_H
#define UGV_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#define UGV_PROTOCOL_VERSION 1u
#define UGV_WHEELS 4 /* FL, FR, RL, RR */

enum ugv_message_type {
    UGV_COMMAND = 1,      /* PC -> robot: four wheel speed references [rad/s] */
    UGV_FEEDBACK = 2,     /* robot -> PC: speeds, encoder counts, answered sequence, flags */
    UGV_INFO_REQUEST = 3, /* PC -> robot: no payload */
    UGV_INFO = 4          /* robot -> PC: firmware version, geometry, watchdog, name */
};

#define UGV_FLAG_WATCHDOG 0x01u /* the wheels were stopped: no valid command in time */
#define UGV_FLAG_FAULT 0x02u

#define UGV_HEADER_SIZE 8u
#define UGV_COMMAND_PAYLOAD 16u
#define UGV_FEEDBACK_PAYLOAD 35u
#define UGV_INFO_PAYLOAD 36u
#define UGV_NAME_SIZE 16u
/* Longest encoded frame (without its delimiter) a receiver accepts; longer runs are discarded. */
#define UGV_MAX_FRAME 128u
/* Largest body: header + the largest payload. */
#define UGV_MAX_BODY (UGV_HEADER_SIZE + UGV_INFO_PAYLOAD)

typedef struct {
    float wheel_speeds[UGV_WHEELS]; /* [rad/s] */
} ugv_command;

typedef struct {
    float wheel_speeds[UGV_WHEELS];   /* measured [rad/s] */
    int32_t encoder_counts[UGV_WHEELS];
    uint16_t answered_sequence;       /* the command this answers */
    uint8_t flags;                    /* UGV_FLAG_* */
} ugv_feedback;

typedef struct {
    uint8_t firmware_major, firmware_minor, firmware_patch;
    uint8_t wheels;                   /* UGV_WHEELS */
    uint16_t watchdog_ms;             /* [ms] */
    uint16_t counts_per_revolution;
    float wheel_radius, lx, ly;       /* [m] */
    char name[UGV_NAME_SIZE];         /* zero-padded ASCII */
} ugv_info;

typedef struct {
    uint8_t type;                     /* enum ugv_message_type */
    uint16_t sequence;
    uint32_t timestamp_us;
    union {
        ugv_command command;
        ugv_feedback feedback;
        ugv_info info;
    } as;
} ugv_message;

/* CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final xor): 0x29B1 on "123456789". */
uint16_t ugv_crc16(const uint8_t *data, size_t length);

/* COBS: encode ``length`` bytes into ``out`` (at most ``capacity``); returns the encoded length, 0 if it
 * does not fit. Decode: returns the decoded length, 0 if ``in`` is not valid COBS or does not fit. */
size_t ugv_cobs_encode(const uint8_t *in, size_t length, uint8_t *out, size_t capacity);
size_t ugv_cobs_decode(const uint8_t *in, size_t length, uint8_t *out, size_t capacity);

/* The frame of ``message`` with its 0x00 delimiter; returns its length, 0 if the type is unknown or it does
 * not fit in ``capacity`` (UGV_MAX_FRAME + 1 always suffices). */
size_t ugv_encode(const ugv_message *message, uint8_t *frame, size_t capacity);

/* One frame without its delimiter -> message; returns 1, or 0 (message untouched) if the frame fails its
 * COBS, length, CRC, version or type check. */
int ugv_decode_frame(const uint8_t *frame, size_t length, ugv_message *message);

/* Stream decoder: push bytes as they arrive. A run of more than UGV_MAX_FRAME bytes without a delimiter is
 * one dropped frame, and everything up to the next delimiter is skipped (resynchronisation). */
typedef struct {
    uint8_t buffer[UGV_MAX_FRAME];
    size_t length;
    uint8_t skipping;
    uint32_t frames_ok;
    uint32_t frames_dropped;
} ugv_decoder;

void ugv_decoder_init(ugv_decoder *decoder);
/* Returns 1 when ``byte`` completed a valid frame (then ``message`` holds it), else 0. */
int ugv_decoder_push(ugv_decoder *decoder, uint8_t byte, ugv_message *message);

#endif
