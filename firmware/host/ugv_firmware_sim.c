/* ugv-firmware-sim: the robot firmware (firmware/core) on a PC, with simulated motors and encoders.
 *
 * It serves the wire protocol on a new pseudo-terminal (default) or on a TCP port of 127.0.0.1
 * (--tcp PORT, 0 for a free one) and prints where on its first line: the pty's device path, or
 * socket://127.0.0.1:PORT (a pyserial URL). The motors are those of cosim.wheels: per wheel
 * tau dw/dt = K V - w (K = 1 rad/s per V, tau = 0.05 s), the encoders count floor(q N / 2 pi); the
 * ground pose integrates (1 - slip) times the forward kinematics of the wheel speeds (--slip), and
 * --truth-log FILE writes it as CSV "time,x,y,theta,vx,vy" at every answered command.
 *
 *   ugv-firmware-sim [--tcp PORT] [--duration S] [--slip F] [--start X Y THETA] [--truth-log FILE]
 *
 * It exits when the duration is over, the PC closes the link, or on SIGINT / SIGTERM (exit 0), and
 * prints its counters on stderr. Bad options: one line on stderr, exit 2.
 */
#define _GNU_SOURCE /* ptsname_r, cfmakeraw */
#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "../core/ugv_firmware.h"

#define MOTOR_GAIN 1.0    /* [rad/s per V], cosim.wheels.WheelParams.motor_gain */
#define MOTOR_TAU 0.05    /* [s], cosim.wheels.WheelParams.motor_time_constant */
#define PHYSICS_STEP 1e-3 /* [s] */

typedef struct {
    int fd;                 /* the link: pty master or TCP connection */
    int closed;             /* the PC closed the link */
    double voltage[UGV_WHEELS], speed[UGV_WHEELS], angle[UGV_WHEELS];
    double pose[3], velocity[2];
    double slip;
    uint16_t counts_per_revolution;
    ugv_geometry geometry;
    struct timespec start;
} board;

static volatile sig_atomic_t stop_requested = 0;
static void on_signal(int signum) { (void)signum; stop_requested = 1; }

static double seconds_since(const struct timespec *start) {
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)(now.tv_sec - start->tv_sec) + 1e-9 * (double)(now.tv_nsec - start->tv_nsec);
}

/* -- the hardware interface, simulated ----------------------------------------------------- */
static void set_motor(void *context, int wheel, float output) { ((board *)context)->voltage[wheel] = output; }

static int32_t read_encoder(void *context, int wheel) {
    board *b = context;
    return (int32_t)floor(b->angle[wheel] * b->counts_per_revolution / (2.0 * M_PI));
}

static size_t serial_read(void *context, uint8_t *buffer, size_t capacity) {
    board *b = context;
    ssize_t n;
    if (b->closed) return 0;
    n = read(b->fd, buffer, capacity);
    if (n > 0) return (size_t)n;
    if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) b->closed = 1;
    return 0;
}

static void serial_write(void *context, const uint8_t *data, size_t length) {
    board *b = context;
    while (length > 0 && !b->closed) {
        ssize_t n = write(b->fd, data, length);
        if (n > 0) {
            data += n;
            length -= (size_t)n;
        } else if (n < 0 && errno != EAGAIN && errno != EINTR) {
            b->closed = 1;
        }
    }
}

static uint32_t millis(void *context) {
    return (uint32_t)(uint64_t)(seconds_since(&((board *)context)->start) * 1000.0);
}

/* -- the physics --------------------------------------------------------------------------- */
static void physics_step(board *b, double h) {
    float wheels[UGV_WHEELS], body[3];
    double c, s;
    int i;
    for (i = 0; i < UGV_WHEELS; ++i) {
        b->speed[i] += h * (MOTOR_GAIN * b->voltage[i] - b->speed[i]) / MOTOR_TAU;
        b->angle[i] += h * b->speed[i];
        wheels[i] = (float)b->speed[i];
    }
    ugv_forward_kinematics(&b->geometry, wheels, body);
    c = cos(b->pose[2]);
    s = sin(b->pose[2]);
    b->velocity[0] = (1.0 - b->slip) * (c * body[0] - s * body[1]);
    b->velocity[1] = (1.0 - b->slip) * (s * body[0] + c * body[1]);
    b->pose[0] += h * b->velocity[0];
    b->pose[1] += h * b->velocity[1];
    b->pose[2] += h * (1.0 - b->slip) * body[2];
}

