/* One sample of the MPC (mpc_controller.h). */
#include "mpc_controller.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#if !defined(COSIM_STATUS_OK) || !defined(COSIM_STATUS_FALLBACK) || !defined(COSIM_STATUS_STOPPING) || \
    !defined(COSIM_STATUS_ROBOT_STOPPED) || !defined(COSIM_STATUS_SOFT_BOUNDS)
#error "the status codes come from cosim.controller_status: compile with -DCOSIM_STATUS_OK=... (cosim.mpc.numerics)"
#endif

#define JACOBI_SWEEPS 60
#define BRIDGE_TOLERANCE 1e-9 /* a latency shorter than T_s by more than this fraction bridges to t + tau */

static size_t sample_doubles(size_t bytes) { return (bytes + sizeof(double) - 1) / sizeof(double); }

static int nu_of(const CosimMpc *c) { return 3 * c->stage.nt; }
static int n_robots(const CosimMpc *c) { return c->stage.nt; }

/* -- least squares by one-sided Jacobi ---------------------------------------------------------------------- */

size_t cosim_lstsq_work_size(int m, int n) { return (size_t)m * n + (size_t)n * n + (size_t)n + 1; }

/* Orthogonalise the columns of w (m x n) by rotations accumulated in v (n x n): w = A v, w's columns orthogonal,
 * their norms A's singular values (Hestenes' one-sided Jacobi); s (n) the norms, the largest returned. */
static double jacobi_svd(int m, int n, double *w, double *v, double *s) {
    int sweep, p, q, i, rotated = 1;
    double largest = 0.0;
    for (p = 0; p < n; p++)
        for (q = 0; q < n; q++) v[p * n + q] = p == q ? 1.0 : 0.0;
    for (sweep = 0; sweep < JACOBI_SWEEPS && rotated; sweep++) {
        rotated = 0;
        for (p = 0; p < n - 1; p++) {
            for (q = p + 1; q < n; q++) {
                double alpha = 0.0, beta = 0.0, gamma = 0.0, zeta, t, cs, sn;
                for (i = 0; i < m; i++) {
                    alpha += w[i * n + p] * w[i * n + p];
                    beta += w[i * n + q] * w[i * n + q];
                    gamma += w[i * n + p] * w[i * n + q];
                }
                if (!(fabs(gamma) > DBL_EPSILON * sqrt(alpha * beta)) || gamma == 0.0) continue;
                rotated = 1;
                zeta = (beta - alpha) / (2.0 * gamma);
                t = (zeta >= 0.0 ? 1.0 : -1.0) / (fabs(zeta) + sqrt(1.0 + zeta * zeta));
                cs = 1.0 / sqrt(1.0 + t * t);
                sn = cs * t;
                for (i = 0; i < m; i++) {
                    double a = w[i * n + p], b = w[i * n + q];
                    w[i * n + p] = cs * a - sn * b;
                    w[i * n + q] = sn * a + cs * b;
                }
                for (i = 0; i < n; i++) {
                    double a = v[i * n + p], b = v[i * n + q];
                    v[i * n + p] = cs * a - sn * b;
                    v[i * n + q] = sn * a + cs * b;
                }
            }
        }
    }
    for (p = 0; p < n; p++) {
        double sum = 0.0;
        for (i = 0; i < m; i++) sum += w[i * n + p] * w[i * n + p];
        s[p] = sqrt(sum);
        if (s[p] > largest) largest = s[p];
    }
    return largest;
}

void cosim_lstsq(int m, int n, const double *a, const double *b, double rcond, double *x, double *work) {
    double *w = work, *v = w + (size_t)m * n, *s = v + (size_t)n * n, largest;
    int i, k;
    memcpy(w, a, (size_t)m * n * sizeof(double));
    largest = jacobi_svd(m, n, w, v, s);
    for (k = 0; k < n; k++) x[k] = 0.0;
    for (i = 0; i < n; i++) { /* x = sum over kept directions of v_i (w_i . b) / s_i^2 */
        double projection = 0.0, factor;
        if (!(s[i] > rcond * largest) || s[i] == 0.0) continue;
        for (k = 0; k < m; k++) projection += w[k * n + i] * b[k];
        factor = projection / (s[i] * s[i]);
        for (k = 0; k < n; k++) x[k] += v[k * n + i] * factor;
    }
}

void cosim_untaken_projector(int m, int n, const double *a, double rcond, double *p, double *work) {
    double *w = work, *v = w + (size_t)m * n, *s = v + (size_t)n * n, largest;
    int i, r, c;
    memcpy(w, a, (size_t)m * n * sizeof(double));
    largest = jacobi_svd(m, n, w, v, s);
    for (r = 0; r < m; r++)
        for (c = 0; c < m; c++) p[r * m + c] = r == c ? 1.0 : 0.0;
    for (i = 0; i < n; i++) { /* less u_i u_i' for every kept direction, u_i = w_i / s_i */
        if (!(s[i] > rcond * largest) || s[i] == 0.0) continue;
        for (r = 0; r < m; r++)
            for (c = 0; c < m; c++) p[r * m + c] -= w[r * n + i] * w[c * n + i] / (s[i] * s[i]);
    }
}

/* -- the constant parts --------------------------------------------------------------------------------------- */

#define STATICALLY_DETERMINATE_TETHERS 3

