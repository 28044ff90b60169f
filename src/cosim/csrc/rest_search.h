/* The rest-state search's decisions, written once (rest_search.c): which robot positions can hold a taut rest
 * state, which states are physical, and the search over the guesses' yaw turns and the two configurations.
 * BalloonPlant.fmu's plant.c calls them on its generated functions, and cosim.equilibrium (Python) calls the same
 * compiled code through ctypes (cosim.rest_state) on the model's CasADi Functions. */
#ifndef COSIM_REST_SEARCH_H
#define COSIM_REST_SEARCH_H

#include <stddef.h>

#include "rest_state.h"

/* The most robots the decisions take (a rigid plant's unknowns are q (9) and one multiplier per tether). */
#define REST_ROBOTS_MAX (REST_NZ_MAX - 9)

/* The limits a state is checked against [m, N, m], and the tethers' reach [m]. */
typedef struct {
    double robot_radius;   /* limits.robot_radius: a robot's radius; two robots stand at least 2x apart */
    double max_tension;    /* limits.max_tension */
    double max_stretch;    /* limits.max_stretch */
    double tether_length;  /* tether.length */
    double radius_cos_e;   /* balloon radius x cos(tether.attach_elevation): an anchor's horizontal offset */
} RestLimits;

/* Why robots at xy (2n: x, y per robot [m]) cannot hold a taut rest state, one problem per line ('\n' between
 * them) in text; returns how many (0: they may). g is plant_start_geometry's value: the balloon's net lift and the
 * payload's weight [N], the robots' winding number about their centre, each robot's horizontal reach from the
 * centre less radius_cos_e [m] (n), the robots' pairwise distances [m] (n (n - 1) / 2, pairs i < k in order). */
int cosim_start_problems(int n, const double *g, const double *xy, const RestLimits *limits, char *text, size_t size);

/* What makes a state non-physical, one problem per line in text (the first only if first_only); returns how
 * many. c is plant_clearances' value (1 + 2n: the balloon's bottom height [m], each robot's distance from the
 * balloon's surface [m], each tether's outward direction (< 0: it runs inwards, under the balloon)), ts each
 * tether's tension [N] and stretch [m] (2n); at_rest: also every tether taut and running outwards. */
int cosim_limit_problems(int n, const double *c, const double *ts, const RestLimits *limits, int at_rest,
                         int first_only, char *text, size_t size);

/* What the search needs of a model: its context, robots n, unknowns nz (q, and multipliers of rigid tethers). */
typedef struct {
    void *context;
    int n, nz;
    /* z0 (nz) of the guess turned by ``turns`` turns of 2 pi / n; 0 on success */
    int (*guess)(void *context, int turns, double *z);
    /* the residuals of the payload hanging (mode 0) or resting on the ground (mode 1) */
    RestResidual residual[2];
    /* at unknowns z: the ground's force on the payload [N], the clearances c (1 + 2n) and tensions and
     * stretches ts (2n) of cosim_limit_problems; 0 on success */
    int (*examine)(void *context, const double *z, double *ground_force, double *c, double *ts);
} RestModel;

/* The first physical rest state (turns 0..n-1, the payload hanging then resting, each accepted only if the
 * ground's force agrees with it) into z (REST_NZ_MAX); 0 found, 1 none (rejected holds the first found state's
 * first problem, "" if no root was found), -1 a callback failed. No allocation. */
int cosim_rest_search(const RestModel *model, const RestLimits *limits, double *z, char *rejected, size_t size);

#endif
