// The UGV firmware on an Arduino board: the C core of firmware/core (in src/, a link to it) behind the
// board's pins. Serves the wire protocol of docs/protocol.md
//   - over WiFi (UGV_TRANSPORT_WIFI, the default; an ESP32): a TCP server on port UGV_TCP_PORT of the
//     robot's own access point (or of your network with UGV_WIFI_STATION), as the paper's robots receive
//     serial packets over WiFi; the PC connects with `cosim run ... --hil ugv2=socket://192.168.4.1:3333`;
//   - over USB serial (UGV_TRANSPORT_USB): at UGV_BAUD; the PC uses the serial device (/dev/ttyUSB0).
// Wiring (edit the pin table below): per wheel, a PWM pin and a direction pin to an H-bridge driver, and
// the two encoder channels A, B. Flash: Arduino IDE or `arduino-cli compile --fbqn esp32:esp32:esp32`
// then `arduino-cli upload`. Check the link from the PC: `cosim robot-check PORT --spin`.
#if !defined(UGV_TRANSPORT_WIFI) && !defined(UGV_TRANSPORT_USB)
#define UGV_TRANSPORT_WIFI
#endif

#include <Arduino.h>
#ifdef UGV_TRANSPORT_WIFI
#include <WiFi.h>
#endif

extern "C" {
#include "src/ugv_firmware.h"
}

#define UGV_BAUD 115200
#define UGV_TCP_PORT 3333
#define UGV_WIFI_SSID "ugv2"         // the access point's name (or your network's, with UGV_WIFI_STATION)
#define UGV_WIFI_PASSWORD "balloon-hil" // at least 8 characters
#define UGV_PWM_MAX 255               // analogWrite's full scale

// FL, FR, RL, RR: PWM, direction, encoder A, encoder B (ESP32 GPIO numbers; change for your board)
static const uint8_t PWM_PIN[UGV_WHEELS] = {25, 26, 27, 14};
static const uint8_t DIR_PIN[UGV_WHEELS] = {33, 32, 12, 13};
static const uint8_t ENC_A_PIN[UGV_WHEELS] = {34, 36, 18, 21};
static const uint8_t ENC_B_PIN[UGV_WHEELS] = {35, 39, 19, 22};
static const int8_t MOTOR_SIGN[UGV_WHEELS] = {1, -1, 1, -1}; // right-side motors are mounted mirrored

static volatile int32_t encoder_counts[UGV_WHEELS];
static ugv_firmware firmware;

// Quadrature decoding, one interrupt per edge of channel A (x2): B's level says the direction.
template <int W>
static void on_encoder_edge() {
    bool a = digitalRead(ENC_A_PIN[W]) != 0, b = digitalRead(ENC_B_PIN[W]) != 0;
    encoder_counts[W] += (a == b) ? MOTOR_SIGN[W] : -MOTOR_SIGN[W];
}

static void set_motor(void *, int wheel, float output) {
    // output is in [-max_output, max_output] of the configuration: here PWM counts
    float signed_output = output * MOTOR_SIGN[wheel];
    int duty = (int)(signed_output < 0 ? -signed_output : signed_output);
    if (duty > UGV_PWM_MAX) duty = UGV_PWM_MAX;
    digitalWrite(DIR_PIN[wheel], signed_output < 0 ? HIGH : LOW);
    analogWrite(PWM_PIN[wheel], duty);
}

static int32_t read_encoder(void *, int wheel) {
    noInterrupts();
    int32_t counts = encoder_counts[wheel];
    interrupts();
    return counts;
}

static uint32_t clock_millis(void *) { return millis(); }

#ifdef UGV_TRANSPORT_WIFI
static WiFiServer server(UGV_TCP_PORT);
static WiFiClient pc;

static size_t serial_read(void *, uint8_t *buffer, size_t capacity) {
    if (!pc || !pc.connected()) {
        pc = server.available(); // the next PC that connects
        if (pc) pc.setNoDelay(true);
        return 0;
    }
    size_t n = 0;
    while (n < capacity && pc.available() > 0) buffer[n++] = (uint8_t)pc.read();
    return n;
}

static void serial_write(void *, const uint8_t *data, size_t length) {
    if (pc && pc.connected()) pc.write(data, length);
}
#else
static size_t serial_read(void *, uint8_t *buffer, size_t capacity) {
    size_t n = 0;
    while (n < capacity && Serial.available() > 0) buffer[n++] = (uint8_t)Serial.read();
    return n;
}

static void serial_write(void *, const uint8_t *data, size_t length) { Serial.write(data, length); }
#endif

void setup() {
    for (int w = 0; w < UGV_WHEELS; ++w) {
        pinMode(PWM_PIN[w], OUTPUT);
        pinMode(DIR_PIN[w], OUTPUT);
        pinMode(ENC_A_PIN[w], INPUT);
        pinMode(ENC_B_PIN[w], INPUT);
    }
    attachInterrupt(digitalPinToInterrupt(ENC_A_PIN[0]), on_encoder_edge<0>, CHANGE);
    attachInterrupt(digitalPinToInterrupt(ENC_A_PIN[1]), on_encoder_edge<1>, CHANGE);
    attachInterrupt(digitalPinToInterrupt(ENC_A_PIN[2]), on_encoder_edge<2>, CHANGE);
    attachInterrupt(digitalPinToInterrupt(ENC_A_PIN[3]), on_encoder_edge<3>, CHANGE);
#ifdef UGV_TRANSPORT_WIFI
#ifdef UGV_WIFI_STATION
    WiFi.begin(UGV_WIFI_SSID, UGV_WIFI_PASSWORD);
    while (WiFi.status() != WL_CONNECTED) delay(100);
#else
    WiFi.softAP(UGV_WIFI_SSID, UGV_WIFI_PASSWORD); // the robot is at 192.168.4.1
#endif
    server.begin();
#else
    Serial.begin(UGV_BAUD);
#endif
    ugv_config config = ugv_default_config();
    config.gains.kp = 20.0f;                 // PWM counts per rad/s: tune on the bench (cosim robot-check --spin)
    config.gains.ki = 200.0f;
    config.gains.max_output = UGV_PWM_MAX;
    config.counts_per_revolution = 1320;     // e.g. 11 pulses x 30:1 gearbox x 4 edges: yours
    config.control_period_ms = 5;
    config.speed_window = 8;
    const char name[] = "esp32-ugv";
    for (unsigned i = 0; i < sizeof name && i < UGV_NAME_SIZE; ++i) config.name[i] = name[i];
    ugv_hal hal = {nullptr, set_motor, read_encoder, serial_read, serial_write, clock_millis};
    ugv_firmware_init(&firmware, &config, &hal);
}

void loop() { ugv_firmware_poll(&firmware); }
