/* One QP of the MPC, built and solved (mpc_stage.h). */
#include "mpc_stage.h"

#include <math.h>
#include <string.h>
#include <time.h>

#include "mpc_qp.h"

#define DAQP_BIG 1e30       /* DAQP's infinity */
#define DAQP_EQUALITY 5     /* sense: active and immutable */
#define DAQP_SOFT 8         /* sense: may be violated, at a large cost */
#define ROW_TOLERANCE 1e-9  /* a row left out is broken beyond this */

/* The workspace, carved into arrays (offsets from its start, in doubles). */
typedef struct {
    double *points, *inputs, *models, *y, *yx, *k, *kx, *a_d, *b_d, *d, *zoh, *taut_rhs;
    double *f, *j, *t, *a, *b, *dd, *elim, *gamma, *offset, *trows, *toff, *hessian, *gradient, *objective, *w_nom;
    double *rows, *lower, *upper, *qp_hessian, *qp_gradient, *qp_rows, *qp_upper, *qp_lower, *w;
    unsigned char *slack_stage, *slack, *near, *soft;
    int *sense;
    unsigned char *arena;
    const double **arg;
    double **res, *casadi_w;
    long long *iw;
} Work;

static size_t doubles_for_bytes(size_t bytes) { return (bytes + sizeof(double) - 1) / sizeof(double); }

/* Lay the workspace out from ``base`` (NULL: only count); returns its size in doubles. */
static size_t carve(const CosimStageModel *m, int ns, double *base, Work *w) {
    size_t used = 0;
    int N = m->N, nx = m->nx, nt = m->nt, ny = m->ny, nu = 3 * nt, na = 2 * nt, nf = (N - 1) * na;
    int width = nx + nu + 1, capacity = (N - 1) * (6 * nt + 3) + 1;
    size_t zoh_first = cosim_zoh_work_size(1, nx, nu), zoh_rest = cosim_zoh_work_size(N > 1 ? N - 1 : 1, nx, nu);
#define TAKE(field, count) do { w->field = base ? (void *)(base + used) : NULL; used += (size_t)(count); } while (0)
    TAKE(points, (N + 1) * nx); TAKE(inputs, (N + 1) * nu);
    TAKE(models, (size_t)(N + 1) * nx * width); TAKE(y, (N + 1) * ny); TAKE(yx, (size_t)(N + 1) * ny * nx);
    TAKE(k, (N + 1) * nt); TAKE(kx, (size_t)(N + 1) * nt * nx);
    TAKE(a_d, (size_t)N * nx * nx); TAKE(b_d, (size_t)N * nx * nu); TAKE(d, N * nx);
    TAKE(zoh, zoh_first > zoh_rest ? zoh_first : zoh_rest); TAKE(taut_rhs, N * nt);
    TAKE(f, (size_t)N * nt * nx); TAKE(j, (size_t)N * nt * na); TAKE(t, N * nt); TAKE(a, (size_t)N * nx * nx);
    TAKE(b, (size_t)N * nx * na); TAKE(dd, N * nx); TAKE(elim, cosim_eliminate_work_size(nx, nt, na));
    TAKE(gamma, (size_t)N * nx * (nf + 1)); TAKE(offset, N * nx); TAKE(trows, (size_t)N * nt * (nf + 1));
    TAKE(toff, N * nt); TAKE(hessian, (size_t)nf * nf + 1); TAKE(gradient, nf + 1);
    TAKE(objective, cosim_qp_objective_work_size(N, nx, nt, ny, ns)); TAKE(w_nom, nf + 1);
    TAKE(rows, (size_t)capacity * (nf + 1)); TAKE(lower, capacity + nf); TAKE(upper, capacity + nf);
    TAKE(qp_hessian, (size_t)nf * nf + 1); TAKE(qp_gradient, nf + 1); TAKE(qp_rows, (size_t)capacity * (nf + 1));
    TAKE(qp_upper, nf + capacity); TAKE(qp_lower, nf + capacity); TAKE(w, nf + 1);
    TAKE(slack_stage, doubles_for_bytes((size_t)N * nt)); TAKE(slack, doubles_for_bytes((size_t)nt));
    TAKE(near, doubles_for_bytes((size_t)capacity)); TAKE(soft, doubles_for_bytes((size_t)capacity));
    TAKE(sense, doubles_for_bytes(sizeof(int) * (size_t)(nf + capacity)));
    TAKE(arena, doubles_for_bytes(cosim_arena_bound(nf, nf + capacity, capacity)));
    TAKE(arg, doubles_for_bytes(sizeof(double *) * (size_t)(m->linear.n_arg + 1)));
    TAKE(res, doubles_for_bytes(sizeof(double *) * (size_t)(m->linear.n_res + 1)));
    TAKE(iw, doubles_for_bytes(sizeof(long long) * (size_t)(m->linear.n_iw + 1)));
    TAKE(casadi_w, m->linear.n_w + 1);
#undef TAKE
    return used;
}