/* -- the link ------------------------------------------------------------------------------ */
static int open_pty(char *path, size_t capacity) {
    int fd = posix_openpt(O_RDWR | O_NOCTTY);
    struct termios raw;
    if (fd < 0 || grantpt(fd) != 0 || unlockpt(fd) != 0 || ptsname_r(fd, path, capacity) != 0) return -1;
    if (tcgetattr(fd, &raw) == 0) {
        cfmakeraw(&raw);
        tcsetattr(fd, TCSANOW, &raw);
    }
    { /* the other end raw too, so that the PC's bytes pass unchanged before it opens the device */
        int slave = open(path, O_RDWR | O_NOCTTY);
        if (slave >= 0 && tcgetattr(slave, &raw) == 0) {
            cfmakeraw(&raw);
            tcsetattr(slave, TCSANOW, &raw);
        }
        /* kept open: without a holder, reading the master fails with EIO until the PC opens the device */
        (void)slave;
    }
    return fd;
}

static int listen_tcp(int port, int *bound_port) {
    struct sockaddr_in address;
    socklen_t size = sizeof address;
    int one = 1, fd = socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0) return -1;
    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    memset(&address, 0, sizeof address);
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK); /* 127.0.0.1 only */
    address.sin_port = htons((uint16_t)port);
    if (bind(fd, (struct sockaddr *)&address, sizeof address) != 0 || listen(fd, 1) != 0 ||
        getsockname(fd, (struct sockaddr *)&address, &size) != 0) {
        close(fd);
        return -1;
    }
    *bound_port = ntohs(address.sin_port);
    return fd;
}

/* -- options ------------------------------------------------------------------------------- */
typedef struct {
    int tcp_port; /* -1: pty */
    double duration, slip, start[3];
    const char *truth_log;
} options;

static int number(const char *text, double *value) {
    char *end;
    *value = strtod(text, &end);
    return end != text && *end == 0 && isfinite(*value);
}

static int parse(int argc, char **argv, options *o) {
    int i;
    o->tcp_port = -1;
    o->duration = -1.0;
    o->slip = 0.0;
    o->start[0] = o->start[1] = o->start[2] = 0.0;
    o->truth_log = NULL;
    for (i = 1; i < argc; ++i) {
        double v;
        if (strcmp(argv[i], "--tcp") == 0 && i + 1 < argc && number(argv[i + 1], &v) && v >= 0 && v < 65536 && v == floor(v)) {
            o->tcp_port = (int)v;
            ++i;
        } else if (strcmp(argv[i], "--duration") == 0 && i + 1 < argc && number(argv[i + 1], &v) && v > 0) {
            o->duration = v;
            ++i;
        } else if (strcmp(argv[i], "--slip") == 0 && i + 1 < argc && number(argv[i + 1], &v) && v >= 0 && v < 1) {
            o->slip = v;
            ++i;
        } else if (strcmp(argv[i], "--start") == 0 && i + 3 < argc && number(argv[i + 1], &o->start[0]) &&
                   number(argv[i + 2], &o->start[1]) && number(argv[i + 3], &o->start[2])) {
            i += 3;
        } else if (strcmp(argv[i], "--truth-log") == 0 && i + 1 < argc) {
            o->truth_log = argv[++i];
        } else {
            fprintf(stderr, "ugv-firmware-sim: error: bad option %s (allowed: --tcp PORT (0..65535), --duration S (> 0), "
                            "--slip F (0 <= F < 1), --start X Y THETA, --truth-log FILE)\n", argv[i]);
            return 0;
        }
    }
    return 1;
}

