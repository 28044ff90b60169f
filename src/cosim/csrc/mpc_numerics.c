/* The MPC's numerical building blocks (mpc_numerics.h). Dense, row-major, no allocation. */
#include "mpc_numerics.h"

#include <math.h>
#include <string.h>

/* Pade-13 coefficients b_0..b_13 (Higham 2005, the ones scipy.linalg.expm uses). */
static const double PADE13[14] = {64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
                                  1187353796428800.0,  129060195264000.0,   10559470521600.0,
                                  670442572800.0,      33522128640.0,       1323241920.0,
                                  40840800.0,          960960.0,            16380.0,
                                  182.0,               1.0};

/* The loops that take a sample's time, compiled twice where GCC can pick one when the library loads (GCC 6+,
 * x86-64 Linux: an ELF ifunc whose resolver is linked in statically): for processors with AVX2 and for any
 * x86-64, both at -O3 (GCC vectorises there). Both do the same operations in the same order (no fused
 * multiply-add: the build's -ffp-contract=off; no reassociation), so they give the same bits, which
 * tests/test_mpc_numerics.py checks against a build without the second copy (-DCOSIM_PORTABLE). Not with clang
 * (`zig cc`): with its copies, the closed loop of its build moved the payload 1e-13 m off GCC's in a trial
 * (cause not found), against the bit-for-bit agreement tests/test_no_compiler.py asks for. */
#if defined(__x86_64__) && defined(__linux__) && !defined(COSIM_PORTABLE) && defined(__GNUC__) && \
    !defined(__clang__) && __GNUC__ >= 6
#define COSIM_HOT __attribute__((target_clones("avx2", "default"), optimize("O3")))
#else
#define COSIM_HOT
#endif

/* fmax(running, value) for a running maximum that starts at a number: value if it is larger, else running (so a
 * NaN value is passed over, as fmax does; equal values keep running, as glibc's fmax keeps its first argument);
 * inline, where fmax is a call. */
static inline double running_max(double running, double value) {
    return value > running ? value : running;
}

/* -- small dense linear algebra ------------------------------------------------------------------------- */

/* Columns of a product's row that product_rows sums in registers at a time. */
#define PRODUCT_BLOCK 16

#if defined(__GNUC__) && !defined(COSIM_PORTABLE)
/* Four doubles that GCC and clang keep in one AVX register (two SSE2 ones in the default copy); each lane's
 * arithmetic is the scalar one (no contraction: -ffp-contract=off). -DCOSIM_PORTABLE builds the plain C loop
 * below instead (any C99 compiler; tests/test_mpc_numerics.py compares the two to the bit). */
typedef double Lanes __attribute__((vector_size(32), aligned(8), may_alias));

/* out[s + 0..16) = sum over k of a[k] b[k][s + 0..16) for the three column offsets s = s0, s1, s2 at once (b with
 * row stride ldb), k = 0, 1, ..., zeros of a skipped: twelve independent sums, so the additions' latency overlaps.
 * Offsets may repeat (the same entries computed twice, to the same values). */
COSIM_HOT static void product_blocks(int q, const double *restrict a, const double *restrict b, int ldb, int s0, int s1,
                                     int s2, double *restrict out) {
    const Lanes zero = {0.0, 0.0, 0.0, 0.0};
    Lanes x0 = zero, x1 = zero, x2 = zero, x3 = zero, y0 = zero, y1 = zero, y2 = zero, y3 = zero;
    Lanes z0 = zero, z1 = zero, z2 = zero, z3 = zero;
    int k;
    for (k = 0; k < q; k++) {
        const double ak = a[k], *row = b + (size_t)k * ldb;
        const Lanes *x = (const Lanes *)(const void *)(row + s0), *y = (const Lanes *)(const void *)(row + s1),
                    *z = (const Lanes *)(const void *)(row + s2);
        if (ak == 0.0) continue;
        x0 += ak * x[0]; x1 += ak * x[1]; x2 += ak * x[2]; x3 += ak * x[3];
        y0 += ak * y[0]; y1 += ak * y[1]; y2 += ak * y[2]; y3 += ak * y[3];
        z0 += ak * z[0]; z1 += ak * z[1]; z2 += ak * z[2]; z3 += ak * z[3];
    }
    {
        Lanes *x = (Lanes *)(void *)(out + s0), *y = (Lanes *)(void *)(out + s1), *z = (Lanes *)(void *)(out + s2);
        x[0] = x0; x[1] = x1; x[2] = x2; x[3] = x3;
        y[0] = y0; y[1] = y1; y[2] = y2; y[3] = y3;
        z[0] = z0; z[1] = z1; z[2] = z2; z[3] = z3;
    }
}
#else
/* out[s + 0..16) = sum over k of a[k] b[k][s + 0..16) for s = s0, s1, s2 (b with row stride ldb), k = 0, 1, ...,
 * zeros of a skipped. */
static void product_blocks(int q, const double *restrict a, const double *restrict b, int ldb, int s0, int s1, int s2,
                           double *restrict out) {
    const int offsets[3] = {s0, s1, s2};
    int block, k, j;
    for (block = 0; block < 3; block++) {
        double sum[PRODUCT_BLOCK] = {0.0};
        const double *column = b + offsets[block];
        for (k = 0; k < q; k++) {
            if (a[k] == 0.0) continue;
            for (j = 0; j < PRODUCT_BLOCK; j++) sum[j] += a[k] * column[(size_t)k * ldb + j];
        }
        memcpy(out + offsets[block], sum, sizeof sum);
    }
}
#endif

/* The first column of a row's block ``index`` of PRODUCT_BLOCK (the last one ends at column c, c >= the block). */
static int block_start(int index, int c) {
    int start = index * PRODUCT_BLOCK;
    return start + PRODUCT_BLOCK > c ? c - PRODUCT_BLOCK : start;
}

/* C (r x c) = A (r x q) B (q x c), A with row stride lda, B and C with row strides ldb, ldc. Each entry is
 * (((0 + A[i][0] B[0][j]) + A[i][1] B[1][j]) + ...), zeros of A skipped: a row's sums are taken PRODUCT_BLOCK
 * columns at a time, three blocks together, in registers and stored once; when c is no multiple of the block, the
 * last block ends at column c and overlaps the one before, whose entries it computes again to the same values. */