double cosim_clock(void) {
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
}

size_t cosim_stage_work_size(const CosimStageModel *model, int ns) {
    Work w;
    return carve(model, ns, NULL, &w);
}

/* The linearisation at every point (x_0 = x0, x_1^nom..x_N^nom) under u_0..u_{N-1}, u_{N-1} again at x_N. */
static int linearise(const CosimStageModel *m, const CosimStageInput *in, Work *w) {
    int N = m->N, nx = m->nx, nt = m->nt, ny = m->ny, nu = 3 * nt, width = nx + nu + 1, point;
    memcpy(w->points, in->x0, (size_t)nx * sizeof(double));
    memcpy(w->points + nx, in->x_nom, (size_t)N * nx * sizeof(double));
    memcpy(w->inputs, in->u_nom, (size_t)N * nu * sizeof(double));
    memcpy(w->inputs + (size_t)N * nu, in->u_nom + (size_t)(N - 1) * nu, (size_t)nu * sizeof(double));
    for (point = 0; point <= N; point++) {
        w->arg[0] = w->points + (size_t)point * nx;
        w->arg[1] = w->inputs + (size_t)point * nu;
        w->arg[2] = in->wind;
        w->arg[3] = m->params;
        w->res[0] = w->models + (size_t)point * nx * width; /* [A, B, c]' column-major: [A, B, c] row-major */
        w->res[1] = w->y + (size_t)point * ny;
        w->res[2] = w->yx + (size_t)point * ny * nx;
        w->res[3] = w->k + (size_t)point * nt;
        w->res[4] = w->kx + (size_t)point * nt * nx;
        if (m->linear.eval(w->arg, w->res, w->iw, w->casadi_w, 0) != 0) return COSIM_BAD_SIZE + 1;
    }
    return 0;
}

/* Whether any tether is elastic (more than three share the load; mpc_stage.h, compliance). */
static int any_compliant(const CosimStageModel *m) {
    int i;
    for (i = 0; i < m->nt; i++)
        if (m->compliance[i] != 0.0) return 1;
    return 0;
}

/* The squared lengths L_i^2 the taut rows hold (QpStage: MpcController.effective_lengths_sq), from the
 * measured K_i(x0) and the tensions of the plan now applying; whether every measured length was plausible. */
static void effective_lengths(const CosimStageModel *m, CosimStageInput *in, const double *measured_sq) {
    int i, compliant = any_compliant(m), plausible = 1;
    for (i = 0; i < m->nt; i++) {
        double length = sqrt(fmax(measured_sq[i], 0.0));
        if (compliant) length -= in->t_prev[i] / m->tether_stiffness;
        if (!(fabs(length / m->tether_length - 1.0) <= m->length_band)) {
            length = m->tether_length;
            plausible = 0;
        }
        if (compliant && in->stopped[i]) length = m->tether_length; /* a tether let go slack */
        in->lengths_sq[i] = length * length;
    }
    in->plausible = plausible;
    in->have_lengths = 1;
}

/* The tethers let go slack: those of robots found stopped, if the tethers are elastic (more than three). */
static void slack_tethers(const CosimStageModel *m, const CosimStageInput *in, Work *w) {
    int i, k, compliant = any_compliant(m);
    for (i = 0; i < m->nt; i++) w->slack[i] = (unsigned char)(compliant && in->stopped[i]);
    for (k = 0; k < m->N; k++) memcpy(w->slack_stage + (size_t)k * m->nt, w->slack, (size_t)m->nt);
}

