/* Payload reference waypoints: rows "t x y z" (cosim.reference states the text form), parsed and looked up.
 *
 * Parsing reports each bad row through a callback with one line naming the parameter, the row's number and text
 * and what is allowed, and keeps the good rows; the caller supplies the arrays (cosim_waypoint_capacity rows). */
#ifndef COSIM_WAYPOINTS_H
#define COSIM_WAYPOINTS_H

#include <stddef.h>

/* Told of one problem: ``message`` is a whole line, valid during the call only. */
typedef void (*CosimWaypointProblem)(void *context, const char *message);

/* The most rows ``text`` can hold (its separators ';' and newline, plus one). */
int cosim_waypoint_capacity(const char *text);

/* Parse ``text`` into ``times`` (capacity) [s] and ``positions`` (capacity x 3) [m], row-major; ``*rows`` the rows
 * kept. Returns the number of problems told to ``problem`` (0: every row four finite numbers, times strictly
 * increasing, at least one row). ``name`` is the parameter's name in the messages. */
int cosim_parse_waypoints(const char *text, const char *name, double *times, double *positions, int capacity,
                          int *rows, CosimWaypointProblem problem, void *context);

/* The row that holds at time ``t`` [s]: the last at or before t, the first before the first row. */
int cosim_waypoint_index(const double *times, int rows, double t);

#endif