COSIM_HOT static void product_rows(int r, int q, int c, const double *restrict a, int lda, const double *restrict b,
                                   int ldb, double *restrict out, int ldc) {
    int i, k, j, group, blocks = (c + PRODUCT_BLOCK - 1) / PRODUCT_BLOCK;
    for (i = 0; i < r; i++) {
        const double *a_row = a + (size_t)i * lda;
        double *out_row = out + (size_t)i * ldc;
        if (c < PRODUCT_BLOCK) {
            for (j = 0; j < c; j++) out_row[j] = 0.0;
            for (k = 0; k < q; k++) {
                if (a_row[k] == 0.0) continue;
                for (j = 0; j < c; j++) out_row[j] += a_row[k] * b[(size_t)k * ldb + j];
            }
            continue;
        }
        for (group = 0; group < blocks; group += 3) {
            int last = blocks - 1;
            product_blocks(q, a_row, b, ldb, block_start(group, c), block_start(group + 1 < last ? group + 1 : last, c),
                           block_start(group + 2 < last ? group + 2 : last, c), out_row);
        }
    }
}

/* C (r x c) = A (r x q) B (q x c), all three dense with rows of their own widths. */
static void multiply(int r, int q, int c, const double *restrict a, const double *restrict b, double *restrict out) {
    product_rows(r, q, c, a, q, b, c, out, c);
}

#if defined(__GNUC__) && !defined(COSIM_PORTABLE)
/* target[s + 0..16) -= f[k] rows[k][s + 0..16) for k = 0..count-1 in order (rows with row stride ld; zeros of f
 * skipped if skip_zeros), for the three column offsets s = s0, s1, s2 at once: every block is loaded before any
 * is stored, so an offset may repeat (the same block computed twice from the same values). */
COSIM_HOT static void subtract_blocks(int count, const double *restrict f, const double *restrict rows, int ld, int s0,
                                      int s1, int s2, double *restrict target, int skip_zeros) {
    Lanes *x = (Lanes *)(void *)(target + s0), *y = (Lanes *)(void *)(target + s1), *z = (Lanes *)(void *)(target + s2);
    Lanes x0 = x[0], x1 = x[1], x2 = x[2], x3 = x[3], y0 = y[0], y1 = y[1], y2 = y[2], y3 = y[3];
    Lanes z0 = z[0], z1 = z[1], z2 = z[2], z3 = z[3];
    int k;
    for (k = 0; k < count; k++) {
        const double fk = f[k], *row = rows + (size_t)k * ld;
        const Lanes *u = (const Lanes *)(const void *)(row + s0), *v = (const Lanes *)(const void *)(row + s1),
                    *t = (const Lanes *)(const void *)(row + s2);
        if (skip_zeros && fk == 0.0) continue;
        x0 -= fk * u[0]; x1 -= fk * u[1]; x2 -= fk * u[2]; x3 -= fk * u[3];
        y0 -= fk * v[0]; y1 -= fk * v[1]; y2 -= fk * v[2]; y3 -= fk * v[3];
        z0 -= fk * t[0]; z1 -= fk * t[1]; z2 -= fk * t[2]; z3 -= fk * t[3];
    }
    x[0] = x0; x[1] = x1; x[2] = x2; x[3] = x3;
    y[0] = y0; y[1] = y1; y[2] = y2; y[3] = y3;
    z[0] = z0; z[1] = z1; z[2] = z2; z[3] = z3;
}
#else
/* target[s + 0..16) -= f[k] rows[k][s + 0..16) for k = 0..count-1 in order, for s = s0, s1, s2 (see above). */
static void subtract_blocks(int count, const double *restrict f, const double *restrict rows, int ld, int s0, int s1,
                            int s2, double *restrict target, int skip_zeros) {
    const int offsets[3] = {s0, s1, s2};
    double block[3][PRODUCT_BLOCK];
    int b, k, j;
    for (b = 0; b < 3; b++) memcpy(block[b], target + offsets[b], sizeof block[b]);
    for (b = 0; b < 3; b++)
        for (k = 0; k < count; k++) {
            if (skip_zeros && f[k] == 0.0) continue;
            for (j = 0; j < PRODUCT_BLOCK; j++) block[b][j] -= f[k] * rows[(size_t)k * ld + offsets[b] + j];
        }
    for (b = 0; b < 3; b++) memcpy(target + offsets[b], block[b], sizeof block[b]);
}
#endif

/* target[0..width) -= f[k] rows[k][0..width) for k = 0..count-1 in order (rows with row stride ld, none of them
 * target; zeros of f skipped if skip_zeros): three blocks of PRODUCT_BLOCK columns at a time in registers, the last
 * three ending at column ``width`` (they may overlap each other, never a block of an earlier three, which is stored
 * already), fewer than PRODUCT_BLOCK columns in a plain loop; each entry's terms in the same order. */
COSIM_HOT static void subtract_rows(int count, const double *restrict f, const double *restrict rows, int ld,
                                    double *restrict target, int width, int skip_zeros) {
    const int triple = 3 * PRODUCT_BLOCK;
    int start = 0, k, j;
    for (; width - start >= PRODUCT_BLOCK; start += triple) {
        int end = width - start > triple ? start + triple : width; /* the columns of these three: [start, end) */
        subtract_blocks(count, f, rows, ld, start, start + PRODUCT_BLOCK < end - PRODUCT_BLOCK ? start + PRODUCT_BLOCK
                        : end - PRODUCT_BLOCK, end - PRODUCT_BLOCK, target, skip_zeros);
        if (end == width) return;
    }
    for (k = 0; k < count; k++) {
        const double fk = f[k], *row = rows + (size_t)k * ld;
        if (skip_zeros && fk == 0.0) continue;
        for (j = start; j < width; j++) target[j] -= fk * row[j];
    }
}

/* Solve A X = B in place (A n x n destroyed, B n x nrhs overwritten by X) by LU with partial pivoting: A's
 * elimination column by column keeps its multipliers in place of the zeros it makes (rows swapped whole, B's with
 * them), then B's rows take the multipliers in their order (forward) and the back substitution, each row as a
 * whole (subtract_rows): every entry of X gets the operations, in the order, of the elimination that updates B
 * at each column, so the same bits. */
