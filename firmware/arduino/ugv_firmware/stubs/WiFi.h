// A stand-in for the ESP32 core's WiFi.h: declarations only (see Arduino.h here).
#pragma once
#include "Arduino.h"

#define WL_CONNECTED 3
class WiFiClient {
public:
    explicit operator bool();
    bool connected();
    int available();
    int read();
    size_t write(const uint8_t *data, size_t length);
    void setNoDelay(bool on);
};
class WiFiServer {
public:
    explicit WiFiServer(uint16_t port);
    void begin();
    WiFiClient available();
};
class WiFiClass {
public:
    bool softAP(const char *ssid, const char *password);
    int begin(const char *ssid, const char *password);
    int status();
};
extern WiFiClass WiFi;