void cosim_mpc_qp_constants(int N, int nt, const CosimMpcWeights *weights, double *output_weights,
                            double *tension_weights, double *accel_hessian, double *accel_gradient_map) {
    int na = 2 * nt, nf = (N - 1) * na, r, k;
    double c = weights->accel_change, c2 = c * c;
    for (r = 0; r < 5; r++) output_weights[r] = r < 3 ? weights->position : weights->swing_rate;
    for (r = 0; r < nt; r++) tension_weights[r] = weights->tension_change;
    for (r = 0; r < nf * nf; r++) accel_hessian[r] = 0.0;
    for (r = 0; r < nf * na; r++) accel_gradient_map[r] = 0.0;
    for (r = 0; r < nf; r++) {
        int block = r / na;
        accel_hessian[r * nf + r] = block < N - 2 ? 2.0 * c2 : c2; /* a_k in two differences, the last in one */
        if (block < N - 2) {
            accel_hessian[r * nf + r + na] = -c2;
            accel_hessian[(r + na) * nf + r] = -c2;
        }
    }
    for (k = 0; k < na && k < nf; k++) accel_gradient_map[k * na + k] = c2;
}

void cosim_mpc_compliance(int nt, double length, double stiffness, double *compliance) {
    int i;
    for (i = 0; i < nt; i++) compliance[i] = nt <= STATICALLY_DETERMINATE_TETHERS ? 0.0 : 2.0 * length / stiffness;
}

/* -- memory ---------------------------------------------------------------------------------------------------- */

/* Lay the memory out from ``block`` (NULL: only count); its size in doubles. */
static size_t carve_memory(const CosimMpc *c, double *block, CosimMpcMemory *m) {
    size_t used = 0;
    int N = c->stage.N, nx = c->stage.nx, nt = n_robots(c), nu = nu_of(c), nd = c->n_d;
#define TAKE(field, count) do { m->field = block ? block + used : NULL; used += (size_t)(count); } while (0)
    TAKE(have_plan, 1); TAKE(plan_u, (size_t)N * nu); TAKE(plan_x, (size_t)N * nx);
    TAKE(committed, 2 * nt); TAKE(have_tensions, 1); TAKE(previous_tensions, nt);
    TAKE(first_scaled, 1); TAKE(first_scale, nx); TAKE(scaled, 1); TAKE(scale, nx);
    TAKE(have_formation, 1); TAKE(offsets, 2 * nt); TAKE(heading, 1);
    TAKE(estimate, nd); TAKE(have_expected, 1); TAKE(expected, nx);
    TAKE(have_bridge, 1); TAKE(bridge_inputs, nu); TAKE(expected_wind, 3);
    TAKE(sensitivity, (size_t)c->stage.split * nd);
    TAKE(have_velocities, 1); TAKE(planned_velocities, 2 * nt); TAKE(stopped, nt);
    TAKE(have_hold, 1); TAKE(hold_point, 3); TAKE(output_offset, 3);
#undef TAKE
    return used;
}

size_t cosim_mpc_memory_size(const CosimMpc *c) {
    CosimMpcMemory m;
    return carve_memory(c, NULL, &m);
}

void cosim_mpc_memory_bind(const CosimMpc *c, double *block, CosimMpcMemory *m) { carve_memory(c, block, m); }

/* -- workspace ----------------------------------------------------------------------------------------------- */

typedef struct {
    double *z0, *measured, *u_nom, *x_nom, *refs, *state_rows, *state_targets, *lengths_sq, *t_prev, *trim;
    double *plan_u, *plan_x, *transitions, *sensitivity, *refs3, *error, *step;
    double *model, *y, *yx, *k, *kx, *f0, *bt, *bd, *projector, *lhs, *rhs, *lstsq, *u0, *between;
    const double **arg;
    double **res, *eval_w;
    long long *iw;
    double *stage;
} SampleWork;

static int largest_of(int a, int b) { return a > b ? a : b; }

static size_t carve_work(const CosimMpc *c, double *base, SampleWork *w) {
    size_t used = 0;
    int N = c->stage.N, nx = c->stage.nx, nt = n_robots(c), nu = nu_of(c), ny = c->stage.ny, nd = c->n_d;
    int nv = c->velocity_count, ns = cosim_mpc_max_state_rows(c), width = nx + nu + 1, split = c->stage.split;
    int lstsq_m = largest_of(nv, split), lstsq_n = largest_of(nt, nd);
    int n_arg = largest_of(c->stage.linear.n_arg, c->sqp.shoot.n_arg) + 1;
    int n_res = largest_of(c->stage.linear.n_res, c->sqp.shoot.n_res) + 1;
    int n_iw = largest_of(c->stage.linear.n_iw, c->sqp.shoot.n_iw) + 1;
    int n_w = largest_of(c->stage.linear.n_w, c->sqp.shoot.n_w) + 1;
#define TAKE(field, count) do { w->field = base ? (void *)(base + used) : NULL; used += (size_t)(count); } while (0)
    TAKE(z0, nx); TAKE(measured, nx); TAKE(u_nom, (size_t)N * nu); TAKE(x_nom, (size_t)N * nx);
    TAKE(refs, (size_t)N * ny); TAKE(state_rows, (size_t)ns * nx + 1); TAKE(state_targets, ns + 1);
    TAKE(lengths_sq, nt); TAKE(t_prev, nt); TAKE(trim, nd);
    TAKE(plan_u, (size_t)N * nu); TAKE(plan_x, (size_t)N * nx); TAKE(transitions, (size_t)2 * nx * nx);
    TAKE(sensitivity, (size_t)split * nd); TAKE(refs3, (size_t)N * 3); TAKE(error, split); TAKE(step, nd);
    TAKE(model, (size_t)nx * width); TAKE(y, ny); TAKE(yx, (size_t)ny * nx); TAKE(k, nt); TAKE(kx, (size_t)nt * nx);
    TAKE(f0, nv); TAKE(bt, (size_t)nv * nt); TAKE(bd, (size_t)nv * nd); TAKE(projector, (size_t)nv * nv);
    TAKE(lhs, (size_t)nv * nd); TAKE(rhs, nv); TAKE(lstsq, cosim_lstsq_work_size(lstsq_m, lstsq_n)); TAKE(u0, nu);
    TAKE(between, nx);
    TAKE(arg, sample_doubles(sizeof(double *) * (size_t)n_arg));
    TAKE(res, sample_doubles(sizeof(double *) * (size_t)n_res));
    TAKE(iw, sample_doubles(sizeof(long long) * (size_t)n_iw)); TAKE(eval_w, n_w);
    TAKE(stage, cosim_sqp_work_size(&c->stage, &c->sqp, ns));
#undef TAKE
    return used;
}