/* The stage models, the elimination and the affine prediction. */
static int predict(const CosimStageModel *m, CosimStageInput *in, Work *w) {
    int N = m->N, nx = m->nx, nt = m->nt, nu = 3 * nt, width = nx + nu + 1, k, r, q, status;
    status = linearise(m, in, w);
    if (status) return status;
    status = cosim_zoh(1, nx, nu, w->models, m->split, m->latency, in->first_scale, &in->first_scaled, w->a_d, w->b_d,
                       w->d, w->zoh);
    if (status == 0 && N > 1)
        status = cosim_zoh(N - 1, nx, nu, w->models + (size_t)nx * width, m->split, m->sample_time, in->scale,
                           &in->scaled, w->a_d + (size_t)nx * nx, w->b_d + (size_t)nx * nu, w->d + nx, w->zoh);
    if (status) return status;
    if (in->shooting) { /* d_k = F_k - A_k x_k^nom - B_k u_k^nom: exact at the nominal point */
        for (k = 0; k < N; k++) {
            const double *ak = w->a_d + (size_t)k * nx * nx, *bk = w->b_d + (size_t)k * nx * nu;
            const double *xk = w->points + (size_t)k * nx, *uk = in->u_nom + (size_t)k * nu;
            for (r = 0; r < nx; r++) {
                double sum = in->shooting[k * nx + r];
                for (q = 0; q < nx; q++) sum -= ak[r * nx + q] * xk[q];
                for (q = 0; q < nu; q++) sum -= bk[r * nu + q] * uk[q];
                w->d[k * nx + r] = sum;
            }
        }
    }
    if (!in->have_lengths) effective_lengths(m, in, w->k);
    for (k = 0; k < N; k++) { /* L^2 - K^nom + dK/dx x^nom at x_1..x_N */
        for (r = 0; r < nt; r++) {
            const double *kxr = w->kx + ((size_t)(k + 1) * nt + r) * nx;
            double sum = in->lengths_sq[r] - w->k[(k + 1) * nt + r];
            for (q = 0; q < nx; q++) sum += kxr[q] * in->x_nom[k * nx + q];
            w->taut_rhs[k * nt + r] = sum;
        }
    }
    slack_tethers(m, in, w);
    status = cosim_eliminate_tensions(N, nx, nt, 2 * nt, w->a_d, w->b_d, w->d, w->kx + (size_t)nt * nx, w->taut_rhs,
                                      m->compliance, w->slack_stage, w->f, w->j, w->t, w->a, w->b, w->dd, w->elim);
    if (status) return status;
    cosim_qp_predict(N, nx, nt, w->f, w->j, w->t, w->a, w->b, w->dd, in->x0, in->committed, w->gamma, w->offset,
                     w->trows, w->toff);
    return 0;
}

/* DAQP on the bounds and the general rows marked in ``use`` (NULL: all), ``soften`` extra rows soft
 * (the first ``soften`` rows); returns DAQP's flag (found: 1 or 2 and w finite), w in w->w. */
