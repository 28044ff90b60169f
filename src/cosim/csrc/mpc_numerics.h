/* The MPC's numerical building blocks in C: exact zero-order-hold discretisation of a stack of linear models
 * (scaling-and-squaring Pade-13 on block upper-triangular matrices, with balancing), the tensions solved from
 * the taut tethers, and the condensing of the stage models. cosim.mpc.discretise and cosim.mpc.qp call them
 * through ctypes (cosim.mpc.numerics); their docstrings state the equations.
 *
 * Every matrix is dense and row-major; a stack of K matrices r x c is K r c doubles, matrix k first. No
 * function allocates: each takes a workspace of the size its *_work_size gives. Return value 0 on success,
 * COSIM_SINGULAR when a linear system has no unique solution, COSIM_BAD_SIZE for sizes out of range. */
#ifndef COSIM_MPC_NUMERICS_H
#define COSIM_MPC_NUMERICS_H

#include <stddef.h>

#define COSIM_SINGULAR 1
#define COSIM_BAD_SIZE 2
/* The largest 1-norm for which Pade-13 is accurate to double precision (Higham 2005). */
#define COSIM_PADE13_THETA 5.371920351148152

/* The 1-norm of D^-1 |A| D, D = diag(scale), A n x n. */
double cosim_balanced_norm(int n, const double *envelope, const double *scale);

/* Doubles of workspace of cosim_balancing for n states. */
size_t cosim_balancing_work_size(int n);

/* scale (n) = D = 1 / w bringing every column sum of D^-1 P D within ``tolerance`` of each other (they bracket
 * the Perron root of P = |A| + floor max|A|): power iteration w <- w' P / max(w' P) from ``start`` (n, or NULL:
 * ones) for at most ``max_iterations``. A zero A gives D = 1. */
void cosim_balancing(int n, const double *envelope, const double *start, double floor, double tolerance,
                     int max_iterations, double *scale, double *work);

/* Doubles of workspace of cosim_expm_top_row for n top states and an m x m common block. */
size_t cosim_expm_work_size(int n, int m);

/* ([E_k, F_k], G) with expm(dt [[X_k, Y_k], [0, Z]]) = [[E_k, F_k], [0, G]] for the stack top = [X_k, Y_k]
 * (K matrices n x (n + m), ``stride`` doubles apart) and Z (m x m): ``result`` K x n x (n + m), ``result_z`` m x m. ``state_scale`` (n) is the
 * balancing D of the similarity diag(D, C) applied first (C, powers of two, brings Y's columns to 1-norms of
 * at most one); any D gives the same result up to rounding. */
int cosim_expm_top_row(int K, int n, int m, const double *top, size_t stride, const double *z,
                       const double *state_scale, double dt, double *result, double *result_z, double *work);

/* Doubles of workspace of cosim_zoh for K models of n states and m inputs (each n x (n + m + 1)). */
size_t cosim_zoh_work_size(int K, int n, int m);

/* (A_d, B_d, d) of the models [A_k, B_k, c_k] (K x n x (n + m + 1)) held over dt: A_d K x n x n, B_d K x n x m,
 * d K x n. The rows split.. must be the same in every model and zero in the columns before split (states that
 * evolve on their own), else the stack is discretised whole. ``state_scale`` (split) and ``*scaled`` (0: none
 * yet) carry the balancing from call to call: it is computed anew (from the previous one) only when the
 * previous one leaves the stack's balanced norm above COSIM_PADE13_THETA, or when the split changes. */
int cosim_zoh(int K, int n, int m, const double *models, int split, double dt, double *state_scale, int *scaled,
              double *a_d, double *b_d, double *d, double *work);

/* Doubles of workspace of cosim_eliminate_tensions. */
size_t cosim_eliminate_work_size(int nx, int nt, int na);

/* Solve C_k x_{k+1} - E T_k = h_k for T_k with x_{k+1} = A_k x_k + [B_T, B_a]_k [T_k; a_k] + d_k (k = 0..N-1):
 * T_k = F_k x_k + J_k a_k + t_k, and the dynamics with it substituted, x_{k+1} = A~_k x_k + B~_k a_k + d~_k.
 * a_d N x nx x nx, b_d N x nx x (nt + na), d N x nx, taut_rows (C) N x nt x nx, taut_rhs (h) N x nt,
 * compliance (E's diagonal, nt) or NULL for rigid tethers, slack N x nt (nonzero: T_k,i = 0) or NULL.
 * Out: f N x nt x nx, j N x nt x na, t N x nt, a N x nx x nx, b N x nx x na, dd N x nx. */
int cosim_eliminate_tensions(int N, int nx, int nt, int na, const double *a_d, const double *b_d, const double *d,
                             const double *taut_rows, const double *taut_rhs, const double *compliance,
                             const unsigned char *slack, double *f, double *j, double *t, double *a, double *b,
                             double *dd, double *work);

/* out[r] = start[r] + sum over c of rows[r * stride + c] v[c] for r < count, each sum over c = 0, 1, ... in order (four
 * rows at a time, their additions interleaved: the same bits as one row after the other). */
