/* Profile.fmu's model: feed-forward UGV accelerations at the FMU's time.
 *
 * mode 'moves': the generated function of cosim.profiles.profile_fmu_functions (every UGV's rest-to-rest
 * move). mode 'table': rows "t q1x q1y ... qnx qny" (n = N_ROBOTS) read here
 * (';' or newlines between rows, spaces or commas between numbers, '#' comments), re-read at every output
 * (the table is a parameter: it never changes during a run). State: the mode and the table's quantity.
 */
#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cosim_fmu.h"
#include "profile_generated.h"

#define ROW (1 + 2 * N_ROBOTS) /* t and x, y per UGV */

enum { STATE_TABLE_MODE = 0, STATE_VELOCITY = 1 };

/* The next row of the table from *cursor: 1 with its numbers in row, 0 at the end, -1 if it is not ROW finite
 * numbers (then text holds the row for the message). Blank rows and '#' comments are skipped. */
static int next_row(const char **cursor, double *row, int *number, char *text, size_t size) {
    while (**cursor != '\0') {
        const char *start = *cursor, *end = start;
        size_t length;
        int count = 0, bad = 0;
        while (*end != '\0' && *end != ';' && *end != '\n') end++;
        *cursor = *end == '\0' ? end : end + 1;
        (*number)++;
        while (start < end && isspace((unsigned char)*start)) start++;
        if (start == end || *start == '#') continue;
        length = (size_t)(end - start);
        while (length > 0 && isspace((unsigned char)start[length - 1])) length--;
        snprintf(text, size, "%.*s", (int)(length < size - 1 ? length : size - 1), start);
        {
            char buffer[1024], *p, *stop;
            if (length >= sizeof buffer) return -1;
            memcpy(buffer, start, length);
            buffer[length] = '\0';
            for (p = buffer; *p; p++) if (*p == ',') *p = ' ';
            for (p = buffer; !bad;) {
                double value;
                while (isspace((unsigned char)*p)) p++;
                if (*p == '\0') break;
                value = strtod(p, &stop);
                if (stop == p) { bad = 1; break; }
                if (count < ROW) row[count] = value;
                if (!isfinite(value)) bad = 2;
                count++;
                p = stop;
            }
            if (bad == 1) return -2;
        }
        return bad || count != ROW ? -1 : 1;
    }
    return 0;
}

static int check_table(Instance *instance) {
    const char *cursor = instance->data.strings[S_TABLE], *quantity = instance->data.strings[S_TABLE_QUANTITY];
    double row[ROW], previous = -INFINITY;
    char text[128], message[2048] = "";
    size_t used = 0;
    int number = 0, rows = 0, problems = 0, increasing = 1, status;
    if (strcmp(quantity, "acceleration") != 0 && strcmp(quantity, "velocity") != 0) {
        used += (size_t)snprintf(message + used, sizeof message - used,
                                 "table quantity '%s': allowed: acceleration, velocity", quantity);
        problems++;
    }
    while ((status = next_row(&cursor, row, &number, text, sizeof text)) != 0) {
        if (status < 0) {
            if (used < sizeof message)
                used += (size_t)snprintf(message + used, sizeof message - used, status == -2 ?
                                         "%stable row %d '%s': not numbers" :
                                         "%stable row %d '%s': needs %d finite numbers (t and x, y per UGV)",
                                         problems ? "; " : "", number, text, ROW);
            problems++;
            continue;
        }
        if (!(row[0] > previous)) increasing = 0;
        previous = row[0];
        rows++;
    }
    if (rows == 0 && problems == 0) {
        used += (size_t)snprintf(message + used, sizeof message - used, "table: no rows");
        problems++;
    }
    if (rows > 1 && !increasing && used < sizeof message) {
        used += (size_t)snprintf(message + used, sizeof message - used, "%stable: times must increase strictly from "
                                 "row to row", problems ? "; " : "");
        problems++;
    }
    if (problems) cosim_log(instance, fmi2Error, "cannot initialise: %s", message);
    instance->data.state[STATE_VELOCITY] = strcmp(quantity, "velocity") == 0;
    return problems;
}