static int solve_rows(const CosimStageModel *m, const CosimStageInput *in, Work *w, int count,
                      const unsigned char *use, int soften, CosimStageResult *out, int *iterations) {
    int nf = (m->N - 1) * 2 * m->nt, r, i, used = 0, flag, capacity = (m->N - 1) * (6 * m->nt + 3) + 1;
    double time_limit = 0.0;
    CosimArena arena;
    for (i = 0; i < nf; i++) {
        w->qp_upper[i] = w->upper[count + i];
        w->qp_lower[i] = w->lower[count + i];
    }
    for (r = 0; r < count; r++) {
        if (use && !use[r]) continue;
        memcpy(w->qp_rows + (size_t)used * nf, w->rows + (size_t)r * nf, (size_t)nf * sizeof(double));
        w->qp_upper[nf + used] = w->upper[r];
        w->qp_lower[nf + used] = w->lower[r];
        w->sense[nf + used] = (w->soft[r] || r < soften) ? DAQP_SOFT : 0;
        used++;
    }
    for (i = 0; i < nf + used; i++) {
        double up = fmin(w->qp_upper[i], DAQP_BIG), low = fmax(w->qp_lower[i], -DAQP_BIG);
        w->qp_upper[i] = up;
        w->qp_lower[i] = low;
        if (i < nf) w->sense[i] = 0;
        if (fabs(up - low) <= 1e-12 * (1.0 + fabs(up))) w->sense[i] |= DAQP_EQUALITY;
    }
    memcpy(w->qp_hessian, w->hessian, (size_t)nf * nf * sizeof(double));
    memcpy(w->qp_gradient, w->gradient, (size_t)nf * sizeof(double));
    if (in->deadline > 0.0) { /* the time left; none left: as DAQP's own time limit */
        time_limit = in->deadline - cosim_clock();
        if (!(time_limit > 0.0)) {
            *iterations = 0;
            out->out_of_time = 1;
            return COSIM_QP_TIME_LIMIT;
        }
    }
    arena.base = w->arena;
    arena.size = cosim_arena_bound(nf, nf + capacity, capacity);
    arena.used = arena.high_water = 0;
    arena.heap_allocations = 0;
    flag = cosim_qp_solve(nf, used, w->qp_hessian, w->qp_gradient, w->qp_rows, w->qp_upper, w->qp_lower, w->sense, 0,
                          time_limit, &arena, w->w, iterations);
    out->heap_allocations += arena.heap_allocations;
    if (flag == COSIM_QP_TIME_LIMIT) out->out_of_time = 1;
    for (i = 0; i < nf && (flag == 1 || flag == 2); i++)
        if (!isfinite(w->w[i])) flag = -100;
    return flag;
}

static int found(int flag) { return flag == 1 || flag == 2; }

/* Whether w breaks a general row that was left out (not ``near``). */
static int breaks_a_row_left_out(int nf, int count, const Work *w) {
    int r, c;
    for (r = 0; r < count; r++) {
        double value = 0.0;
        if (w->near[r]) continue;
        for (c = 0; c < nf; c++) value += w->rows[(size_t)r * nf + c] * w->w[c];
        if (fmax(w->lower[r] - value, 0.0) + fmax(value - w->upper[r], 0.0) > ROW_TOLERANCE) return 1;
    }
    return 0;
}

/* U = [T_k, a_k] (a_0 committed) and X = G w + c of the solution w. */
static void write_plan(const CosimStageModel *m, const CosimStageInput *in, const Work *w, CosimStageResult *out) {
    int N = m->N, nx = m->nx, nt = m->nt, na = 2 * nt, nu = 3 * nt, nf = (N - 1) * na, k, r;
    for (k = 0; k < N; k++) { /* T_k = toff_k + trows_k w, then the accelerations */
        cosim_dot_rows(nt, w->trows + (size_t)k * nt * nf, (size_t)nf, w->w, nf, w->toff + (size_t)k * nt, out->u + (size_t)k * nu);
        for (r = 0; r < na; r++) out->u[k * nu + nt + r] = k == 0 ? in->committed[r] : w->w[(k - 1) * na + r];
    }
    cosim_dot_rows(N * nx, w->gamma, (size_t)nf, w->w, nf, w->offset, out->x); /* x_{k+1} = c_k + Gamma_k w, all k */
    memcpy(out->transitions, w->a, (size_t)(N < 2 ? N : 2) * nx * nx * sizeof(double)); /* the observer's two */
}