size_t cosim_mpc_work_size(const CosimMpc *c) {
    SampleWork w;
    return carve_work(c, NULL, &w);
}

/* -- the model functions at one point ------------------------------------------------------------------------- */

/* The linearisation at the optimised state z under u: [A, B, c] (nx x (nx + nu + 1)), y, dy/dx, K, dK/dx. */
static int linear_at(const CosimMpc *c, const double *z, const double *u, const double *wind, SampleWork *w) {
    w->arg[0] = z;
    w->arg[1] = u;
    w->arg[2] = wind;
    w->arg[3] = c->stage.params;
    w->res[0] = w->model;
    w->res[1] = w->y;
    w->res[2] = w->yx;
    w->res[3] = w->k;
    w->res[4] = w->kx;
    return c->stage.linear.eval(w->arg, w->res, w->iw, w->eval_w, 0) != 0 ? COSIM_BAD_SIZE + 1 : 0;
}

/* The RK4 shooting of z under u over dt [s] into next (nx; not z). */
static int shoot(const CosimMpc *c, const double *z, const double *u, const double *wind, double dt, double *next,
                 SampleWork *w) {
    return cosim_shoot(&c->stage, &c->sqp, z, u, wind, dt, next, w->between, w->arg, w->res, w->iw, w->eval_w);
}

/* The optimised state of a full state x: its kept entries, then the disturbances d (NULL: zero). */
static void reduce(const CosimMpc *c, const double *x, const double *d, double *z) {
    int i;
    for (i = 0; i < c->n_kept; i++) z[i] = x[c->kept[i]];
    for (i = 0; i < c->n_d; i++) z[c->n_kept + i] = d ? d[i] : 0.0;
}

static double interval(const CosimMpc *c, int k) { return k == 0 ? c->stage.latency : c->stage.sample_time; }

/* -- the parts of a sample ------------------------------------------------------------------------------------ */

int cosim_mpc_static_balance(const CosimMpc *c, const double *x, const double *wind, double *tensions,
                             double *disturbance, double *work) {
    /* ddq = f0 + B_T T + B_d d (the accelerations are affine in both): T the least-squares zero, d the
     * least-squares zero of what T leaves in the directions the tensions cannot take up (rcond: the observer's) */
    SampleWork w;
    int nx = c->stage.nx, nt = n_robots(c), nu = nu_of(c), nd = c->n_d, nv = c->velocity_count, width, r, q, status;
    carve_work(c, work, &w);
    width = nx + nu + 1;
    reduce(c, x, NULL, w.z0);
    for (q = 0; q < nu; q++) w.u0[q] = 0.0;
    status = linear_at(c, w.z0, w.u0, wind, &w);
    if (status) return status;
    for (r = 0; r < nv; r++) {
        const double *row = w.model + (size_t)(c->velocity_start + r) * width;
        double sum = row[nx + nu];
        for (q = 0; q < nx; q++) sum += row[q] * w.z0[q];
        w.f0[r] = sum;
        for (q = 0; q < nt; q++) w.bt[r * nt + q] = row[nx + q];
        for (q = 0; q < nd; q++) w.bd[r * nd + q] = row[c->n_kept + q];
        w.rhs[r] = -sum;
    }
    cosim_lstsq(nv, nt, w.bt, w.rhs, DBL_EPSILON * largest_of(nv, nt), tensions, w.lstsq);
    cosim_untaken_projector(nv, nt, w.bt, DBL_EPSILON * largest_of(nv, nt), w.projector, w.lstsq);
    for (r = 0; r < nv; r++) { /* rhs = f0 + B_T T, then -P rhs; lhs = P B_d */
        double sum = w.f0[r];
        for (q = 0; q < nt; q++) sum += w.bt[r * nt + q] * tensions[q];
        w.model[r] = sum; /* scratch: the model is not needed any more */
    }
    for (r = 0; r < nv; r++) {
        double sum = 0.0;
        for (q = 0; q < nv; q++) sum += w.projector[r * nv + q] * w.model[q];
        w.rhs[r] = -sum;
        for (q = 0; q < nd; q++) {
            double entry = 0.0;
            int s;
            for (s = 0; s < nv; s++) entry += w.projector[r * nv + s] * w.bd[s * nd + q];
            w.lhs[r * nd + q] = entry;
        }
    }
    cosim_lstsq(nv, nd, w.lhs, w.rhs, c->settings.disturbance_rcond, disturbance, w.lstsq);
    for (q = 0; q < nt; q++) tensions[q] = fmax(tensions[q], c->settings.min_tension);
    return 0;
}

void cosim_mpc_hold_formation(const CosimMpc *c, double *memory, const double *x) {
    CosimMpcMemory m;
    int n = n_robots(c), i, axis;
    cosim_mpc_memory_bind(c, memory, &m);
    for (axis = 0; axis < 2; axis++) {
        double mean = 0.0;
        for (i = 0; i < n; i++) mean += x[c->full_position[2 * i + axis]];
        mean /= n;
        for (i = 0; i < n; i++) m.offsets[2 * i + axis] = x[c->full_position[2 * i + axis]] - mean;
    }
    *m.heading = x[c->yaw_index];
    *m.have_formation = 1.0;
}

