/* The rest-state search's root finder, written once (rest_state.c): BalloonPlant.fmu's plant.c calls it on
 * its generated residuals, and cosim.equilibrium (Python) calls the same compiled code through ctypes. */
#ifndef COSIM_REST_STATE_H
#define COSIM_REST_STATE_H

/* Unknowns at most: q (9) and one multiplier per rigid tether, up to REST_NZ_MAX - 9 tethers. */
#define REST_NZ_MAX 32
/* A root is accepted when every residual is at most this (N, N m or m^2). */
#define REST_RESIDUAL_TOLERANCE 1e-8

/* r(z) (nz) and its Jacobian J (nz x nz, column-major: J[k + i nz] = dr_k / dz_i) at z; 0 on success. */
typedef int (*RestResidual)(void *context, const double *z, double *r, double *J);

/* Solve r(z) = 0 from the guess in z (overwritten with the last iterate); 0 if max |r| <= REST_RESIDUAL_TOLERANCE,
 * 1 otherwise (no root found, a residual that failed or was not finite, nz out of range). No allocation. */
int cosim_find_root(RestResidual residual, void *context, int nz, double *z);

#endif