COSIM_HOT static int solve_in_place(int n, double *a, int nrhs, double *b) {
    int col, row, j;
    for (col = 0; col < n; col++) {
        int pivot = col;
        double largest = fabs(a[col * n + col]);
        for (row = col + 1; row < n; row++) {
            if (fabs(a[row * n + col]) > largest) {
                largest = fabs(a[row * n + col]);
                pivot = row;
            }
        }
        if (!(largest > 0.0) || !isfinite(largest)) return COSIM_SINGULAR;
        if (pivot != col) {
            for (j = 0; j < n; j++) {
                double swap = a[col * n + j];
                a[col * n + j] = a[pivot * n + j];
                a[pivot * n + j] = swap;
            }
            for (j = 0; j < nrhs; j++) {
                double swap = b[col * nrhs + j];
                b[col * nrhs + j] = b[pivot * nrhs + j];
                b[pivot * nrhs + j] = swap;
            }
        }
        for (row = col + 1; row < n; row++) {
            double factor = a[row * n + col] / a[col * n + col];
            a[row * n + col] = factor; /* the multiplier, for B's rows */
            if (factor == 0.0) continue;
            for (j = col + 1; j < n; j++) a[row * n + j] -= factor * a[col * n + j];
        }
    }
    for (row = 1; row < n; row++) subtract_rows(row, a + (size_t)row * n, b, nrhs, b + (size_t)row * nrhs, nrhs, 1);
    for (row = n - 1; row >= 0; row--) { /* each b[row][j] less a[row][k] b[k][j] for k in order, then divided */
        double *target = b + (size_t)row * nrhs, pivot = a[row * n + row];
        subtract_rows(n - 1 - row, a + (size_t)row * n + row + 1, target + nrhs, nrhs, target, nrhs, 0);
        for (j = 0; j < nrhs; j++) target[j] /= pivot;
    }
    return 0;
}

/* -- balancing -------------------------------------------------------------------------------------------- */

double cosim_balanced_norm(int n, const double *envelope, const double *scale) {
    double norm = 0.0;
    int i, j;
    for (j = 0; j < n; j++) {
        double column = 0.0;
        for (i = 0; i < n; i++) column += fabs(envelope[i * n + j]) * scale[j] / scale[i];
        if (column > norm) norm = column;
    }
    return norm;
}

size_t cosim_balancing_work_size(int n) { return (size_t)n * (size_t)n + 2u * (size_t)n; }

void cosim_balancing(int n, const double *envelope, const double *start, double floor, double tolerance,
                     int max_iterations, double *scale, double *work) {
    double *positive = work, *w = work + (size_t)n * (size_t)n, *sums = w + n, largest = 0.0;
    int i, j, iteration;
    for (i = 0; i < n * n; i++) largest = running_max(largest, fabs(envelope[i]));
    if (largest == 0.0) {
        for (i = 0; i < n; i++) scale[i] = 1.0;
        return;
    }
    for (i = 0; i < n * n; i++) positive[i] = fabs(envelope[i]) + floor * largest;
    for (i = 0; i < n; i++) w[i] = start ? start[i] : 1.0;
    for (iteration = 0; iteration < max_iterations; iteration++) {
        double low = INFINITY, high = 0.0, top = 0.0;
        for (j = 0; j < n; j++) {
            double sum = 0.0;
            for (i = 0; i < n; i++) sum += w[i] * positive[i * n + j];
            sums[j] = sum;
            low = fmin(low, sum / w[j]);
            high = running_max(high, sum / w[j]);
            top = running_max(top, sum);
        }
        if (high <= (1.0 + tolerance) * low) break;
        for (j = 0; j < n; j++) w[j] = sums[j] / top;
    }
    for (i = 0; i < n; i++) scale[i] = 1.0 / w[i];
}

/* -- the exponential of block upper-triangular stacks ---------------------------------------------------- */

/* The nonzero entries of an m x m block, in row-major order: their rows and columns. */
typedef struct {
    int count, *row, *col;
} Pattern;

/* ``pattern`` = the nonzeros of the m x m block z, in row-major order (row and col: m * m ints each). */
static void find_pattern(int m, const double *z, Pattern *pattern) {
    int k, j;
    pattern->count = 0;
    for (k = 0; k < m; k++)
        for (j = 0; j < m; j++)
            if (z[k * m + j] != 0.0) {
                pattern->row[pattern->count] = k;
                pattern->col[pattern->count] = j;
                pattern->count++;
            }
}

/* Top block row of A B for block upper-triangular A, B (n top rows, width n + m, common block bz m x m with the
 * nonzeros ``pattern``): [A_x B_x, A_x B_y + A_y B_z], B_z's nonzeros taken in row-major order (its zeros skipped:
 * the common block of the MPC's models is the robots' double integrators, nilpotent, so its powers are sparse). */
COSIM_HOT static void top_product(int n, int m, const double *restrict a, const double *restrict b, const double *restrict bz,
                                  const Pattern *pattern, double *restrict out) {
    int w = n + m, i, e;
    product_rows(n, n, w, a, w, b, w, out, w);
    for (e = 0; e < pattern->count; e++) {
        int k = pattern->row[e], j = pattern->col[e];
        double value = bz[k * m + j];
        for (i = 0; i < n; i++) out[i * w + n + j] += a[i * w + n + k] * value;
    }
}

/* out = c0 A + c1 B + c2 C (count entries). */
COSIM_HOT static void combine(size_t count, double c0, const double *a, double c1, const double *b, double c2, const double *c,
                    double *out) {
    size_t i;
    for (i = 0; i < count; i++) out[i] = c0 * a[i] + c1 * b[i] + c2 * c[i];
}

/* The common blocks whose nonzeros top_product takes from a Pattern: Z, Z^2, the inner, odd and even polynomials
 * and the approximant R_z. */
#define PATTERNS 6

size_t cosim_expm_work_size(int n, int m) {
    size_t top = (size_t)n * (size_t)(n + m), square = (size_t)m * (size_t)m;
    size_t pattern_doubles = (2u * square * sizeof(int) + sizeof(double) - 1) / sizeof(double);
    return 10u * top + 13u * square + (size_t)n * (size_t)n + 2u * (size_t)(n + m) + PATTERNS * pattern_doubles;
}

/* The common block's polynomials, computed once for the stack, and the nonzeros of those top_product uses. */
typedef struct {
    double *z1, *z2, *z4, *z6, *inner, *odd, *u, *even, *v, *r, *t1, *t2, *t3;
    Pattern z1_nz, z2_nz, inner_nz, odd_nz, even_nz, r_nz;
} BlockPowers;

/* Point the patterns of ``p`` into ``memory`` (PATTERNS of them, 2 m^2 ints each). */
static void place_patterns(int m, int *memory, BlockPowers *p) {
    Pattern *patterns[PATTERNS] = {&p->z1_nz, &p->z2_nz, &p->inner_nz, &p->odd_nz, &p->even_nz, &p->r_nz};
    size_t square = (size_t)m * (size_t)m;
    int i;
    for (i = 0; i < PATTERNS; i++) {
        patterns[i]->count = 0;
        patterns[i]->row = memory + 2u * square * (size_t)i;
        patterns[i]->col = patterns[i]->row + square;
    }
}