void cosim_dot_rows(int count, const double *rows, size_t stride, const double *v, int length, const double *start,
                    double *out);

/* G ((N + 1) x nx x N nu) and c ((N + 1) x nx) with x_k = G_k U + c_k, k = 0..N (G_0 = 0, c_0 = x0), for
 * x_{k+1} = A_k x_k + B_k u_k + d_k (a N x nx x nx, b N x nx x nu, d N x nx). */
void cosim_condense(int N, int nx, int nu, const double *a, const double *b, const double *d, const double *x0,
                    double *g, double *c);

/* The affine prediction in the free accelerations w = [a_1..a_{N-1}] (nf = (N - 1) na, na = 2 nt):
 * x_{k+1} = G_k w + c_k and T_k = P_k w + p_k, k = 0..N-1, from the eliminated stage models (F, J, t, A~, B~,
 * d~ of cosim_eliminate_tensions, N stages), the start x0 and the committed accelerations a_0 (na).
 * Out: gamma N x nx x nf, offset N x nx, tension_rows N x nt x nf, tension_offset N x nt. */
void cosim_qp_predict(int N, int nx, int nt, const double *f, const double *j, const double *t, const double *a,
                      const double *b, const double *dd, const double *x0, const double *committed, double *gamma,
                      double *offset, double *tension_rows, double *tension_offset);

/* Doubles of workspace of cosim_qp_objective. */
size_t cosim_qp_objective_work_size(int N, int nx, int nt, int ny, int ns);

/* H (nf x nf) and f (nf) of the cost sum_k |W_y (r_k - y_k)|^2 + |W_T (T_k - T_{k-1})|^2 + |S x_k - s|^2
 * + |W_a (a_k - a_{k-1})|^2 (+ mu |w - w_nom|^2), both divided by the largest |H| entry (the minimiser is
 * unchanged; a better-scaled matrix), H made symmetric and given 1e-9 I: 0.5 w'Hw + f'w. Outputs linearised
 * as y_k ~ y_nom_k + Y_k (x_k - x_nom_k) at x_1..x_N: y N x ny, yx N x ny x nx, x_nom N x nx, refs N x ny.
 * output_weights (ny), tension_weights (nt), state_rows (ns x nx, weighted S) and state_targets (ns), the
 * acceleration change cost's accel_hessian (nf x nf) and accel_gradient_map (nf x na), committed a_0 (na),
 * t_prev (nt): the tensions of the previous sample; damping mu relative to the largest |H| entry (0: none)
 * about w_nom (nf). Returns the scale (the largest |H| entry before scaling). */
double cosim_qp_objective(int N, int nx, int nt, int ny, int ns, const double *gamma, const double *offset,
                          const double *tension_rows, const double *tension_offset, const double *y,
                          const double *yx, const double *x_nom, const double *refs, const double *output_weights,
                          const double *tension_weights, const double *state_rows, const double *state_targets,
                          const double *accel_hessian, const double *accel_gradient_map, const double *committed,
                          const double *t_prev, double damping, const double *w_nom, double *hessian,
                          double *gradient, double *work);
/* The limits of the QP's general rows (cosim.mpc.controller, QpStage._bound_rows). */
typedef struct {
    double min_tension;            /* [N] lower bound of every taut tether's tension */
    double max_speed;              /* [m/s] bound of each robot velocity component */
    double max_ugv_position;       /* [m] bound of each robot position coordinate */
    double payload_low[3];         /* [m] the payload box, already less the output offset */
    double payload_high[3];
    double slack_limit_sq;         /* [m^2] (L - margin)^2 a slack tether's squared length stays below */
} CosimRowLimits;

/* Rows of the QP's general constraints for T_1..T_{N-1} and x_2..x_N, values lower <= R w <= upper, in five
 * groups: the tensions (nt per stage; -inf below for a tether marked in ``slack``), the robots' speeds and
 * positions (indices speed_index, position_index into the state, 2 nt each), the payload box (the first three
 * outputs, soft) and the slack tethers' lengths (one row per slack tether per stage, soft). ``near`` (0/1) marks
 * the rows whose nominal value (u_nom N x nu, x_nom N x nx, y N x ny, yx N x ny x nx, k N x nt, kx N x nt x nx)
 * is near a bound; ``soft`` the soft ones. Returns the row count, (N - 1)(5 nt + 3 + slack count), of R
 * (rows x nf, row-major); arrays are sized for (N - 1)(6 nt + 3) rows. */
int cosim_qp_rows(int N, int nx, int nt, int ny, const double *gamma, const double *offset,
                  const double *tension_rows, const double *tension_offset, const double *y, const double *yx,
                  const double *k, const double *kx, const double *u_nom, const double *x_nom,
                  const unsigned char *slack, const int *speed_index, const int *position_index,
                  const CosimRowLimits *limits, double *rows, double *lower, double *upper, unsigned char *near,
                  unsigned char *soft);

#endif