int cosim_mpc_max_state_rows(const CosimMpc *c) { return 3 * n_robots(c) + 2; }

/* Append the row weight * coefficients (given at ``index``, ``count`` of them) and its target. */
static void add_state_row(int nx, double weight, const int *index, const double *coefficients, int count, double target,
                    double *rows, double *targets, int *ns) {
    int q;
    if (!(weight > 0.0)) return;
    for (q = 0; q < nx; q++) rows[(size_t)*ns * nx + q] = 0.0;
    for (q = 0; q < count; q++) rows[(size_t)*ns * nx + index[q]] += coefficients[q];
    for (q = 0; q < nx; q++) rows[(size_t)*ns * nx + q] *= weight;
    targets[*ns] = weight * target;
    (*ns)++;
}

int cosim_mpc_state_cost(const CosimMpc *c, const double *memory, double *rows, double *targets) {
    /* cosim.mpc.formation: the robots' sideways offsets about the centroid, the yaw, its rate, the speeds */
    const CosimMpcSettings *s = &c->settings;
    CosimMpcMemory m;
    int n = n_robots(c), nx = c->stage.nx, ns = 0, i, j, index[2 * COSIM_MAX_ROBOTS];
    double coefficients[2 * COSIM_MAX_ROBOTS], one = 1.0;
    cosim_mpc_memory_bind(c, (double *)memory, &m);
    if (!(*m.have_formation) || n > COSIM_MAX_ROBOTS) return 0;
    for (i = 0; i < n && s->weight_formation > 0.0; i++) {
        double dx = m.offsets[2 * i], dy = m.offsets[2 * i + 1], radius = hypot(dx, dy), e0, e1;
        if (radius < s->min_radius) continue;
        e0 = -dy / radius;
        e1 = dx / radius;
        for (j = 0; j < n; j++) {
            double share = (i == j ? 1.0 : 0.0) - 1.0 / n;
            index[2 * j] = c->stage.position_index[2 * j];
            index[2 * j + 1] = c->stage.position_index[2 * j + 1];
            coefficients[2 * j] = 0.0 + share * e0;
            coefficients[2 * j + 1] = 0.0 + share * e1;
        }
        add_state_row(nx, s->weight_formation, index, coefficients, 2 * n, 0.0, rows, targets, &ns);
    }
    add_state_row(nx, s->weight_heading, &c->yaw_index, &one, 1, *m.heading, rows, targets, &ns);
    add_state_row(nx, s->weight_heading_rate, &c->yaw_rate_index, &one, 1, 0.0, rows, targets, &ns);
    for (i = 0; i < 2 * n && s->weight_speed > 0.0; i++)
        add_state_row(nx, s->weight_speed, &c->stage.speed_index[i], &one, 1, 0.0, rows, targets, &ns);
    return ns;
}

/* (0 or 1) per robot: 0 for one found stopped. */
static double moving(const CosimMpcMemory *m, int robot) { return m->stopped[robot] != 0.0 ? 0.0 : 1.0; }

/* cosim_mpc_nominal; *rolled_out 1 if x is the shooting of u from z0 (kept: it did not run away). */
static int nominal(const CosimMpc *c, const double *memory, const double *z0, const double *t_prev,
                   const double *wind, double *u, double *x, double *work, int *rolled_out) {
    /* the shifted previous plan, or the held tensions under no acceleration; a stopped robot's axes zero, the
     * committed command first; rolled out (no plan, or nmpc) unless the rollout runs away */
    CosimMpcMemory m;
    SampleWork w;
    int N = c->stage.N, nx = c->stage.nx, nt = n_robots(c), nu = nu_of(c), k, r, have_x = 0, status;
    double largest = 0.0;
    *rolled_out = 0;
    cosim_mpc_memory_bind(c, (double *)memory, &m);
    carve_work(c, work, &w);
    if (*m.have_plan != 0.0) {
        for (k = 0; k < N; k++) {
            int from = k + 1 < N ? k + 1 : N - 1;
            memcpy(u + (size_t)k * nu, m.plan_u + (size_t)from * nu, (size_t)nu * sizeof(double));
            memcpy(x + (size_t)k * nx, m.plan_x + (size_t)from * nx, (size_t)nx * sizeof(double));
        }
        have_x = 1;
    } else {
        for (k = 0; k < N; k++)
            for (r = 0; r < nu; r++) u[k * nu + r] = r < nt ? t_prev[r] : 0.0;
    }
    for (k = 0; k < N; k++)
        for (r = 0; r < 2 * nt; r++) u[k * nu + nt + r] *= moving(&m, r / 2);
    memcpy(u + nt, m.committed, (size_t)(2 * nt) * sizeof(double));
    if (have_x && !c->nmpc) return 0;
    for (k = 0; k < N; k++) {
        status = shoot(c, k == 0 ? z0 : x + (size_t)(k - 1) * nx, u + (size_t)k * nu, wind, interval(c, k),
                       x + (size_t)k * nx, &w);
        if (status) return status;
    }
    for (k = 0; k < N * nx; k++) {
        double gap = fabs(x[k] - z0[k % nx]);
        if (!(gap <= largest)) largest = isnan(gap) ? INFINITY : gap;
    }
    if (!(largest < c->settings.runaway)) /* ran away (nothing keeps the tethers taut under held tensions) */
        for (k = 0; k < N; k++) memcpy(x + (size_t)k * nx, z0, (size_t)nx * sizeof(double));
    else
        *rolled_out = 1;
    return 0;
}