COSIM_HOT static int common_block(int m, const double *z1_in, BlockPowers *p) {
    const double *b = PADE13;
    size_t count = (size_t)m * (size_t)m;
    size_t i;
    memcpy(p->z1, z1_in, count * sizeof(double));
    multiply(m, m, m, p->z1, p->z1, p->z2);
    multiply(m, m, m, p->z2, p->z2, p->z4);
    multiply(m, m, m, p->z4, p->z2, p->z6);
    find_pattern(m, p->z1, &p->z1_nz);
    find_pattern(m, p->z2, &p->z2_nz);
    combine(count, b[13], p->z6, b[11], p->z4, b[9], p->z2, p->inner);
    find_pattern(m, p->inner, &p->inner_nz);
    multiply(m, m, m, p->z6, p->inner, p->odd);
    for (i = 0; i < count; i++) p->odd[i] += b[7] * p->z6[i] + b[5] * p->z4[i] + b[3] * p->z2[i];
    for (i = 0; i < (size_t)m; i++) p->odd[i * (size_t)m + i] += b[1];
    find_pattern(m, p->odd, &p->odd_nz);
    multiply(m, m, m, p->z1, p->odd, p->u);
    combine(count, b[12], p->z6, b[10], p->z4, b[8], p->z2, p->even);
    find_pattern(m, p->even, &p->even_nz);
    multiply(m, m, m, p->z6, p->even, p->v);
    for (i = 0; i < count; i++) p->v[i] += b[6] * p->z6[i] + b[4] * p->z4[i] + b[2] * p->z2[i];
    for (i = 0; i < (size_t)m; i++) p->v[i * (size_t)m + i] += b[0];
    /* R_z = (V_z - U_z)^-1 (V_z + U_z) */
    for (i = 0; i < count; i++) {
        p->t1[i] = p->v[i] - p->u[i];
        p->r[i] = p->v[i] + p->u[i];
    }
    if (m > 0) {
        int status = solve_in_place(m, p->t1, m, p->r);
        if (status) return status;
    }
    find_pattern(m, p->r, &p->r_nz);
    return 0;
}

/* One model's Pade-13 approximant (top row) of the scaled m1 (n x (n + m)) into result. */
COSIM_HOT static int pade_top_row(int n, int m, const double *m1, const BlockPowers *p, double *result, double *work) {
    const double *b = PADE13;
    int w = n + m, i, j;
    size_t top = (size_t)n * (size_t)w;
    double *m2 = work, *m4 = m2 + top, *m6 = m4 + top, *mix = m6 + top, *inner = mix + top, *u = inner + top,
           *v = u + top, *den = v + top;
    top_product(n, m, m1, m1, p->z1, &p->z1_nz, m2);
    top_product(n, m, m2, m2, p->z2, &p->z2_nz, m4);
    top_product(n, m, m4, m2, p->z2, &p->z2_nz, m6);
    /* U = M [M^6 (b13 M^6 + b11 M^4 + b9 M^2) + b7 M^6 + b5 M^4 + b3 M^2 + b1 I] */
    combine(top, b[13], m6, b[11], m4, b[9], m2, mix);
    top_product(n, m, m6, mix, p->inner, &p->inner_nz, inner);
    for (i = 0; i < (int)top; i++) inner[i] += b[7] * m6[i] + b[5] * m4[i] + b[3] * m2[i];
    for (i = 0; i < n; i++) inner[i * w + i] += b[1];
    top_product(n, m, m1, inner, p->odd, &p->odd_nz, u);
    /* V = M^6 (b12 M^6 + b10 M^4 + b8 M^2) + b6 M^6 + b4 M^4 + b2 M^2 + b0 I */
    combine(top, b[12], m6, b[10], m4, b[8], m2, mix);
    top_product(n, m, m6, mix, p->even, &p->even_nz, v);
    for (i = 0; i < (int)top; i++) v[i] += b[6] * m6[i] + b[4] * m4[i] + b[2] * m2[i];
    for (i = 0; i < n; i++) v[i * w + i] += b[0];
    /* R = (V - U)^-1 (V + U), block by block: numerator's right block less (V - U)_y R_z, then the top rows */
    for (i = 0; i < (int)top; i++) {
        result[i] = v[i] + u[i];
        v[i] -= u[i];
    }
    product_rows(n, m, m, v + n, w, p->r, m, mix, m); /* (V - U)_y R_z, into mix (free again) */
    for (i = 0; i < n; i++)
        for (j = 0; j < m; j++) result[i * w + n + j] -= mix[i * m + j];
    for (i = 0; i < n; i++) memcpy(den + (size_t)i * n, v + (size_t)i * w, (size_t)n * sizeof(double));
    return solve_in_place(n, den, w, result);
}

