/* The rest-state search's decisions, written once (rest_search.h): BalloonPlant.fmu and cosim.equilibrium
 * (through ctypes) both call them. Freestanding C99 with libm and snprintf; no allocation. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "rest_search.h"

/* Append one problem line to text (used so far: *used); the count grows by one. */
static void add_line(char *text, size_t size, size_t *used, int *count, const char *line) {
    if (*used < size) *used += (size_t)snprintf(text + *used, size - *used, "%s%s", *count ? "\n" : "", line);
    if (*used >= size && size > 0) *used = size - 1;
    (*count)++;
}

/* "counter-clockwise around their centre the robots stand in the order ugv1, ugv3, ugv2, ..." */
static void order_line(int n, const double *xy, char *line, size_t size) {
    double centre[2] = {0.0, 0.0}, angle[REST_ROBOTS_MAX];
    int order[REST_ROBOTS_MAX], i, j, first = 0;
    size_t used = 0;
    for (i = 0; i < n; i++) { centre[0] += xy[2 * i] / n; centre[1] += xy[2 * i + 1] / n; }
    for (i = 0; i < n; i++) {
        angle[i] = atan2(xy[2 * i + 1] - centre[1], xy[2 * i] - centre[0]);
        order[i] = i;
    }
    for (i = 1; i < n; i++)  /* insertion sort: stable, as numpy's argsort is on these few distinct angles */
        for (j = i; j > 0 && angle[order[j]] < angle[order[j - 1]]; j--) {
            int t = order[j]; order[j] = order[j - 1]; order[j - 1] = t;
        }
    for (i = 0; i < n; i++) if (order[i] == 0) first = i;
    used += (size_t)snprintf(line, size, "counter-clockwise around their centre the robots stand in the order ");
    for (i = 0; i < n && used < size; i++)
        used += (size_t)snprintf(line + used, size - used, "%sugv%d", i ? ", " : "", order[(first + i) % n] + 1);
    if (used < size)
        snprintf(line + used, size - used, ", but the tether anchors run ugv1..ugv%d: no yaw of the balloon lets each "
                 "tether leave its anchor outwards to its robot", n);
}

int cosim_start_problems(int n, const double *g, const double *xy, const RestLimits *limits, char *text, size_t size) {
    char line[64 + 16 * REST_ROBOTS_MAX + 256];
    double gap = 2.0 * limits->robot_radius;
    const double *reach = g + 3, *pairs = g + 3 + n;
    int count = 0, i, k, pair = 0, far = 0;
    size_t used = 0;
    if (size > 0) text[0] = '\0';
    if (n < 1 || n > REST_ROBOTS_MAX) return -1;
    for (i = 0; i < n; i++)
        for (k = i + 1; k < n; k++, pair++)
            if (pairs[pair] < gap) {
                snprintf(line, sizeof line, "ugv%d and ugv%d stand %.3f m apart, closer than two robots can (%g m = 2 x "
                         "limits.robot_radius)", i + 1, k + 1, pairs[pair], gap);
                add_line(text, size, &used, &count, line);
            }
    if (n >= 3 && fabs(g[2] - 1.0) > 1e-6) {
        order_line(n, xy, line, sizeof line);
        add_line(text, size, &used, &count, line);
    }
    if (g[1] >= g[0]) {
        snprintf(line, sizeof line, "the payload's weight %.3g N is not less than the balloon's net lift %.3g N: "
                 "nothing is left to hold the tethers taut", g[1], g[0]);
        add_line(text, size, &used, &count, line);
    }
    for (i = 1; i < n; i++) if (reach[i] > reach[far]) far = i;
    if (reach[far] >= limits->tether_length) {
        snprintf(line, sizeof line, "ugv%d stands %.3f m from the robots' centre: too far for tethers of length %g m",
                 far + 1, reach[far] + limits->radius_cos_e, limits->tether_length);
        add_line(text, size, &used, &count, line);
    }
    return count;
}

int cosim_limit_problems(int n, const double *c, const double *ts, const RestLimits *limits, int at_rest,
                         int first_only, char *text, size_t size) {
    char line[256];
    int count = 0, i;
    size_t used = 0;
    if (size > 0) text[0] = '\0';
#define PROBLEM(...) do { snprintf(line, sizeof line, __VA_ARGS__); add_line(text, size, &used, &count, line); \
                          if (first_only) return count; } while (0)
    if (c[0] < 0.0) PROBLEM("balloon below the ground: its bottom at z = %.3f m", c[0]);
    for (i = 0; i < n; i++) {
        double tension = ts[2 * i], stretch = ts[2 * i + 1];
        if (c[1 + i] < limits->robot_radius)
            PROBLEM("balloon inside ugv%d: its surface %.3f m from the robot's centre (limits.robot_radius %g m)",
                    i + 1, c[1 + i], limits->robot_radius);
        if (tension > limits->max_tension)
            PROBLEM("tether%d.tension = %.4g N above limits.max_tension %g N", i + 1, tension, limits->max_tension);
        if (stretch > limits->max_stretch)
            PROBLEM("tether%d.stretch = %.4g m above limits.max_stretch %g m", i + 1, stretch, limits->max_stretch);
        if (at_rest && !(tension > 0.0)) PROBLEM("tether%d slack (%.3g N)", i + 1, tension);
        if (at_rest && c[1 + n + i] < 0.0)
            PROBLEM("tether%d runs from its anchor inwards, under the balloon, to ugv%d", i + 1, i + 1);
    }
#undef PROBLEM
    return count;
}

int cosim_rest_search(const RestModel *model, const RestLimits *limits, double *z, char *rejected, size_t size) {
    double c[1 + 2 * REST_ROBOTS_MAX], ts[2 * REST_ROBOTS_MAX], ground;
    char problems[512];
    int turns, mode;
    if (size > 0) rejected[0] = '\0';
    if (model->n < 1 || model->n > REST_ROBOTS_MAX || model->nz < 1 || model->nz > REST_NZ_MAX) return -1;
    for (turns = 0; turns < model->n; turns++) {
        for (mode = 0; mode < 2; mode++) {
            if (model->guess(model->context, turns, z) != 0) return -1;
            if (cosim_find_root(model->residual[mode], model->context, model->nz, z) != 0) continue;
            if (model->examine(model->context, z, &ground, c, ts) != 0) return -1;
            if ((ground > 0.0) != (mode == 1)) continue;  /* a root of the other configuration's equations */
            if (cosim_limit_problems(model->n, c, ts, limits, 1, 1, problems, sizeof problems) == 0) return 0;
            if (size > 0 && rejected[0] == '\0') snprintf(rejected, size, "%s", problems);
        }
    }
    return 1;
}
