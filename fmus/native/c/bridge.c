/* UgvSerialBridge.fmu's model: a robot over a serial link or TCP in place of Ugv.fmu.
 *
 * The link: ``port`` is a serial device (raw 8N1 at ``baud``) or socket://HOST:PORT (TCP, no delay). The
 * frames are firmware/core's protocol (ugv_protocol.c, the code the robot runs; docs/protocol.md).
 * Each doStep(t, h): the command u (saturated, ugv_saturate) is integrated into a velocity reference as in
 * the paper, v_ref = v_0 + u (t - t_0), v_0 the measured velocity when the command last changed (input hold
 * true: v_ref = 0); ugv_wheel_speeds turns it into four wheel-speed references, sent as a COMMAND; the
 * robot's FEEDBACK (its measured wheel speeds) moves the odometry (ugv_odometry_step). No answer to this
 * step's command within ``reply_timeout``, or a link that fails, is fmi2Discard naming the robot, the port
 * and the time. fmi2Terminate (and fmi2Reset, fmi2FreeInstance) commands the wheels to stop and closes it.
 * Vectors (model_variables.h): P = UGV_FMU_PARAMETERS, U = ax, ay, alpha, Y = UGV_FMU_OUTPUTS; the
 * generated functions are cosim.ugv.ugv_fmu_functions and bridge_functions. No heap memory in doStep.
 */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "cosim_fmu.h"
#include "bridge_generated.h"
#include "ugv_protocol.h"

/* The model's state (FMU state): the robot's motion s, the velocity reference, the last command, and the link's
 * counters, as doubles. */
enum { S_MOTION = 0, S_VREF = 6, S_LAST = 9, S_HAS_LAST = 12, S_SEQUENCE = 13, S_ROUND_TRIP = 14, S_WHEELS = 15,
       S_HAS_WHEELS = 19, S_DROPPED = 20 };
#define SOCKET_PREFIX "socket://"
#define CONNECT_TIMEOUT_S 5.0

/* What the bridge holds outside the FMU state: the open link and its stream decoder. */
typedef struct {
    int fd;
    ugv_decoder decoder;
} Link;

static double *state(Instance *instance) { return instance->data.state; }

static const char *port_of(const Instance *instance) { return instance->data.strings[S_PORT]; }

static double now_s(void) {
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
}

static void parameters(const Instance *instance, double *p) { cosim_gather(instance, P_INDEX, N_P, p, 0); }

/* The outputs of the motion s: Ugv.fmu's (under the command, 0 while held), the wheel references sent last,
 * the link's counters. */
static int write_outputs(Instance *instance, const double *s, int commanded) {
    const Link *link = (const Link *)instance->model_private;
    double p[N_P], u[N_U] = {0.0, 0.0, 0.0}, y[N_Y];
    const double *arg[3];
    double *res[1];
    parameters(instance, p);
    if (commanded && instance->data.booleans[B_HOLD] == 0) cosim_gather(instance, U_INDEX, N_U, u, 1);
    arg[0] = s; arg[1] = u; arg[2] = p;
    res[0] = y;
    if (call_ugv_outputs(arg, res) != 0) return 1;
    cosim_scatter(instance, Y_INDEX, N_Y, y);
    if (commanded && state(instance)[S_HAS_WHEELS] != 0.0) {
        instance->data.reals[R_WHEEL_FL] = state(instance)[S_WHEELS + 0];
        instance->data.reals[R_WHEEL_FR] = state(instance)[S_WHEELS + 1];
        instance->data.reals[R_WHEEL_RL] = state(instance)[S_WHEELS + 2];
        instance->data.reals[R_WHEEL_RR] = state(instance)[S_WHEELS + 3];
    }
    instance->data.reals[R_LINK_ROUND_TRIP] = commanded ? state(instance)[S_ROUND_TRIP] : 0.0;
    /* the decoder's count while the link is open (a failed step's bad frames count too), else the last one kept */
    instance->data.integers[I_LINK_FRAMES_DROPPED] =
        link != NULL ? (int)link->decoder.frames_dropped : commanded ? (int)state(instance)[S_DROPPED] : 0;
    return 0;
}

static int start(Instance *instance, double *s) {
    double p[N_P];
    const double *arg[1];
    double *res[1];
    parameters(instance, p);
    arg[0] = p;
    res[0] = s;
    return call_ugv_start(arg, res);
}