int cosim_mpc_nominal(const CosimMpc *c, const double *memory, const double *z0, const double *t_prev,
                      const double *wind, double *u, double *x, double *work) {
    int rolled_out;
    return nominal(c, memory, z0, t_prev, wind, u, x, work, &rolled_out);
}

void cosim_mpc_check_stalls(const CosimMpc *c, double *memory, const double *x, const double *payload) {
    CosimMpcMemory bound, *m = &bound;
    int n = n_robots(c), i, any = 0;
    cosim_mpc_memory_bind(c, memory, m);
    if (*m->have_velocities == 0.0) return;
    for (i = 0; i < n; i++) {
        double planned = hypot(m->planned_velocities[2 * i], m->planned_velocities[2 * i + 1]);
        double speed = hypot(x[c->full_velocity[2 * i]], x[c->full_velocity[2 * i + 1]]);
        if (planned - speed > fmax(c->settings.stall_speed, 0.5 * planned) && m->stopped[i] == 0.0) {
            m->stopped[i] = 1.0;
            any = 1;
        }
    }
    if (any && *m->have_hold == 0.0) {
        memcpy(m->hold_point, payload, 3 * sizeof(double));
        *m->have_hold = 1.0;
    }
}

/* The observer has no plan to compare the next measurement with. */
static void forget(CosimMpcMemory *m) { *m->have_expected = *m->have_bridge = 0.0; }

static int bridged(const CosimMpc *c) {
    return c->stage.N > 1 && c->stage.latency < c->stage.sample_time * (1.0 - BRIDGE_TOLERANCE);
}

/* The optimised start state z0: x's kept entries and the estimate, updated from x (cosim.mpc.disturbance). */
static int estimate(const CosimMpc *c, CosimMpcMemory *m, const double *x, double payload_height, SampleWork *w) {
    const CosimMpcSettings *s = &c->settings;
    int split = c->stage.split, nd = c->n_d, i, q, status;
    reduce(c, x, m->estimate, w->measured);
    if (payload_height < s->payload_min_z + s->ground_clearance) {
        forget(m);
    } else if (s->disturbance_gain > 0.0 && *m->have_expected != 0.0) {
        double speed, gain, finite = 1.0;
        if (*m->have_bridge != 0.0) {
            status = shoot(c, w->measured, m->bridge_inputs, m->expected_wind, c->stage.latency, w->z0, w);
            if (status) return status;
            memcpy(w->measured, w->z0, (size_t)c->stage.nx * sizeof(double));
        }
        for (i = 0; i < split; i++) w->error[i] = w->measured[i] - m->expected[i];
        speed = sqrt(x[c->balloon_velocity_start] * x[c->balloon_velocity_start] +
                     x[c->balloon_velocity_start + 1] * x[c->balloon_velocity_start + 1] +
                     x[c->balloon_velocity_start + 2] * x[c->balloon_velocity_start + 2]) / s->disturbance_speed;
        cosim_lstsq(split, nd, m->sensitivity, w->error, s->disturbance_rcond, w->step, w->lstsq);
        for (q = 0; q < nd; q++) finite = isfinite(w->step[q]) ? finite : 0.0;
        gain = s->disturbance_gain / (1.0 + speed * speed);
        for (q = 0; q < nd && finite != 0.0; q++) m->estimate[q] = m->estimate[q] + gain * w->step[q];
    }
    reduce(c, x, m->estimate, w->z0);
    return 0;
}

/* What this sample's plan predicts for the next measurement (the observer) and each robot's velocity then (the
 * stall monitor). */
static void expect(const CosimMpc *c, CosimMpcMemory *m, const double *wind, const SampleWork *w) {
    int nx = c->stage.nx, nt = n_robots(c), nu = nu_of(c), split = c->stage.split, nd = c->n_d, node = bridged(c);
    int r, q, s, i;
    const double *t0 = w->transitions, *t1 = w->transitions + (size_t)nx * nx;
    for (r = 0; r < split; r++) {
        for (q = 0; q < nd; q++) {
            double entry;
            if (node) {
                entry = 0.0;
                for (s = 0; s < nx; s++) entry += t1[r * nx + s] * t0[s * nx + c->n_kept + q];
            } else {
                entry = t0[r * nx + c->n_kept + q];
            }
            m->sensitivity[r * nd + q] = entry;
        }
    }
    memcpy(m->expected, w->plan_x + (size_t)node * nx, (size_t)nx * sizeof(double));
    *m->have_expected = 1.0;
    *m->have_bridge = node ? 1.0 : 0.0;
    if (node) memcpy(m->bridge_inputs, w->plan_u + nu, (size_t)nu * sizeof(double));
    memcpy(m->expected_wind, wind, 3 * sizeof(double));
    for (i = 0; i < 2 * nt; i++) {
        double v = w->plan_x[c->stage.speed_index[i]];
        if (node) v += w->plan_u[nu + nt + i] * (c->stage.sample_time - c->stage.latency);
        m->planned_velocities[i] = v;
    }
    *m->have_velocities = 1.0;
}

/* The references of the QP (N x ny): the payload's, held over it while its string is slack and rising at
 * liftoff_speed at most, less the output offset; swing rates 0. */
static void references(const CosimMpc *c, const CosimMpcMemory *m, const double *given, const double *measured,
                       int slack, SampleWork *w) {
    int N = c->stage.N, ny = c->stage.ny, k, r;
    double time = 0.0;
    for (k = 0; k < N; k++) {
        const double *ref = (*m->have_hold != 0.0 && c->settings.stall_hold) ? m->hold_point : given + 3 * k;
        double point[3];
        time += interval(c, k);
        memcpy(point, ref, sizeof point);
        if (slack) {
            point[0] = measured[0];
            point[1] = measured[1];
            point[2] = fmin(point[2], measured[2] + c->settings.liftoff_speed * time);
        }
        for (r = 0; r < ny; r++) w->refs[k * ny + r] = r < 3 ? point[r] - m->output_offset[r] : 0.0;
    }
}

