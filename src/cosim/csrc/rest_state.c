/* The rest-state search's root finder, written once: Levenberg-Marquardt (Marquardt's scaling, Nielsen's damping
 * update) on a square system r(z) = 0 with its Jacobian. BalloonPlant.fmu (fmus/native/c/plant.c) and
 * cosim.equilibrium (through ctypes, cosim.rest_state) both call it, so the native plant and the Python library
 * find the same rest states. Freestanding C99 with libm; no allocation. */
#include <math.h>
#include <string.h>

#include "rest_state.h"

#define MAX_ITERATIONS 400
#define DONE_TOLERANCE 1e-13
/* The first damping mu, relative to the diagonal of J'J (Marquardt's scaling makes it dimensionless). */
#define INITIAL_DAMPING 1e-2
/* The largest change of any unknown in one iteration (m, rad, or N for a rigid tether's multiplier). */
#define MAX_STEP 0.25

/* Solve A x = b (n x n, column-major, overwritten) by Gaussian elimination with partial pivoting; 0 on success. */
static int solve_dense(int n, double *A, double *b) {
    int i, j, k;
    for (k = 0; k < n; k++) {
        int pivot = k;
        for (i = k + 1; i < n; i++)
            if (fabs(A[i + k * n]) > fabs(A[pivot + k * n])) pivot = i;
        if (A[pivot + k * n] == 0.0) return 1;
        if (pivot != k) {
            for (j = 0; j < n; j++) {
                double t = A[k + j * n]; A[k + j * n] = A[pivot + j * n]; A[pivot + j * n] = t;
            }
            { double t = b[k]; b[k] = b[pivot]; b[pivot] = t; }
        }
        for (i = k + 1; i < n; i++) {
            double f = A[i + k * n] / A[k + k * n];
            for (j = k; j < n; j++) A[i + j * n] -= f * A[k + j * n];
            b[i] -= f * b[k];
        }
    }
    for (k = n - 1; k >= 0; k--) {
        double s = b[k];
        for (j = k + 1; j < n; j++) s -= A[k + j * n] * b[j];
        b[k] = s / A[k + k * n];
    }
    return 0;
}

static double norm2(int n, const double *v) {
    double s = 0.0;
    int k;
    for (k = 0; k < n; k++) s += v[k] * v[k];
    return sqrt(s);
}

static double norm_inf(int n, const double *v) {
    double s = 0.0;
    int k;
    for (k = 0; k < n; k++) s = fmax(s, fabs(v[k]));
    return s;
}

static int all_finite(int n, const double *v) {
    int k;
    for (k = 0; k < n; k++) if (!isfinite(v[k])) return 0;
    return 1;
}

/* A = J'J and g = J'r; the largest diagonal entry of A. */
static double normal_equations(int nz, const double *J, const double *r, double *A, double *g) {
    double largest = 0.0;
    int i, j, k;
    for (i = 0; i < nz; i++) {
        for (j = 0; j < nz; j++) {
            double sum = 0.0;
            for (k = 0; k < nz; k++) sum += J[k + i * nz] * J[k + j * nz];
            A[i + j * nz] = sum;
        }
        g[i] = 0.0;
        for (k = 0; k < nz; k++) g[i] += J[k + i * nz] * r[k];
        largest = fmax(largest, A[i + i * nz]);
    }
    return largest;
}

/* The damped step (A + mu diag(max(A_ii, 1e-9 largest))) step = -g; 0 on success. */
static int damped_step(int nz, const double *A, const double *g, double mu, double largest, double *step) {
    double M[REST_NZ_MAX * REST_NZ_MAX];
    int i;
    memcpy(M, A, sizeof(double) * nz * nz);
    for (i = 0; i < nz; i++) {
        M[i + i * nz] += mu * fmax(A[i + i * nz], 1e-9 * largest);
        step[i] = -g[i];
    }
    return solve_dense(nz, M, step);
}

/* The decrease of |r|^2 the linear model predicts for ``step``: -(2 step'g + step'A step). */
static double predicted_decrease(int nz, const double *A, const double *g, const double *step) {
    double predicted = 0.0;
    int i, j;
    for (i = 0; i < nz; i++) {
        double a_step = 0.0;
        for (j = 0; j < nz; j++) a_step += A[i + j * nz] * step[j];
        predicted -= 2.0 * step[i] * g[i] + step[i] * a_step;
    }
    return predicted;
}

/* Scale ``step`` down to at most MAX_STEP in every unknown: a far leap lands on another root (the balloon
 * under the ground, tethers pulling down) rather than the near one the guess is close to. */
static void limit_step(int nz, double *step) {
    double largest = norm_inf(nz, step);
    int i;
    if (largest <= MAX_STEP) return;
    for (i = 0; i < nz; i++) step[i] *= MAX_STEP / largest;
}

int cosim_find_root(RestResidual residual, void *context, int nz, double *z) {
    double r[REST_NZ_MAX], J[REST_NZ_MAX * REST_NZ_MAX], trial[REST_NZ_MAX], r_trial[REST_NZ_MAX];
    double J_trial[REST_NZ_MAX * REST_NZ_MAX], A[REST_NZ_MAX * REST_NZ_MAX], g[REST_NZ_MAX], step[REST_NZ_MAX];
    double mu = -1.0;
    int iteration, i;
    if (nz < 1 || nz > REST_NZ_MAX) return 1;
    if (residual(context, z, r, J) != 0 || !all_finite(nz, r) || !all_finite(nz * nz, J)) return 1;
    for (iteration = 0; iteration < MAX_ITERATIONS && norm_inf(nz, r) >= DONE_TOLERANCE; iteration++) {
        double current = norm2(nz, r), largest = normal_equations(nz, J, r, A, g), trial_norm;
        if (mu < 0.0) mu = INITIAL_DAMPING;
        if (damped_step(nz, A, g, mu, largest, step) != 0) return 1;
        limit_step(nz, step);
        for (i = 0; i < nz; i++) trial[i] = z[i] + step[i];
        if (residual(context, trial, r_trial, J_trial) != 0) return 1;
        trial_norm = norm2(nz, r_trial);
        if (all_finite(nz, r_trial) && all_finite(nz * nz, J_trial) && trial_norm < current) {
            double rho = (current * current - trial_norm * trial_norm) / fmax(predicted_decrease(nz, A, g, step), 1e-300);
            memcpy(z, trial, sizeof(double) * nz);
            memcpy(r, r_trial, sizeof(double) * nz);
            memcpy(J, J_trial, sizeof(double) * nz * nz);
            mu *= fmax(1.0 / 3.0, 1.0 - pow(2.0 * rho - 1.0, 3));
            if (norm2(nz, step) <= 1e-15 * (1.0 + norm2(nz, z))) break;
        } else {
            mu *= 4.0;
            if (mu > 1e30) break;
        }
    }
    return norm_inf(nz, r) <= REST_RESIDUAL_TOLERANCE ? 0 : 1;
}