int cosim_stage_solve(const CosimStageModel *m, CosimStageInput *in, CosimStageResult *out, double *work) {
    int N = m->N, nx = m->nx, nt = m->nt, ny = m->ny, na = 2 * nt, nu = 3 * nt, nf = (N - 1) * na, count, i, k;
    int status, any_stopped = 0;
    Work w;
    if (N < 1 || nx < 1 || nt < 1 || ny < 3 || in->ns < 0) return COSIM_BAD_SIZE;
    carve(m, in->ns, work, &w);
    out->flag = out->iterations = out->all_rows = out->all_flag = out->all_iterations = 0;
    out->softened = out->retry_flag = out->retry_iterations = out->solved = 0;
    out->out_of_time = out->heap_allocations = 0;
    status = predict(m, in, &w);
    if (status) return status;
    for (k = 1; k < N; k++) memcpy(w.w_nom + (size_t)(k - 1) * na, in->u_nom + (size_t)k * nu + nt, (size_t)na * sizeof(double));
    cosim_qp_objective(N, nx, nt, ny, in->ns, w.gamma, w.offset, w.trows, w.toff, w.y + ny, w.yx + (size_t)ny * nx,
                       in->x_nom, in->refs, m->output_weights, m->tension_weights, in->state_rows, in->state_targets,
                       m->accel_hessian, m->accel_gradient_map, in->committed, in->t_prev, in->damping, w.w_nom,
                       w.hessian, w.gradient, w.objective);
    count = cosim_qp_rows(N, nx, nt, ny, w.gamma, w.offset, w.trows, w.toff, w.y + ny, w.yx + (size_t)ny * nx,
                          w.k + nt, w.kx + (size_t)nt * nx, in->u_nom, in->x_nom, w.slack, m->speed_index,
                          m->position_index, &in->limits, w.rows, w.lower, w.upper, w.near, w.soft);
    for (i = 0; i < nf; i++) { /* |a| <= a_max; a robot found stopped: a = 0 (stored after the rows' bounds) */
        double bound = in->stopped[(i % na) / 2] ? 0.0 : m->a_max;
        w.lower[count + i] = -bound;
        w.upper[count + i] = bound;
    }
    for (i = 0; i < nt; i++) any_stopped = any_stopped || in->stopped[i];
    if (nf == 0) { /* a horizon of one sample: nothing to decide */
        out->flag = 1;
        out->solved = 1;
        write_plan(m, in, &w, out);
        return 0;
    }
    out->flag = solve_rows(m, in, &w, count, w.near, 0, out, &out->iterations);
    if (found(out->flag) && breaks_a_row_left_out(nf, count, &w)) {
        out->all_rows = 1;
        out->all_flag = solve_rows(m, in, &w, count, NULL, 0, out, &out->all_iterations);
    }
    out->solved = out->all_rows ? found(out->all_flag) : found(out->flag);
    if (!out->solved && !out->out_of_time && (in->plausible || any_stopped)) { /* no plan keeps the tensions: the nearest */
        out->retry_flag = solve_rows(m, in, &w, count, NULL, (N - 1) * nt, out, &out->retry_iterations);
        out->softened = out->solved = found(out->retry_flag);
    }
    if (out->solved) write_plan(m, in, &w, out);
    return 0;
}

/* -- sequential quadratic programming (nmpc) ------------------------------------------------------------------ */

size_t cosim_sqp_work_size(const CosimStageModel *m, const CosimSqpSettings *sqp, int ns) {
    const CosimFunction *f = &sqp->shoot;
    return cosim_stage_work_size(m, ns) + (size_t)m->N * m->nx +
           doubles_for_bytes(sizeof(double *) * (size_t)(f->n_arg + f->n_res + 2)) +
           doubles_for_bytes(sizeof(long long) * (size_t)(f->n_iw + 1)) + (size_t)f->n_w + 1 + (size_t)m->nx;
}

int cosim_shoot(const CosimStageModel *m, const CosimSqpSettings *sqp, const double *x, const double *u,
                const double *wind, double dt, double *next, double *between, const double **arg, double **res,
                long long *iw, double *w) {
    double h = dt / sqp->substeps;
    const double *from = x;
    int step;
    if (sqp->substeps < 1) return COSIM_BAD_SIZE;
    for (step = 0; step < sqp->substeps; step++) { /* alternating buffers, the last step into next */
        double *to = (sqp->substeps - 1 - step) % 2 == 0 ? next : between;
        arg[0] = from;
        arg[1] = u;
        arg[2] = wind;
        arg[3] = &h;
        arg[4] = m->params;
        res[0] = to;
        if (sqp->shoot.eval(arg, res, iw, w, 0) != 0) return COSIM_BAD_SIZE + 2;
        from = to;
    }
    return 0;
}

/* F(x_k, u_k) for k = 0..N-1, x_0 = x0 and x_k = x_nom[k - 1], over the latency, then the sample time; the
 * largest |F_k - x_nom[k]| into *gap. */