COSIM_HOT int cosim_expm_top_row(int K, int n, int m, const double *top, size_t stride, const double *z,
                       const double *state_scale, double dt, double *result, double *result_z, double *work) {
    int w = n + m, k, i, j, squarings = 0, status = 0;
    size_t top_size = (size_t)n * (size_t)w, square = (size_t)m * (size_t)m;
    double norm = 0.0, shrink;
    double *m1 = work, *scratch = m1 + top_size; /* scratch: 8 top blocks + n x n */
    double *zmem = scratch + 8u * top_size + (size_t)n * (size_t)n;
    double *column_scale = zmem + 13u * square, *input_scale = column_scale + n;
    BlockPowers p;
    if (K < 1 || n < 1 || m < 0) return COSIM_BAD_SIZE;
    p.z1 = zmem; p.z2 = p.z1 + square; p.z4 = p.z2 + square; p.z6 = p.z4 + square; p.inner = p.z6 + square;
    p.odd = p.inner + square; p.u = p.odd + square; p.even = p.u + square; p.v = p.even + square;
    p.r = p.v + square; p.t1 = p.r + square; p.t2 = p.t1 + square; p.t3 = p.t2 + square;
    place_patterns(m, (int *)(void *)(column_scale + 2 * (n + m)), &p);
    /* C: powers of two bringing Y's balanced columns to 1-norms of at most one */
    for (j = 0; j < m; j++) {
        double largest = 0.0;
        for (k = 0; k < K; k++) {
            double sum = 0.0;
            for (i = 0; i < n; i++) sum += fabs(top[(size_t)k * stride + (size_t)i * w + n + j]) / state_scale[i];
            largest = running_max(largest, sum * dt);
        }
        input_scale[j] = largest > 0.0 ? exp2(-ceil(log2(largest))) : 1.0;
    }
    for (j = 0; j < n; j++) column_scale[j] = state_scale[j];
    for (j = 0; j < m; j++) column_scale[n + j] = input_scale[j];
    /* the stack's largest 1-norm after the similarity, or a bound of it in Y's columns */
    for (k = 0; k < K; k++) {
        for (j = 0; j < n; j++) {
            double sum = 0.0;
            for (i = 0; i < n; i++) sum += fabs(top[(size_t)k * stride + (size_t)i * w + j] * dt * column_scale[j] / state_scale[i]);
            norm = running_max(norm, sum);
        }
    }
    for (j = 0; j < m; j++) {
        double sum = 1.0;
        for (i = 0; i < m; i++) sum += fabs(z[i * m + j] * dt * input_scale[j] / input_scale[i]);
        norm = running_max(norm, sum);
    }
    if (!isfinite(norm)) return COSIM_SINGULAR;
    if (norm > COSIM_PADE13_THETA) squarings = (int)ceil(log2(norm / COSIM_PADE13_THETA));
    if (squarings < 0) squarings = 0;
    shrink = exp2(-(double)squarings);
    for (i = 0; i < m; i++)
        for (j = 0; j < m; j++) p.t2[i * m + j] = z[i * m + j] * (dt * input_scale[j] / input_scale[i]) * shrink;
    status = common_block(m, p.t2, &p);
    if (status) return status;
    for (k = 0; k < K && status == 0; k++) {
        const double *source = top + (size_t)k * stride;
        for (i = 0; i < n; i++)
            for (j = 0; j < w; j++) m1[i * w + j] = source[i * w + j] * (dt * column_scale[j] / state_scale[i]) * shrink;
        status = pade_top_row(n, m, m1, &p, result + (size_t)k * top_size, scratch);
    }
    if (status) return status;
    for (i = 0; i < squarings; i++) {
        for (k = 0; k < K; k++) {
            double *r = result + (size_t)k * top_size;
            top_product(n, m, r, r, p.r, &p.r_nz, m1);
            memcpy(r, m1, top_size * sizeof(double));
        }
        multiply(m, m, m, p.r, p.r, p.t3);
        memcpy(p.r, p.t3, square * sizeof(double));
        find_pattern(m, p.r, &p.r_nz);
    }
    for (k = 0; k < K; k++)
        for (i = 0; i < n; i++)
            for (j = 0; j < w; j++) result[(size_t)k * top_size + (size_t)i * w + j] *= state_scale[i] / column_scale[j];
    for (i = 0; i < m; i++)
        for (j = 0; j < m; j++) result_z[i * m + j] = p.r[i * m + j] * input_scale[i] / input_scale[j];
    return 0;
}

/* -- zero-order hold ---------------------------------------------------------------------------------------- */

/* Whether rows split.. of every model are zero before column split and the same as model 0's. */
static int has_fixed_rows(int K, int rows, int cols, const double *models, int split) {
    int k, i, j;
    for (k = 0; k < K; k++) {
        const double *model = models + (size_t)k * rows * cols;
        for (i = split; i < rows; i++) {
            for (j = 0; j < cols; j++) {
                double value = model[i * cols + j];
                if (j < split ? value != 0.0 : value != models[i * cols + j]) return 0;
            }
        }
    }
    return 1;
}

size_t cosim_zoh_work_size(int K, int n, int m) {
    size_t cols = (size_t)(n + m + 1);
    return (size_t)n * (size_t)n + cosim_balancing_work_size(n) + (size_t)n + 2u * cols * cols +
           (size_t)K * (size_t)n * cols + cosim_expm_work_size(n, (int)cols - 1);
}

COSIM_HOT int cosim_zoh(int K, int n, int m, const double *models, int split, double dt, double *state_scale, int *scaled,
              double *a_d, double *b_d, double *d, double *work) {
    int cols = n + m + 1, k, i, j, fixed, zm, status;
    size_t model_size = (size_t)n * (size_t)cols;
    double *envelope = work, *balance_work = envelope + (size_t)n * n, *start = balance_work + cosim_balancing_work_size(n);
    double *z = start + n, *result_z = z + (size_t)cols * cols, *result = result_z + (size_t)cols * cols;
    double *expm_work = result + (size_t)K * model_size;
    if (K < 1 || n < 1 || m < 0 || split < 1 || split > n) return COSIM_BAD_SIZE;
    if (!has_fixed_rows(K, n, cols, models, split)) split = n;
    fixed = n - split;
    zm = fixed + m + 1; /* split + zm = cols: the top rows of a model are its first split rows, whole */
    for (i = 0; i < split; i++)
        for (j = 0; j < split; j++) {
            double largest = 0.0;
            for (k = 0; k < K; k++) largest = running_max(largest, fabs(models[(size_t)k * model_size + (size_t)i * cols + j]));
            envelope[i * split + j] = largest * dt;
        }
    if (*scaled != split || cosim_balanced_norm(split, envelope, state_scale) > COSIM_PADE13_THETA) {
        /* anew from the previous balancing (a few power iterations), or from ones the first time */
        for (i = 0; i < split; i++) start[i] = *scaled == split ? 1.0 / state_scale[i] : 1.0;
        cosim_balancing(split, envelope, start, 1e-3, 0.1, *scaled == split ? 200 : 10000, state_scale, balance_work);
        *scaled = split;
    }
    memset(z, 0, (size_t)zm * zm * sizeof(double));
    for (i = 0; i < fixed; i++)
        for (j = 0; j < zm; j++) z[i * zm + j] = models[(size_t)(split + i) * cols + split + j];
    status = cosim_expm_top_row(K, split, zm, models, model_size, z, state_scale, dt, result, result_z, expm_work);
    if (status) return status;
    for (k = 0; k < K; k++) {
        const double *r = result + (size_t)k * split * cols;
        double *ak = a_d + (size_t)k * n * n, *bk = b_d + (size_t)k * n * m, *dk = d + (size_t)k * n;
        for (i = split; i < n; i++) memset(ak + (size_t)i * n, 0, (size_t)split * sizeof(double)); /* the rest is set */
        for (i = 0; i < split; i++) {
            memcpy(ak + (size_t)i * n, r + (size_t)i * cols, (size_t)n * sizeof(double));
            memcpy(bk + (size_t)i * m, r + (size_t)i * cols + n, (size_t)m * sizeof(double));
            dk[i] = r[(size_t)i * cols + n + m];
        }
        for (i = 0; i < fixed; i++) {
            memcpy(ak + (size_t)(split + i) * n + split, result_z + (size_t)i * zm, (size_t)fixed * sizeof(double));
            memcpy(bk + (size_t)(split + i) * m, result_z + (size_t)i * zm + fixed, (size_t)m * sizeof(double));
            dk[split + i] = result_z[(size_t)i * zm + fixed + m];
        }
    }
    return 0;
}