static int check_moves(Instance *instance) {
    char message[2048] = "";
    size_t used = 0;
    int problems = 0, i;
    for (i = 0; i < N_ROBOTS; i++) {
        double dx = instance->data.reals[P_INDEX[4 + 2 * i]], dy = instance->data.reals[P_INDEX[5 + 2 * i]];
        if (!(dx == 0.0 && dy == 0.0) && !(fabs(hypot(dx, dy) - 1.0) <= 1e-9)) {
            char x[40], y[40];
            if (used < sizeof message)
                used += (size_t)snprintf(message + used, sizeof message - used, "%sugv%d.direction_x, ugv%d.direction_y "
                                         "= (%s, %s): must be a unit vector, or 0, 0", problems ? "; " : "", i + 1, i + 1,
                                         cosim_real_text(dx, x, sizeof x), cosim_real_text(dy, y, sizeof y));
            problems++;
        }
    }
    if (problems) cosim_log(instance, fmi2Error, "cannot initialise: %s", message);
    return problems;
}

/* The accelerations a [N_ROBOTS x (ax, ay, alpha)] of the table at time t . */
static void table_accelerations(const Instance *instance, double t, double *a) {
    const char *cursor = instance->data.strings[S_TABLE];
    double row[ROW], previous[ROW];
    char text[8];
    int number = 0, have_previous = 0, status, i, velocity = instance->data.state[STATE_VELOCITY] != 0.0;
    memset(a, 0, sizeof(double) * N_Y);
    while ((status = next_row(&cursor, row, &number, text, sizeof text)) != 0) {
        if (status < 0) continue;
        if (row[0] > t) {
            if (velocity && have_previous) /* the segment that contains t: its slope */
                for (i = 0; i < N_ROBOTS; i++) {
                    a[3 * i] = (row[1 + 2 * i] - previous[1 + 2 * i]) / (row[0] - previous[0]);
                    a[3 * i + 1] = (row[2 + 2 * i] - previous[2 + 2 * i]) / (row[0] - previous[0]);
                }
            return;
        }
        memcpy(previous, row, sizeof row);
        have_previous = 1;
        if (!velocity)
            for (i = 0; i < N_ROBOTS; i++) { a[3 * i] = row[1 + 2 * i]; a[3 * i + 1] = row[2 + 2 * i]; }
    }
    if (velocity) memset(a, 0, sizeof(double) * N_Y); /* after the last row */
}

static int model_initial_outputs(Instance *instance) {
    static const double zeros[N_Y];
    cosim_scatter(instance, Y_INDEX, N_Y, zeros);
    return 0;
}

static int model_setup(Instance *instance) {
    const char *mode = instance->data.strings[S_MODE];
    if (strcmp(mode, "table") == 0) {
        instance->data.state[STATE_TABLE_MODE] = 1.0;
        return check_table(instance) > 0;
    }
    if (strcmp(mode, "moves") != 0) {
        cosim_log(instance, fmi2Error, "cannot initialise: mode = '%s': allowed: moves, table", mode);
        return 1;
    }
    instance->data.state[STATE_TABLE_MODE] = 0.0;
    return check_moves(instance) > 0;
}

static int model_outputs(Instance *instance) {
    double a[N_Y], p[N_P], t = cosim_event_time(instance); /* piecewise constant in time: switch within tolerance */
    if (instance->data.state[STATE_TABLE_MODE] != 0.0) {
        table_accelerations(instance, t, a);
    } else {
        const double *arg[2];
        double *res[1];
        cosim_gather(instance, P_INDEX, N_P, p, 0);
        arg[0] = &t; arg[1] = p; res[0] = a;
        if (call_profile_moves(arg, res) != 0) return 1;
    }
    cosim_scatter(instance, Y_INDEX, N_Y, a);
    return 0;
}

static int model_step(Instance *instance, double t, double h) {
    (void)instance; (void)t; (void)h;
    return 0; /* the outputs are a function of time alone */
}

const ModelDefinition MODEL = {model_initial_outputs, model_setup, model_outputs, model_step};