static int model_initial_outputs(Instance *instance) {
    double s0[6];
    return start(instance, s0) != 0 || write_outputs(instance, s0, 0) != 0;
}

static speed_t baud_code(int baud) {
    static const struct { int rate; speed_t code; } RATES[] = {
        {1200, B1200}, {2400, B2400}, {4800, B4800}, {9600, B9600}, {19200, B19200}, {38400, B38400},
        {57600, B57600}, {115200, B115200}, {230400, B230400},
#ifdef B460800
        {460800, B460800}, {500000, B500000}, {921600, B921600}, {1000000, B1000000}, {2000000, B2000000},
        {3000000, B3000000}, {4000000, B4000000},
#endif
    };
    size_t k;
    for (k = 0; k < sizeof RATES / sizeof RATES[0]; k++) {
        if (RATES[k].rate == baud) return RATES[k].code;
    }
    return (speed_t)-1;
}

/* A serial device in raw 8N1 mode at ``baud``; the descriptor, or -1 with the reason logged. */
static int open_serial(Instance *instance, const char *port, int baud) {
    struct termios settings;
    speed_t code = baud_code(baud);
    int fd = open(port, O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (fd < 0) {
        cosim_log(instance, fmi2Error, "cannot open the robot's port '%s': %s", port, strerror(errno));
        return -1;
    }
    if (!isatty(fd) || tcgetattr(fd, &settings) != 0) {
        cosim_log(instance, fmi2Error, "cannot open the robot's port '%s': not a serial device (give a device, or "
                  SOCKET_PREFIX "HOST:PORT)", port);
        close(fd);
        return -1;
    }
    if (code == (speed_t)-1) {
        cosim_log(instance, fmi2Error, "baud = %d: not a rate of this machine's serial driver (standard rates "
                  "1200 .. 4000000 bit/s; the robots use 115200)", baud);
        close(fd);
        return -1;
    }
    settings.c_iflag &= ~(tcflag_t)(IGNBRK | BRKINT | PARMRK | ISTRIP | INLCR | IGNCR | ICRNL | IXON | IXOFF);
    settings.c_oflag &= ~(tcflag_t)OPOST;
    settings.c_lflag &= ~(tcflag_t)(ECHO | ECHONL | ICANON | ISIG | IEXTEN);
    settings.c_cflag &= ~(tcflag_t)(CSIZE | PARENB | CSTOPB);
    settings.c_cflag |= CS8 | CREAD | CLOCAL;
    settings.c_cc[VMIN] = 0;
    settings.c_cc[VTIME] = 0;
    if (cfsetispeed(&settings, code) != 0 || cfsetospeed(&settings, code) != 0 || tcsetattr(fd, TCSANOW, &settings) != 0) {
        cosim_log(instance, fmi2Error, "cannot set up the robot's port '%s': %s", port, strerror(errno));
        close(fd);
        return -1;
    }
    return fd;
}

/* A TCP connection to socket://HOST:PORT (within CONNECT_TIMEOUT_S); the descriptor, or -1 with the reason logged. */
static int open_socket(Instance *instance, const char *port) {
    char host[256], *colon;
    struct addrinfo hints, *found, *address;
    int fd = -1, status;
    strncpy(host, port + strlen(SOCKET_PREFIX), sizeof host - 1);
    host[sizeof host - 1] = '\0';
    colon = strrchr(host, ':');
    if (colon == NULL || colon == host || colon[1] == '\0') {
        cosim_log(instance, fmi2Error, "port = '%s': must read " SOCKET_PREFIX "HOST:PORT", port);
        return -1;
    }
    *colon = '\0';
    memset(&hints, 0, sizeof hints);
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    status = getaddrinfo(host, colon + 1, &hints, &found);
    if (status != 0) {
        cosim_log(instance, fmi2Error, "cannot open the robot's port '%s': %s", port, gai_strerror(status));
        return -1;
    }
    for (address = found; address != NULL && fd < 0; address = address->ai_next) {
        struct pollfd wait;
        int error = 0;
        socklen_t length = sizeof error;
        fd = socket(address->ai_family, address->ai_socktype, address->ai_protocol);
        if (fd < 0) continue;
        fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
        status = connect(fd, address->ai_addr, address->ai_addrlen);
        if (status != 0 && errno == EINPROGRESS) {
            wait.fd = fd;
            wait.events = POLLOUT;
            if (poll(&wait, 1, (int)(CONNECT_TIMEOUT_S * 1000)) != 1 ||
                getsockopt(fd, SOL_SOCKET, SO_ERROR, &error, &length) != 0 || error != 0) {
                errno = error != 0 ? error : ETIMEDOUT;
                close(fd);
                fd = -1;
            }
        } else if (status != 0) {
            int failed = errno;
            close(fd);
            fd = -1;
            errno = failed;
        }
    }
    freeaddrinfo(found);
    if (fd < 0) {
        cosim_log(instance, fmi2Error, "cannot open the robot's port '%s': %s", port, strerror(errno));
        return -1;
    }
    status = 1;
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &status, sizeof status);
    return fd;
}