/* -- the tensions from the taut tethers, and condensing ----------------------------------------------------- */

size_t cosim_eliminate_work_size(int nx, int nt, int na) {
    return (size_t)nt * (size_t)nt + (size_t)nt * (size_t)(nx + na + 1) + (size_t)nx;
}

COSIM_HOT int cosim_eliminate_tensions(int N, int nx, int nt, int na, const double *a_d, const double *b_d, const double *d,
                             const double *taut_rows, const double *taut_rhs, const double *compliance,
                             const unsigned char *slack, double *f, double *j, double *t, double *a, double *b,
                             double *dd, double *work) {
    int k, r, c, q, nb = nt + na, width = nx + na + 1;
    double *matrix = work, *rhs = matrix + (size_t)nt * nt, *negated = rhs + (size_t)nt * width; /* nt <= nx */
    if (N < 1 || nx < 1 || nt < 1 || na < 0 || nt > nx) return COSIM_BAD_SIZE;
    for (k = 0; k < N; k++) {
        const double *ak = a_d + (size_t)k * nx * nx, *bk = b_d + (size_t)k * nx * nb, *dk = d + (size_t)k * nx;
        const double *ck = taut_rows + (size_t)k * nt * nx, *hk = taut_rhs + (size_t)k * nt;
        double *fk = f + (size_t)k * nt * nx, *jk = j + (size_t)k * nt * na, *tk = t + (size_t)k * nt;
        double *atk = a + (size_t)k * nx * nx, *btk = b + (size_t)k * nx * na, *dtk = dd + (size_t)k * nx;
        int status;
        /* (C B_T - E) T = h - C (A x + B_a a + d): the matrix, and the right-hand side [C A, C B_a, h - C d];
         * each entry a sum over q in order (product_rows passes over C's zeros, whose terms, of finite entries,
         * would leave every sum's bits as they are: a sum from +0 is never -0) */
        product_rows(nt, nx, nt, ck, nx, bk, nb, matrix, nt);               /* C B_T */
        product_rows(nt, nx, nx, ck, nx, ak, nx, rhs, width);               /* C A */
        product_rows(nt, nx, na, ck, nx, bk + nt, nb, rhs + nx, width);     /* C B_a */
        for (r = 0; r < nt; r++) {
            double *matrix_r = matrix + (size_t)r * nt, *rhs_r = rhs + (size_t)r * width, sum = 0.0;
            for (q = 0; q < nx; q++) sum += ck[r * nx + q] * dk[q];
            if (compliance) matrix_r[r] -= compliance[r];
            rhs_r[nx + na] = hk[r] - sum;
            if (slack && slack[(size_t)k * nt + r]) { /* T_k,r = 0: its row replaced */
                for (c = 0; c < nt; c++) matrix_r[c] = c == r ? 1.0 : 0.0;
                for (c = 0; c < width; c++) rhs_r[c] = 0.0;
            }
        }
        status = solve_in_place(nt, matrix, width, rhs);
        if (status) return status;
        for (r = 0; r < nt; r++) {
            for (c = 0; c < nx; c++) fk[r * nx + c] = -rhs[r * width + c];
            for (c = 0; c < na; c++) jk[r * na + c] = -rhs[r * width + nx + c];
            tk[r] = rhs[r * width + nx + na];
        }
        /* A~ = A + B_T F, B~ = B_a + B_T J, d~ = d + B_T t */
        for (r = 0; r < nx; r++) { /* x + b f as x - (-b) f, to the bit: subtract_rows, every term, in order */
            double *at_r = atk + (size_t)r * nx, *bt_r = btk + (size_t)r * na, sum = dk[r];
            memcpy(at_r, ak + (size_t)r * nx, (size_t)nx * sizeof(double));
            memcpy(bt_r, bk + (size_t)r * nb + nt, (size_t)na * sizeof(double));
            for (q = 0; q < nt; q++) {
                negated[q] = -bk[r * nb + q];
                sum += bk[r * nb + q] * tk[q];
            }
            subtract_rows(nt, negated, fk, nx, at_r, nx, 0);
            subtract_rows(nt, negated, jk, na, bt_r, na, 0);
            dtk[r] = sum;
        }
    }
    return 0;
}

COSIM_HOT void cosim_condense(int N, int nx, int nu, const double *a, const double *b, const double *d, const double *x0,
                    double *g, double *c) {
    int k, r, col, q, width = N * nu;
    memset(g, 0, (size_t)nx * width * sizeof(double)); /* G_0 = 0: x_0 is given */
    if (c != x0) memcpy(c, x0, (size_t)nx * sizeof(double)); /* x0 may be c_0 already (cosim_qp_predict) */
    for (k = 0; k < N; k++) {
        const double *ak = a + (size_t)k * nx * nx, *bk = b + (size_t)k * nx * nu, *dk = d + (size_t)k * nx;
        const double *gk = g + (size_t)k * nx * width, *ck = c + (size_t)k * nx;
        double *gn = g + (size_t)(k + 1) * nx * width, *cn = c + (size_t)(k + 1) * nx;
        int used = k * nu; /* x_{k+1} depends on u_0..u_k only */
        for (r = 0; r < nx; r++) {
            double sum = dk[r];
            for (q = 0; q < nx; q++) sum += ak[r * nx + q] * ck[q];
            cn[r] = sum;
            for (col = 0; col < nu; col++) gn[r * width + used + col] = bk[r * nu + col];
            memset(gn + (size_t)r * width + used + nu, 0, (size_t)(width - used - nu) * sizeof(double)); /* u_{k+1}.. */
        }
        product_rows(nx, nx, used, ak, nx, gk, width, gn, width); /* A_k G_k, in the columns of u_0..u_{k-1} */
    }
}

COSIM_HOT void cosim_dot_rows(int count, const double *rows, size_t stride, const double *v, int length,
                              const double *start, double *out) {
    int r = 0, c;
    for (; r + 4 <= count; r += 4) { /* four independent chains: the additions' latency overlaps */
        const double *r0 = rows + (size_t)r * stride, *r1 = r0 + stride, *r2 = r1 + stride, *r3 = r2 + stride;
        double s0 = start[r], s1 = start[r + 1], s2 = start[r + 2], s3 = start[r + 3];
        for (c = 0; c < length; c++) {
            s0 += r0[c] * v[c];
            s1 += r1[c] * v[c];
            s2 += r2[c] * v[c];
            s3 += r3[c] * v[c];
        }
        out[r] = s0; out[r + 1] = s1; out[r + 2] = s2; out[r + 3] = s3;
    }
    for (; r < count; r++) {
        const double *row = rows + (size_t)r * stride;
        double sum = start[r];
        for (c = 0; c < length; c++) sum += row[c] * v[c];
        out[r] = sum;
    }
}