static int shoot_all(const CosimStageModel *m, const CosimSqpSettings *sqp, const CosimStageInput *in,
                     const double *u_nom, const double *x_nom, double *shooting, double *scratch, double *gap) {
    const CosimFunction *f = &sqp->shoot;
    const double **arg = (const double **)(void *)scratch;
    double **res = (double **)(void *)(scratch + doubles_for_bytes(sizeof(double *) * (size_t)(f->n_arg + 1)));
    long long *iw = (long long *)(void *)(scratch + doubles_for_bytes(sizeof(double *) * (size_t)(f->n_arg + f->n_res + 2)));
    double *w = scratch + doubles_for_bytes(sizeof(double *) * (size_t)(f->n_arg + f->n_res + 2)) +
                doubles_for_bytes(sizeof(long long) * (size_t)(f->n_iw + 1));
    double *between = w + f->n_w + 1; /* nx: the RK4 steps' intermediate state */
    int N = m->N, nx = m->nx, nu = 3 * m->nt, k, r;
    double largest = 0.0;
    for (k = 0; k < N; k++) {
        double dt = k == 0 ? m->latency : m->sample_time;
        if (cosim_shoot(m, sqp, k == 0 ? in->x0 : x_nom + (size_t)(k - 1) * nx, u_nom + (size_t)k * nu, in->wind, dt,
                        shooting + (size_t)k * nx, between, arg, res, iw, w) != 0)
            return COSIM_BAD_SIZE + 2;
        for (r = 0; r < nx; r++) {
            double gap_r = fabs(shooting[k * nx + r] - x_nom[k * nx + r]);
            if (!(gap_r <= largest)) largest = isnan(gap_r) ? INFINITY : gap_r;
        }
    }
    *gap = largest;
    return 0;
}

int cosim_sqp_solve(const CosimStageModel *m, const CosimSqpSettings *sqp, CosimStageInput *in, double *u_nom,
                    double *x_nom, CosimStageResult *result, CosimSqpResult *progress, double *work) {
    int N = m->N, nx = m->nx, nu = 3 * m->nt, iteration, status, has_previous_gap = 0;
    double *shooting = work + cosim_stage_work_size(m, in->ns), *scratch = shooting + (size_t)N * nx;
    double damping = 0.0, previous_gap = 0.0, gap = 0.0;
    if (sqp->max_iterations < 1) return COSIM_BAD_SIZE;
    if (in->rolled_out) { /* F(x_k, u_k) = x_{k+1}^nom already: what shoot_all would find, to the bit */
        memcpy(shooting, x_nom, (size_t)N * nx * sizeof(double));
    } else {
        status = shoot_all(m, sqp, in, u_nom, x_nom, shooting, scratch, &gap);
        if (status) return status;
    }
    progress->iterations = progress->converged = progress->out_of_time = progress->heap_allocations = 0;
    progress->gap = gap;
    in->shooting = shooting;
    for (iteration = 1; iteration <= sqp->max_iterations; iteration++) {
        if (iteration > 1 && in->deadline > 0.0 && cosim_clock() >= in->deadline) { /* the budget is spent */
            progress->out_of_time = 1;
            break;
        }
        in->damping = damping;
        progress->iterations = iteration;
        status = cosim_stage_solve(m, in, result, work);
        progress->heap_allocations += result->heap_allocations;
        if (result->out_of_time) progress->out_of_time = 1;
        if (status == 0 && result->out_of_time && result->solved == 0 && iteration > 1) { /* the last solved iterate stands */
            result->solved = 1;
            progress->iterations = iteration - 1;
            break;
        }
        if (status || !result->solved) return status;
        memcpy(u_nom, result->u, (size_t)N * nu * sizeof(double));
        memcpy(x_nom, result->x, (size_t)N * nx * sizeof(double));
        status = shoot_all(m, sqp, in, u_nom, x_nom, shooting, scratch, &gap);
        if (status) return status;
        progress->gap = gap;
        if (gap < sqp->defect_tolerance) {
            progress->converged = 1;
            break;
        }
        if (has_previous_gap) { /* Levenberg-Marquardt: more damping after a widening step, less after a narrowing */
            damping = gap > previous_gap ? fmax(10.0 * damping, sqp->step_damping) : 0.1 * damping;
            if (damping < 0.01 * sqp->step_damping) damping = 0.0;
        }
        has_previous_gap = 1; /* a previous gap exists from the second iteration on */
        previous_gap = gap;
    }
    return 0;
}
