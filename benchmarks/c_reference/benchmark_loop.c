/* The engine's HDD benchmark loop (hdd_tools.engine.loop.run_benchmark_loop with the benchmark's baseline
 * controller) as a plain C loop: the yardstick of benchmarks/bench_sweep.py --plant benchmark.
 *
 * Per sample, as the engine: y = (C x + d_out[k]) * pitch; error = (qd - y) / pitch; u = Cb xb + Db error,
 * xb <- Ab xb + Bb error; x <- A x + B (u + force[k]). Every sum is the engine's, left to right, state terms then
 * input terms, started from +0.0, IEEE doubles without contraction. The terms of structural zeros (entries zero
 * in every run of the batch) are left out: an accumulator started from +0.0 is never -0.0, so adding a product
 * 0 * x = +-0 of a finite x leaves it unchanged, and the bits are the engine's for finite states. Runs in blocks,
 * structure-of-arrays, every loop over a block's runs vectorisable; y and the first command recorded per sample
 * into rec (2, N, n).
 */
#include <math.h>
#include <stdlib.h>

#define BLOCK 64
#define MAX_NX 64
#define MAX_M 4

/* Sparse rows of a dense (rows, cols) matrix shared by every run: the nonzero entries in row order. */
typedef struct {
    int n;
    int row[MAX_NX * MAX_NX], col[MAX_NX * MAX_NX];
    double value[MAX_NX * MAX_NX];
} Shared;

static void sparse_of(const double *a, int rows, int cols, Shared *s) {
    s->n = 0;
    for (int r = 0; r < rows; r++)
        for (int c = 0; c < cols; c++)
            if (a[r * cols + c] != 0.0) {
                s->row[s->n] = r;
                s->col[s->n] = c;
                s->value[s->n++] = a[r * cols + c];
            }
}

/* Runs [lo, hi) of N for samples [0, n).
 * Plant: per-run values of the nonzero entries of A (nx, nx), B (nx, m) and the position row of C (1, nx), each
 * (count, N) with its (row, col) lists in row order. Baseline: Ab (nb, nb), Bb (nb, 1), Cb (m, nb), Db (m, 1),
 * shared. output (D, n, 2): the output disturbance [track] in column 0; force (D, n, m); source (N): each run's
 * row of them (runs share a set, as the engine's batch). */
int benchmark_loop(long N, long n, long lo, long hi, int nx, int m, int nb,
                   int na, const int *a_row, const int *a_col, const double *a_val,
                   int nbv, const int *b_row, const int *b_col, const double *b_val,
                   int nc, const int *c_col, const double *c_val,
                   const double *Ab, const double *Bb, const double *Cb, const double *Db,
                   double te, double step_time, double target, double pitch,
                   const double *output, const double *force, const long *source, double *rec) {
    if (nx > MAX_NX || nb > MAX_NX || m > MAX_M) return -1;
    Shared *sa = malloc(sizeof(Shared)), *sc = malloc(sizeof(Shared));
    sparse_of(Ab, nb, nb, sa);
    sparse_of(Cb, m, nb, sc);
    double x[MAX_NX][BLOCK], xn[MAX_NX][BLOCK], xb[MAX_NX][BLOCK], xbn[MAX_NX][BLOCK];
    double u[MAX_M][BLOCK], err[BLOCK], y[BLOCK];
    for (long b0 = lo; b0 < hi; b0 += BLOCK) {
        long w = hi - b0 < BLOCK ? hi - b0 : BLOCK;
        for (int s = 0; s < nx; s++)
            for (long i = 0; i < w; i++) x[s][i] = 0.0;
        for (int s = 0; s < nb; s++)
            for (long i = 0; i < w; i++) xb[s][i] = 0.0;
        for (long k = 0; k < n; k++) {
            double qd = (double)k * te >= step_time ? target : 0.0;
            /* measure */
            for (long i = 0; i < w; i++) y[i] = 0.0;
            for (int e = 0; e < nc; e++)
                for (long i = 0; i < w; i++) y[i] += c_val[e * N + b0 + i] * x[c_col[e]][i];
            for (long i = 0; i < w; i++) {
                long g = b0 + i;
                double pes = y[i] + output[(source[g] * n + k) * 2];
                y[i] = pes * pitch;
                rec[g * n + k] = y[i];
                err[i] = (qd - y[i]) / pitch;
            }
            /* the baseline: u = Cb xb + Db error, xb <- Ab xb + Bb error */
            for (int r = 0; r < m; r++)
                for (long i = 0; i < w; i++) u[r][i] = 0.0;
            for (int e = 0; e < sc->n; e++) {
                double c = sc->value[e];
                int r = sc->row[e], col = sc->col[e];
                for (long i = 0; i < w; i++) u[r][i] += c * xb[col][i];
            }
            for (int r = 0; r < m; r++)
                for (long i = 0; i < w; i++) u[r][i] += Db[r] * err[i];
            for (int r = 0; r < nb; r++)
                for (long i = 0; i < w; i++) xbn[r][i] = 0.0;
            for (int e = 0; e < sa->n; e++) {
                double c = sa->value[e];
                int r = sa->row[e], col = sa->col[e];
                for (long i = 0; i < w; i++) xbn[r][i] += c * xb[col][i];
            }
            for (int r = 0; r < nb; r++)
                for (long i = 0; i < w; i++) xb[r][i] = xbn[r][i] + Bb[r] * err[i];
            /* advance: x <- A x + B (u + force[k]) */
            for (int r = 0; r < m; r++)
                for (long i = 0; i < w; i++) {
                    long g = b0 + i;
                    if (r == 0) rec[(N + g) * n + k] = u[0][i];
                    u[r][i] = u[r][i] + force[(source[g] * n + k) * m + r];
                }
            for (int r = 0; r < nx; r++)
                for (long i = 0; i < w; i++) xn[r][i] = 0.0;
            for (int e = 0; e < na; e++) {
                const double *a = a_val + e * N + b0;
                double *dst = xn[a_row[e]], *src = x[a_col[e]];
                for (long i = 0; i < w; i++) dst[i] += a[i] * src[i];
            }
            for (int e = 0; e < nbv; e++) {
                const double *bv = b_val + e * N + b0;
                double *dst = xn[b_row[e]], *src = u[b_col[e]];
                for (long i = 0; i < w; i++) dst[i] += bv[i] * src[i];
            }
            for (int r = 0; r < nx; r++)
                for (long i = 0; i < w; i++) x[r][i] = xn[r][i];
        }
    }
    free(sa);
    free(sc);
    return 0;
}