int main(int argc, char **argv) {
    options o;
    board b;
    ugv_firmware firmware;
    ugv_config config = ugv_default_config();
    ugv_hal hal;
    FILE *truth = NULL;
    char where[128];
    int listener = -1;
    uint32_t answered = 0;
    double simulated = 0.0, first_answer = -1.0;
    if (!parse(argc, argv, &o)) return 2;
    memset(&b, 0, sizeof b);
    b.slip = o.slip;
    b.pose[0] = o.start[0];
    b.pose[1] = o.start[1];
    b.pose[2] = o.start[2];
    b.counts_per_revolution = config.counts_per_revolution;
    b.geometry = config.geometry;
    memcpy(config.name, "firmware-sim", sizeof "firmware-sim"); /* zero-padded to UGV_NAME_SIZE */
    if (o.truth_log && !(truth = fopen(o.truth_log, "w"))) {
        fprintf(stderr, "ugv-firmware-sim: error: --truth-log %s: cannot be written: %s\n", o.truth_log, strerror(errno));
        return 2;
    }
    if (truth) fprintf(truth, "time,x,y,theta,vx,vy\n");
    if (o.tcp_port >= 0) {
        int port = 0;
        listener = listen_tcp(o.tcp_port, &port);
        if (listener < 0) {
            fprintf(stderr, "ugv-firmware-sim: error: cannot listen on 127.0.0.1:%d: %s\n", o.tcp_port, strerror(errno));
            return 2;
        }
        snprintf(where, sizeof where, "socket://127.0.0.1:%d", port);
    } else if ((b.fd = open_pty(where, sizeof where)) < 0) {
        fprintf(stderr, "ugv-firmware-sim: error: cannot open a pseudo-terminal: %s\n", strerror(errno));
        return 2;
    }
    printf("%s\n", where);
    fflush(stdout);
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    signal(SIGPIPE, SIG_IGN);
    clock_gettime(CLOCK_MONOTONIC, &b.start);
    if (listener >= 0) { /* one PC, as one serial cable */
        struct pollfd waiting = {listener, POLLIN, 0};
        int one = 1;
        while (!stop_requested && poll(&waiting, 1, 100) == 0) {
            if (o.duration > 0 && seconds_since(&b.start) >= o.duration) break;
        }
        if (stop_requested || !(waiting.revents & POLLIN)) return 0;
        b.fd = accept(listener, NULL, NULL);
        if (b.fd < 0) return 1;
        setsockopt(b.fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    }
    fcntl(b.fd, F_SETFL, fcntl(b.fd, F_GETFL) | O_NONBLOCK);
    hal.context = &b;
    hal.set_motor = set_motor;
    hal.read_encoder = read_encoder;
    hal.serial_read = serial_read;
    hal.serial_write = serial_write;
    hal.millis = millis;
    ugv_firmware_init(&firmware, &config, &hal);
    while (!stop_requested && !b.closed) {
        struct pollfd link = {b.fd, POLLIN, 0};
        double now;
        poll(&link, 1, 1);
        now = seconds_since(&b.start);
        if (o.duration > 0 && now >= o.duration) break;
        while (simulated + PHYSICS_STEP <= now) { /* the motors between the firmware's looks */
            physics_step(&b, PHYSICS_STEP);
            simulated += PHYSICS_STEP;
        }
        ugv_firmware_poll(&firmware);
        if (truth && firmware.counters.feedbacks != answered) {
            answered = firmware.counters.feedbacks;
            if (first_answer < 0) first_answer = now;
            fprintf(truth, "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g\n", now - first_answer, b.pose[0], b.pose[1], b.pose[2],
                    b.velocity[0], b.velocity[1]);
        }
    }
    if (truth) fclose(truth);
    fprintf(stderr, "commands %u, answers %u, infos %u, watchdog trips %u, frames dropped %u\n",
            (unsigned)firmware.counters.commands, (unsigned)firmware.counters.feedbacks, (unsigned)firmware.counters.infos,
            (unsigned)firmware.counters.watchdog_trips, (unsigned)firmware.decoder.frames_dropped);
    return 0;
}