/* -- the QP in the free accelerations ------------------------------------------------------------------------ */

COSIM_HOT void cosim_qp_predict(int N, int nx, int nt, const double *f, const double *j, const double *t, const double *a,
                      const double *b, const double *dd, const double *x0, const double *committed, double *gamma,
                      double *offset, double *tension_rows, double *tension_offset) {
    int na = 2 * nt, nf = (N - 1) * na, k, r, c, q;
    double *x1 = offset; /* c_0 = x_1 = A~_0 x0 + B~_0 a_0 + d~_0, in place: condensing starts from it */
    for (r = 0; r < nx; r++) {
        double sum = dd[r];
        for (q = 0; q < nx; q++) sum += a[r * nx + q] * x0[q];
        for (q = 0; q < na; q++) sum += b[r * na + q] * committed[q];
        x1[r] = sum;
    }
    cosim_condense(N - 1, nx, na, a + (size_t)nx * nx, b + (size_t)nx * na, dd + nx, x1, gamma, offset);
    memset(tension_rows, 0, (size_t)N * nt * (nf > 0 ? nf : 1) * sizeof(double));
    for (r = 0; r < nt; r++) { /* T_0: x_0 and a_0 fixed */
        double sum = t[r];
        for (q = 0; q < nx; q++) sum += f[r * nx + q] * x0[q];
        for (q = 0; q < na; q++) sum += j[r * na + q] * committed[q];
        tension_offset[r] = sum;
    }
    for (k = 1; k < N; k++) { /* T_k = F_k x_k + J_k a_k + t_k, x_k = row k - 1 of the prediction */
        const double *fk = f + (size_t)k * nt * nx, *jk = j + (size_t)k * nt * na, *gk = gamma + (size_t)(k - 1) * nx * nf;
        const double *ck = offset + (size_t)(k - 1) * nx;
        double *pk = tension_rows + (size_t)k * nt * nf;
        for (r = 0; r < nt; r++) {
            double sum = t[k * nt + r];
            for (q = 0; q < nx; q++) {
                double frq = fk[r * nx + q];
                sum += frq * ck[q];
                if (frq == 0.0) continue;
                for (c = 0; c < (k - 1) * na; c++) pk[r * nf + c] += frq * gk[q * nf + c];
            }
            tension_offset[k * nt + r] = sum;
            for (c = 0; c < na; c++) pk[r * nf + (k - 1) * na + c] += jk[r * na + c];
        }
    }
}

size_t cosim_qp_objective_work_size(int N, int nx, int nt, int ny, int ns) {
    (void)nx; (void)ny; (void)ns;
    return (size_t)(N > 1 ? (N - 1) * 2 * nt : 1);
}

/* H += 2 row' row and f -= 2 row' rhs over the row's first ``length`` entries (the rest are zero). */
COSIM_HOT static void add_row(int nf, int length, const double *row, double rhs, double *hessian, double *gradient) {
    int i, c;
    for (i = 0; i < length; i++) {
        double ri = row[i];
        if (ri == 0.0) continue;
        gradient[i] -= 2.0 * ri * rhs;
        for (c = 0; c <= i; c++) hessian[i * nf + c] += 2.0 * ri * row[c];
    }
}

COSIM_HOT double cosim_qp_objective(int N, int nx, int nt, int ny, int ns, const double *gamma, const double *offset,
                          const double *tension_rows, const double *tension_offset, const double *y,
                          const double *yx, const double *x_nom, const double *refs, const double *output_weights,
                          const double *tension_weights, const double *state_rows, const double *state_targets,
                          const double *accel_hessian, const double *accel_gradient_map, const double *committed,
                          const double *t_prev, double damping, const double *w_nom, double *hessian,
                          double *gradient, double *work) {
    int na = 2 * nt, nf = (N - 1) * na, k, i, c, q;
    double *row = work, scale = 0.0;
    if (nf <= 0) return 1.0;
    memset(hessian, 0, (size_t)nf * nf * sizeof(double));
    memset(gradient, 0, (size_t)nf * sizeof(double));
    for (k = 0; k < N; k++) {
        const double *gk = gamma + (size_t)k * nx * nf, *ck = offset + (size_t)k * nx, *xk = x_nom + (size_t)k * nx;
        const double *pk = tension_rows + (size_t)k * nt * nf, *tk = tension_offset + (size_t)k * nt;
        int length = k * na; /* x_{k+1} and T_k depend on a_1..a_k only */
        for (i = 0; i < ny; i++) { /* W_y (r - y^nom - Y (G w + c - x^nom)) */
            const double *yrow = yx + ((size_t)k * ny + i) * nx;
            double rhs = refs[k * ny + i] - y[k * ny + i], weight = output_weights[i];
            memset(row, 0, (size_t)length * sizeof(double));
            for (q = 0; q < nx; q++) {
                rhs += yrow[q] * (xk[q] - ck[q]);
                if (yrow[q] == 0.0) continue;
                for (c = 0; c < length; c++) row[c] += yrow[q] * gk[q * nf + c];
            }
            for (c = 0; c < length; c++) row[c] *= weight;
            add_row(nf, length, row, weight * rhs, hessian, gradient);
        }
        for (i = 0; i < nt; i++) { /* W_T (T_k - T_{k-1}), T_{-1} the previous sample's tensions */
            double previous = k == 0 ? t_prev[i] : tension_offset[(k - 1) * nt + i], weight = tension_weights[i];
            for (c = 0; c < length; c++)
                row[c] = weight * (pk[i * nf + c] - (k == 0 ? 0.0 : tension_rows[((size_t)(k - 1) * nt + i) * nf + c]));
            add_row(nf, length, row, -weight * (tk[i] - previous), hessian, gradient);
        }
        for (i = 0; i < ns; i++) { /* the weighted state rows S x_{k+1} - s */
            const double *srow = state_rows + (size_t)i * nx;
            double rhs = state_targets[i];
            memset(row, 0, (size_t)length * sizeof(double));
            for (q = 0; q < nx; q++) {
                rhs -= srow[q] * ck[q];
                if (srow[q] == 0.0) continue;
                for (c = 0; c < length; c++) row[c] += srow[q] * gk[q * nf + c];
            }
            add_row(nf, length, row, rhs, hessian, gradient);
        }
    }
    for (i = 0; i < nf; i++) {
        for (c = 0; c < i; c++) hessian[c * nf + i] = hessian[i * nf + c];
    }
    for (i = 0; i < nf; i++) {
        double sum = 0.0;
        for (c = 0; c < nf; c++) hessian[i * nf + c] += 2.0 * accel_hessian[i * nf + c];
        for (c = 0; c < na; c++) sum += accel_gradient_map[i * na + c] * committed[c];
        gradient[i] -= 2.0 * sum;
    }
    for (i = 0; i < nf * nf; i++) scale = running_max(scale, fabs(hessian[i]));
    if (!(scale > 0.0)) scale = 1.0;
    if (damping > 0.0) { /* mu |w - w_nom|^2 (Levenberg-Marquardt), zero at a fixed point */
        double mu = damping * scale;
        for (i = 0; i < nf; i++) {
            hessian[i * nf + i] += 2.0 * mu;
            gradient[i] -= 2.0 * mu * w_nom[i];
        }
    }
    for (i = 0; i < nf; i++) {
        for (c = 0; c <= i; c++) {
            double value = 0.5 * (hessian[i * nf + c] + hessian[c * nf + i]) / scale;
            hessian[i * nf + c] = hessian[c * nf + i] = value;
        }
        hessian[i * nf + i] += 1e-9;
        gradient[i] /= scale;
    }
    return scale;
}

