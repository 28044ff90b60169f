/* Payload reference waypoints (waypoints.h). No allocation; rows of any length. */
#include "waypoints.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#define MESSAGE 512

static int is_blank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

static int is_separator(char c) { return c == ';' || c == '\n'; }

/* The numbers of the row [start, end) into row (at most 4 kept); how many there are, or -1 if one is not a
 * number. Commas separate like blanks. */
static int row_numbers(const char *start, const char *end, double *row) {
    const char *p = start;
    int count = 0;
    for (;;) {
        char *stop;
        double value;
        while (p < end && (is_blank(*p) || *p == ',')) p++;
        if (p >= end) return count;
        value = strtod(p, &stop);
        if (stop == p || stop > end) return -1;
        if (count < 4) row[count] = value;
        count++;
        p = stop;
        if (p < end && !is_blank(*p) && *p != ',') return -1; /* "1x": not a number */
    }
}

static void tell(CosimWaypointProblem problem, void *context, const char *message) {
    if (problem) problem(context, message);
}

int cosim_waypoint_capacity(const char *text) {
    int capacity = 1;
    for (; *text; text++) capacity += is_separator(*text);
    return capacity;
}

int cosim_parse_waypoints(const char *text, const char *name, double *times, double *positions, int capacity,
                          int *rows, CosimWaypointProblem problem, void *context) {
    char message[MESSAGE];
    const char *cursor = text;
    int problems = 0, number = 0;
    *rows = 0;
    for (;;) {
        const char *start = cursor, *end = cursor;
        double row[4];
        int count, length;
        while (*end && !is_separator(*end)) end++;
        while (start < end && is_blank(*start)) start++;
        while (end > start && is_blank(end[-1])) end--;
        length = (int)(end - start);
        if (length > 0) {
            number++;
            count = row_numbers(start, end, row);
            if (count < 0) {
                snprintf(message, sizeof message, "%s row %d = '%.*s': must be four numbers 't x y z'", name, number,
                         length, start);
                tell(problem, context, message);
                problems++;
            } else if (count != 4 || !(isfinite(row[0]) && isfinite(row[1]) && isfinite(row[2]) && isfinite(row[3]))) {
                snprintf(message, sizeof message, "%s row %d = '%.*s': must be four finite numbers 't x y z'", name,
                         number, length, start);
                tell(problem, context, message);
                problems++;
            } else if (*rows > 0 && row[0] <= times[*rows - 1]) {
                snprintf(message, sizeof message, "%s row %d = '%.*s': time %g s must be after %g s", name, number,
                         length, start, row[0], times[*rows - 1]);
                tell(problem, context, message);
                problems++;
            } else if (*rows < capacity) {
                times[*rows] = row[0];
                positions[3 * *rows] = row[1];
                positions[3 * *rows + 1] = row[2];
                positions[3 * *rows + 2] = row[3];
                (*rows)++;
            }
        }
        while (*cursor && !is_separator(*cursor)) cursor++;
        if (!*cursor) break;
        cursor++;
    }
    if (number == 0) {
        snprintf(message, sizeof message, "%s = '%.200s': needs at least one row 't x y z'", name, text);
        tell(problem, context, message);
        problems++;
    }
    return problems;
}

int cosim_waypoint_index(const double *times, int rows, double t) {
    int k = 0;
    while (k + 1 < rows && times[k + 1] <= t) k++;
    return k;
}