/* -- messages ---------------------------------------------------------------------------------------------- */

static int daqp_words(char *out, size_t size, int flag, int iterations) {
    if (flag == COSIM_QP_TIME_LIMIT)
        return snprintf(out, size, "daqp stopped at the time budget after %d iterations", iterations);
    if (flag == 1 || flag == 2) return snprintf(out, size, "daqp solved in %d iterations", iterations);
    return snprintf(out, size, "daqp exit flag %d after %d iterations", flag, iterations);
}

/* The stage's words (what each DAQP solve did). */
static void stage_message(const CosimStageResult *r, int horizon, char *out, size_t size) {
    size_t used;
    if (horizon == 1) {
        snprintf(out, size, "no free inputs");
        return;
    }
    if (r->all_rows) {
        daqp_words(out, size, r->all_flag, r->all_iterations);
        used = strlen(out);
        snprintf(out + used, size - used, " (all bounds)");
    } else {
        daqp_words(out, size, r->flag, r->iterations);
    }
    if (r->softened) {
        used = strlen(out);
        snprintf(out + used, size - used, "; ");
        used = strlen(out);
        daqp_words(out + used, size - used, r->retry_flag, r->retry_iterations);
        used = strlen(out);
        snprintf(out + used, size - used, " with the tension bounds soft");
    }
}

static void status_message(int status, char *out, size_t size) {
    if (status == COSIM_SINGULAR) snprintf(out, size, "LinAlgError: a linear system of the stage is singular or not finite");
    else snprintf(out, size, "ValueError: the stage's model function or sizes failed (C status %d)", status);
}

/* The status and message of a solved sample: ROBOT_STOPPED while a robot is planned standing still, SOFT_BOUNDS
 * if only a plan with the tension bounds soft was found. */
static void solved_status(const CosimMpc *c, const CosimMpcMemory *m, int softened, CosimMpcResult *result) {
    int n = n_robots(c), i, first = 1;
    size_t used = 0;
    char names[COSIM_MESSAGE_SIZE];
    names[0] = '\0';
    for (i = 0; i < n; i++) {
        if (m->stopped[i] == 0.0) continue;
        if (!first) used += (size_t)snprintf(names + used, sizeof names - used, ", ");
        if (used < sizeof names) used += (size_t)snprintf(names + used, sizeof names - used, c->robot_name_format, i + 1);
        if (used >= sizeof names) used = sizeof names - 1;
        first = 0;
    }
    if (first) {
        result->status = softened ? COSIM_STATUS_SOFT_BOUNDS : COSIM_STATUS_OK;
        return;
    }
    result->status = COSIM_STATUS_ROBOT_STOPPED;
    if (c->settings.stall_hold)
        snprintf(result->message, sizeof result->message, "%s stopped following the commands (slower than half the "
                 "planned speed and by more than %g m/s): planned standing still, holding the payload at %.3f, %.3f, "
                 "%.3f m", names, c->settings.stall_speed, m->hold_point[0], m->hold_point[1], m->hold_point[2]);
    else
        snprintf(result->message, sizeof result->message, "%s stopped following the commands (slower than half the "
                 "planned speed and by more than %g m/s): planned standing still, tracking on", names,
                 c->settings.stall_speed);
}

/* -- a sample --------------------------------------------------------------------------------------------------- */

/* The accelerations of the plan's next interval (a_1; none with a horizon of one sample). */
static void next_accelerations(const CosimMpc *c, const CosimMpcMemory *m, CosimMpcResult *result) {
    int nt = n_robots(c), nu = nu_of(c), i;
    for (i = 0; i < nt; i++) {
        result->accelerations[3 * i] = c->stage.N > 1 ? m->plan_u[nu + nt + 2 * i] : 0.0;
        result->accelerations[3 * i + 1] = c->stage.N > 1 ? m->plan_u[nu + nt + 2 * i + 1] : 0.0;
        result->accelerations[3 * i + 2] = 0.0;
    }
}

/* A failed solve: the shifted previous plan, or, without one, braking to rest within a_max. */
static void fallback(const CosimMpc *c, CosimMpcMemory *m, const double *x, const char *why, CosimMpcResult *result) {
    int N = c->stage.N, nx = c->stage.nx, nt = n_robots(c), nu = nu_of(c), i;
    char reason[COSIM_MESSAGE_SIZE];
    snprintf(reason, sizeof reason, "%s", why);
    if (*m->have_plan != 0.0) {
        memmove(m->plan_u, m->plan_u + nu, (size_t)(N - 1) * nu * sizeof(double));
        memmove(m->plan_x, m->plan_x + nx, (size_t)(N - 1) * nx * sizeof(double));
        result->status = COSIM_STATUS_FALLBACK;
        snprintf(result->message, sizeof result->message, "solve failed (%.400s): shifted previous plan", reason);
        next_accelerations(c, m, result);
        return;
    }
    for (i = 0; i < 2 * nt; i++) {
        double v = x[c->full_velocity[i]], a = isnan(v) ? 0.0 : -v / c->stage.sample_time;
        result->accelerations[3 * (i / 2) + i % 2] = fmin(fmax(a, -c->stage.a_max), c->stage.a_max);
    }
    for (i = 0; i < nt; i++) result->accelerations[3 * i + 2] = 0.0;
    result->status = COSIM_STATUS_STOPPING;
    snprintf(result->message, sizeof result->message, "solve failed (%.400s): braking to rest", reason);
}