/* -- the QP's general rows ------------------------------------------------------------------------------------ */

typedef struct {
    int nf, count;
    double *rows, *lower, *upper;
    unsigned char *near, *soft;
} RowSink;

/* Append the row ``coefficients`` (nf; possibly written in place already) of value coefficients w + value,
 * bounded by low, high. */
static void emit_row(RowSink *sink, const double *coefficients, double value, double low, double high, int near, int soft) {
    double *target = sink->rows + (size_t)sink->count * sink->nf;
    if (target != coefficients) memcpy(target, coefficients, (size_t)sink->nf * sizeof(double));
    sink->lower[sink->count] = low - value;
    sink->upper[sink->count] = high - value;
    sink->near[sink->count] = (unsigned char)(near != 0);
    sink->soft[sink->count] = (unsigned char)(soft != 0);
    sink->count++;
}

/* The linear combination C x_k = C (G_k w + c_k): its row sum_q C[q] G_k[q, :] into ``out`` (nf); returns
 * sum_q C[q] c_k[q]. */
static double combine_states(int nx, int nf, const double *coefficients, const double *gk, const double *ck, double *out) {
    double value = 0.0;
    int q, c;
    memset(out, 0, (size_t)nf * sizeof(double));
    for (q = 0; q < nx; q++) {
        double weight = coefficients[q];
        if (weight == 0.0) continue;
        value += weight * ck[q];
        for (c = 0; c < nf; c++) out[c] += weight * gk[(size_t)q * nf + c];
    }
    return value;
}

COSIM_HOT int cosim_qp_rows(int N, int nx, int nt, int ny, const double *gamma, const double *offset,
                  const double *tension_rows, const double *tension_offset, const double *y, const double *yx,
                  const double *k, const double *kx, const double *u_nom, const double *x_nom,
                  const unsigned char *slack, const int *speed_index, const int *position_index,
                  const CosimRowLimits *limits, double *rows, double *lower, double *upper, unsigned char *near,
                  unsigned char *soft) {
    int nu = 3 * nt, nf = (N - 1) * 2 * nt, stage, i, q, axis;
    RowSink sink;
    sink.nf = nf; sink.count = 0; sink.rows = rows; sink.lower = lower; sink.upper = upper; sink.near = near;
    sink.soft = soft;
    for (stage = 1; stage < N; stage++) { /* T_1..T_{N-1} >= T_min (a slack tether: no bound) */
        for (i = 0; i < nt; i++) {
            double low = slack && slack[i] ? -INFINITY : limits->min_tension;
            emit_row(&sink, tension_rows + ((size_t)stage * nt + i) * nf, tension_offset[stage * nt + i], low, INFINITY,
                     u_nom[stage * nu + i] < 1.5 * limits->min_tension, 0);
        }
    }
    for (axis = 0; axis < 2; axis++) { /* the robots' speeds, then positions, at x_2..x_N */
        const int *index = axis == 0 ? speed_index : position_index;
        double bound = axis == 0 ? limits->max_speed : limits->max_ugv_position;
        for (stage = 1; stage < N; stage++) {
            for (i = 0; i < 2 * nt; i++) {
                int s = index[i];
                emit_row(&sink, gamma + ((size_t)stage * nx + s) * nf, offset[stage * nx + s], -bound, bound,
                         fabs(x_nom[stage * nx + s]) > 0.5 * bound, 0);
            }
        }
    }
    for (stage = 1; stage < N; stage++) { /* r_P ~ y^nom + C_y (x - x^nom) at x_2..x_N (soft) */
        for (i = 0; i < 3; i++) {
            const double *cy = yx + ((size_t)stage * ny + i) * nx;
            double nominal = y[stage * ny + i], low = limits->payload_low[i], high = limits->payload_high[i], value;
            value = combine_states(nx, nf, cy, gamma + (size_t)stage * nx * nf, offset + (size_t)stage * nx,
                                   rows + (size_t)sink.count * nf);
            for (q = 0; q < nx; q++) value -= cy[q] * x_nom[stage * nx + q];
            emit_row(&sink, rows + (size_t)sink.count * nf, nominal + value, low, high,
                     fmin(nominal - low, high - nominal) < 0.25 * (high - low), 1);
        }
    }
    for (stage = 1; stage < N && slack; stage++) { /* a slack tether stays slack: K_i(x) <= (L - margin)^2 (soft) */
        for (i = 0; i < nt; i++) {
            const double *kxi = kx + ((size_t)stage * nt + i) * nx;
            double value;
            if (!slack[i]) continue;
            value = combine_states(nx, nf, kxi, gamma + (size_t)stage * nx * nf, offset + (size_t)stage * nx,
                                   rows + (size_t)sink.count * nf);
            for (q = 0; q < nx; q++) value -= kxi[q] * x_nom[stage * nx + q];
            emit_row(&sink, rows + (size_t)sink.count * nf, k[stage * nt + i] + value, -INFINITY, limits->slack_limit_sq, 1, 1);
        }
    }
    return sink.count;
}