static int model_setup(Instance *instance) {
    const char *port = port_of(instance);
    Link *link;
    int fd;
    if (port[0] == '\0') {
        cosim_log(instance, fmi2Error, "port is empty: give the robot's serial device or " SOCKET_PREFIX "HOST:PORT");
        return 1;
    }
    memset(state(instance), 0, N_STATE * sizeof(double));
    if (start(instance, state(instance) + S_MOTION) != 0) return 1;
    errno = 0;
    fd = strncmp(port, SOCKET_PREFIX, strlen(SOCKET_PREFIX)) == 0 ? open_socket(instance, port)
                                                                 : open_serial(instance, port, instance->data.integers[I_BAUD]);
    if (fd < 0) return 1;
    link = (Link *)cosim_allocate(instance, sizeof(Link));
    if (link == NULL) {
        close(fd);
        cosim_log(instance, fmi2Error, "out of memory for the link");
        return 1;
    }
    link->fd = fd;
    ugv_decoder_init(&link->decoder);
    instance->model_private = link;
    return 0;
}

static int model_outputs(Instance *instance) { return write_outputs(instance, state(instance) + S_MOTION, 1); }

/* Write the whole frame before ``deadline`` [s, monotonic]; 0 on success, else errno's value (ETIMEDOUT). */
static int send_frame(int fd, const uint8_t *frame, size_t length, double deadline) {
    size_t sent = 0;
    while (sent < length) {
        ssize_t n = write(fd, frame + sent, length - sent);
        if (n > 0) {
            sent += (size_t)n;
        } else if (n < 0 && (errno == EAGAIN || errno == EINTR)) {
            struct pollfd wait = {fd, POLLOUT, 0};
            double left = deadline - now_s();
            if (left <= 0.0) return ETIMEDOUT;
            poll(&wait, 1, (int)ceil(left * 1000.0));
        } else {
            return n < 0 ? errno : EIO;
        }
    }
    return 0;
}

/* The COMMAND frame of the next sequence number with ``wheels`` [rad/s] at time t [s]. */
static void command_wheels(Instance *instance, const double *wheels, double t, uint8_t *frame, size_t *length) {
    ugv_message message;
    int k;
    double *s = state(instance);
    s[S_SEQUENCE] = (double)(((unsigned int)s[S_SEQUENCE] + 1u) & 0xFFFFu);
    memset(&message, 0, sizeof message);
    message.type = UGV_COMMAND;
    message.sequence = (uint16_t)s[S_SEQUENCE];
    message.timestamp_us = (uint32_t)(uint64_t)(t * 1e6);
    for (k = 0; k < UGV_WHEELS; k++) message.as.command.wheel_speeds[k] = (float)wheels[k];
    *length = ugv_encode(&message, frame, UGV_MAX_FRAME + 1);
}

/* Send the wheel references for time t and wait for the answer to them: 0 with the measured wheel speeds in
 * ``measured``, else COSIM_DISCARD with the reason logged. */