/* The stage's input for this sample's QP about w->u_nom, w->x_nom. */
static CosimStageInput stage_input(const CosimMpc *c, CosimMpcMemory *m, int ns, SampleWork *w, const double *wind,
                                   unsigned char *stopped) {
    const CosimMpcSettings *s = &c->settings;
    CosimStageInput in;
    int i;
    memset(&in, 0, sizeof in);
    in.x0 = w->z0;
    in.u_nom = w->u_nom;
    in.x_nom = w->x_nom;
    in.wind = wind;
    in.refs = w->refs;
    in.t_prev = w->t_prev;
    in.committed = m->committed;
    in.stopped = stopped;
    in.state_rows = w->state_rows;
    in.state_targets = w->state_targets;
    in.ns = ns;
    in.limits.min_tension = s->min_tension;
    in.limits.max_speed = s->max_speed;
    in.limits.max_ugv_position = s->max_ugv_position;
    for (i = 0; i < 3; i++) { /* the box is for the measured payload: the model's is offset from it */
        double low = i < 2 ? -s->max_payload_horizontal : s->payload_min_z;
        double high = i < 2 ? s->max_payload_horizontal : s->payload_max_z;
        in.limits.payload_low[i] = low - m->output_offset[i];
        in.limits.payload_high[i] = high - m->output_offset[i];
    }
    in.limits.slack_limit_sq = s->slack_limit_sq;
    in.lengths_sq = w->lengths_sq;
    in.first_scale = m->first_scale;
    in.scale = m->scale;
    in.first_scaled = (int)*m->first_scaled;
    in.scaled = (int)*m->scaled;
    in.deadline = s->time_budget > 0.0 ? cosim_clock() + s->time_budget : 0.0;
    return in;
}

/* The QP (ltv) or the SQP (nmpc) from the nominal trajectory; 0, a C status, the plan in w->plan_u, plan_x. */
static int optimise(const CosimMpc *c, CosimMpcMemory *m, CosimStageInput *in, SampleWork *w, CosimStageResult *stage,
                    int *iterations, int *out_of_time, int *heap_allocations, char *message, size_t size) {
    int N = c->stage.N, nx = c->stage.nx, nu = nu_of(c), status;
    memset(stage, 0, sizeof *stage);
    stage->u = w->plan_u;
    stage->x = w->plan_x;
    stage->transitions = w->transitions;
    if (c->nmpc) {
        CosimSqpResult progress;
        memset(&progress, 0, sizeof progress);
        status = cosim_sqp_solve(&c->stage, &c->sqp, in, w->u_nom, w->x_nom, stage, &progress, w->stage);
        *iterations = progress.iterations;
        *heap_allocations = progress.heap_allocations;
        *out_of_time = progress.out_of_time;
        if (status == 0 && stage->solved) {
            snprintf(message, size, "%s: gap %.1e after %d SQP iterations%s", progress.converged ? "converged" : "stopped",
                     progress.gap, progress.iterations, progress.out_of_time ? " (the time budget spent)" : "");
            memcpy(w->plan_u, w->u_nom, (size_t)N * nu * sizeof(double));
            memcpy(w->plan_x, w->x_nom, (size_t)N * nx * sizeof(double));
        }
    } else {
        status = cosim_stage_solve(&c->stage, in, stage, w->stage);
        *iterations = 1;
        *heap_allocations = stage->heap_allocations;
        *out_of_time = stage->out_of_time;
    }
    *m->first_scaled = in->first_scaled;
    *m->scaled = in->scaled;
    if (status) {
        *iterations = 0;
        status_message(status, message, size);
        return status;
    }
    if (!c->nmpc || !stage->solved) stage_message(stage, N, message, size);
    return 0;
}

int cosim_mpc_plan(const CosimMpc *c, double *memory, const double *z0, const double *t_prev, const double *refs,
                   const double *wind, const double *u_nom, const double *x_nom, double *u, double *x,
                   double *lengths_sq, int *solved, int *softened, CosimMpcResult *result, double *work) {
    CosimMpcMemory m;
    CosimStageInput in;
    CosimStageResult stage;
    SampleWork w;
    int N = c->stage.N, nx = c->stage.nx, nt = n_robots(c), nu = nu_of(c), i, ns, status;
    unsigned char stopped[COSIM_MAX_ROBOTS];
    if (N < 1 || nt < 1 || nt > COSIM_MAX_ROBOTS) return COSIM_BAD_SIZE;
    cosim_mpc_memory_bind(c, memory, &m);
    carve_work(c, work, &w);
    result->iterations = result->out_of_time = result->heap_allocations = 0;
    result->message[0] = '\0';
    memcpy(w.z0, z0, (size_t)nx * sizeof(double));
    memcpy(w.t_prev, t_prev, (size_t)nt * sizeof(double));
    memcpy(w.refs, refs, (size_t)N * c->stage.ny * sizeof(double));
    memcpy(w.u_nom, u_nom, (size_t)N * nu * sizeof(double));
    memcpy(w.x_nom, x_nom, (size_t)N * nx * sizeof(double));
    for (i = 0; i < nt; i++) stopped[i] = (unsigned char)(m.stopped[i] != 0.0);
    ns = cosim_mpc_state_cost(c, memory, w.state_rows, w.state_targets);
    in = stage_input(c, &m, ns, &w, wind, stopped);
    status = optimise(c, &m, &in, &w, &stage, &result->iterations, &result->out_of_time, &result->heap_allocations,
                      result->message, sizeof result->message);
    *solved = status == 0 && stage.solved;
    *softened = stage.softened;
    if (*solved) {
        memcpy(u, w.plan_u, (size_t)N * nu * sizeof(double));
        memcpy(x, w.plan_x, (size_t)N * nx * sizeof(double));
    }
    memcpy(lengths_sq, w.lengths_sq, (size_t)nt * sizeof(double));
    return status;
}