static int exchange(Instance *instance, Link *link, const double *wheels, double t, double *measured) {
    uint8_t frame[UGV_MAX_FRAME + 1], incoming[4096];
    size_t length;
    double timeout = instance->data.reals[R_REPLY_TIMEOUT], sent = now_s(), deadline = sent + timeout;
    char text[40];
    int failure;
    command_wheels(instance, wheels, t, frame, &length);
    failure = send_frame(link->fd, frame, length, deadline);
    while (failure == 0) {
        struct pollfd wait = {link->fd, POLLIN, 0};
        double left = deadline - now_s();
        ssize_t n, k;
        if (left <= 0.0) break;
        if (poll(&wait, 1, (int)ceil(left * 1000.0)) <= 0) continue;
        n = read(link->fd, incoming, sizeof incoming);
        if (n == 0) failure = EPIPE; /* the other end closed the link */
        if (n < 0 && errno != EAGAIN && errno != EINTR) failure = errno;
        for (k = 0; k < n; k++) {
            ugv_message message;
            if (ugv_decoder_push(&link->decoder, incoming[k], &message) && message.type == UGV_FEEDBACK &&
                message.as.feedback.answered_sequence == (uint16_t)state(instance)[S_SEQUENCE]) {
                int w;
                for (w = 0; w < UGV_WHEELS; w++) measured[w] = message.as.feedback.wheel_speeds[w];
                state(instance)[S_ROUND_TRIP] = now_s() - sent;
                state(instance)[S_DROPPED] = (double)link->decoder.frames_dropped;
                return 0;
            }
        }
    }
    state(instance)[S_DROPPED] = (double)link->decoder.frames_dropped;
    if (failure != 0 && failure != ETIMEDOUT) {
        cosim_log(instance, fmi2Error, "robot on %s: link lost at t = %.6g s: %s", port_of(instance), t,
                  strerror(failure));
    } else {
        cosim_log(instance, fmi2Error, "robot on %s: no feedback within %s s at t = %.6g s (%u bad frames dropped so "
                  "far)", port_of(instance), cosim_real_text(timeout, text, sizeof text), t,
                  (unsigned int)link->decoder.frames_dropped);
    }
    return COSIM_DISCARD;
}

static int model_step(Instance *instance, double t, double h) {
    double p[N_P], raw[N_U], u[N_U], reference[6], wheels[UGV_WHEELS], measured[UGV_WHEELS], next[6];
    double *s = state(instance);
    const double *arg[4];
    double *res[1];
    Link *link = (Link *)instance->model_private;
    int k, changed = s[S_HAS_LAST] == 0.0, result;
    if (link == NULL) {
        cosim_log(instance, fmi2Error, "robot on %s: the link is closed", port_of(instance));
        return 1;
    }
    parameters(instance, p);
    cosim_gather(instance, U_INDEX, N_U, raw, 0);
    arg[0] = raw; arg[1] = p; res[0] = u;
    if (call_ugv_saturate(arg, res) != 0) return 1;
    for (k = 0; k < N_U; k++) changed = changed || u[k] != s[S_LAST + k];
    if (changed) memcpy(s + S_VREF, s + S_MOTION + 3, 3 * sizeof(double)); /* re-anchor on the measured velocity */
    memcpy(s + S_LAST, u, sizeof u);
    s[S_HAS_LAST] = 1.0;
    for (k = 0; k < 3; k++) s[S_VREF + k] = instance->data.booleans[B_HOLD] ? 0.0 : s[S_VREF + k] + u[k] * h;
    memcpy(reference, s + S_MOTION, sizeof reference);
    memcpy(reference + 3, s + S_VREF, 3 * sizeof(double));
    arg[0] = reference; arg[1] = p; res[0] = wheels;
    if (call_ugv_wheel_speeds(arg, res) != 0) return 1;
    result = exchange(instance, link, wheels, t, measured);
    if (result != 0) return result;
    arg[0] = s + S_MOTION; arg[1] = measured; arg[2] = &h; arg[3] = p; res[0] = next;
    if (call_ugv_odometry_step(arg, res) != 0) return 1;
    memcpy(s + S_MOTION, next, sizeof next);
    memcpy(s + S_WHEELS, wheels, sizeof wheels);
    s[S_HAS_WHEELS] = 1.0;
    return 0;
}

/* Command the wheels to stop (best effort, within the reply timeout) and close the link. */
static void model_release(Instance *instance) {
    Link *link = (Link *)instance->model_private;
    if (link == NULL) return;
    if (link->fd >= 0) {
        static const double STOP[UGV_WHEELS] = {0.0, 0.0, 0.0, 0.0};
        uint8_t frame[UGV_MAX_FRAME + 1];
        size_t length;
        command_wheels(instance, STOP, 0.0, frame, &length);
        send_frame(link->fd, frame, length, now_s() + instance->data.reals[R_REPLY_TIMEOUT]);
        close(link->fd);
    }
    cosim_free(instance, link);
}

const ModelDefinition MODEL = {model_initial_outputs, model_setup, model_outputs, model_step, model_release};