static int all_finite(const double *v, size_t count) {
    size_t i;
    for (i = 0; i < count; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

/* A state with entries that are not finite: no solve (a fallback naming them). */
static int refuse_state(const CosimMpc *c, CosimMpcMemory *m, const double *x, CosimMpcResult *result) {
    char why[COSIM_MESSAGE_SIZE];
    size_t used;
    int i, first = 1;
    if (all_finite(x, (size_t)c->n_full)) return 0;
    used = (size_t)snprintf(why, sizeof why, "state entries [");
    for (i = 0; i < c->n_full && used < sizeof why; i++) {
        if (isfinite(x[i])) continue;
        used += (size_t)snprintf(why + used, sizeof why - used, first ? "%d" : ", %d", i);
        first = 0;
    }
    if (used < sizeof why) snprintf(why + used, sizeof why - used, "] are not finite");
    fallback(c, m, x, why, result);
    return 1;
}

int cosim_mpc_sample(const CosimMpc *c, double *memory, const CosimMpcMeasurement *measured, CosimMpcResult *result,
                     double *work) {
    const CosimMpcSettings *s = &c->settings;
    CosimMpcMemory m;
    CosimStageInput in;
    CosimStageResult stage;
    SampleWork w;
    int N = c->stage.N, nx = c->stage.nx, nt = n_robots(c), nu = nu_of(c), i, ns, status, slack, ok, rolled_out;
    double model_payload[3], payload[3], zero_wind[3] = {0.0, 0.0, 0.0};
    const double *wind = measured->wind ? measured->wind : zero_wind;
    unsigned char stopped[COSIM_MAX_ROBOTS];
    if (N < 1 || nt < 1 || nt > COSIM_MAX_ROBOTS || c->n_kept + c->n_d != nx) return COSIM_BAD_SIZE;
    cosim_mpc_memory_bind(c, memory, &m);
    carve_work(c, work, &w);
    result->iterations = result->out_of_time = result->heap_allocations = 0;
    result->message[0] = '\0';
    if (!refuse_state(c, &m, measured->state, result)) {
        reduce(c, measured->state, NULL, w.z0);
        for (i = 0; i < nu; i++) w.u0[i] = 0.0;
        status = linear_at(c, w.z0, w.u0, wind, &w); /* the rigid pendulum's payload y(x)[0:3] */
        if (status) return status;
        memcpy(model_payload, w.y, sizeof model_payload);
        for (i = 0; i < 3; i++) m.output_offset[i] = 0.0;
        if (measured->payload_position && all_finite(measured->payload_position, 3))
            for (i = 0; i < 3; i++) m.output_offset[i] = measured->payload_position[i] - model_payload[i];
        for (i = 0; i < 3; i++) payload[i] = model_payload[i] + m.output_offset[i];
        cosim_mpc_check_stalls(c, memory, measured->state, payload);
        for (i = 0; i < 2 * nt; i++) m.committed[i] *= moving(&m, i / 2); /* a stopped robot does not move */
        for (i = 0; i < nt; i++) stopped[i] = (unsigned char)(m.stopped[i] != 0.0);
        slack = isfinite(measured->ground_force) && measured->ground_force > s->slack_ground_force;
        references(c, &m, measured->references, payload, slack, &w);
        if (*m.have_formation == 0.0) cosim_mpc_hold_formation(c, memory, measured->state);
        if (*m.have_tensions == 0.0) {
            double rate = 0.0;
            status = cosim_mpc_static_balance(c, measured->state, wind, w.t_prev, w.trim, work);
            if (status) return status;
            for (i = 0; i < c->velocity_count; i++) rate = fmax(rate, fabs(measured->state[c->velocity_start + i]));
            if (s->disturbance_gain > 0.0 && rate < s->rest_rate) memcpy(m.estimate, w.trim, (size_t)c->n_d * sizeof(double));
        } else {
            memcpy(w.t_prev, m.previous_tensions, (size_t)nt * sizeof(double));
        }
        status = estimate(c, &m, measured->state, payload[2], &w);
        if (status) return status;
        ns = cosim_mpc_state_cost(c, memory, w.state_rows, w.state_targets);
        status = nominal(c, memory, w.z0, w.t_prev, wind, w.u_nom, w.x_nom, work, &rolled_out);
        if (status) return status;
        in = stage_input(c, &m, ns, &w, wind, stopped);
        in.rolled_out = rolled_out;
        status = optimise(c, &m, &in, &w, &stage, &result->iterations, &result->out_of_time, &result->heap_allocations,
                      result->message, sizeof result->message);
        ok = status == 0 && stage.solved && all_finite(w.plan_u, (size_t)N * nu) && all_finite(w.plan_x, (size_t)N * nx);
        if (ok) {
            memcpy(m.plan_u, w.plan_u, (size_t)N * nu * sizeof(double));
            memcpy(m.plan_x, w.plan_x, (size_t)N * nx * sizeof(double));
            *m.have_plan = 1.0;
            memcpy(m.previous_tensions, w.plan_u, (size_t)nt * sizeof(double));
            *m.have_tensions = 1.0;
            expect(c, &m, wind, &w);
            solved_status(c, &m, stage.softened, result);
            next_accelerations(c, &m, result);
        } else {
            char why[COSIM_MESSAGE_SIZE];
            forget(&m);
            *m.have_velocities = 0.0;
            memcpy(why, result->message, sizeof why);
            fallback(c, &m, measured->state, why, result);
        }
    }
    for (i = 0; i < nt; i++) { /* the accelerations applying during the next sample */
        m.committed[2 * i] = result->accelerations[3 * i];
        m.committed[2 * i + 1] = result->accelerations[3 * i + 1];
    }
    return 0;
}
