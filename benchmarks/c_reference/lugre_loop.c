/* The engine's LuGre batch loop (PD or RISE-NN, step reference) as a plain C loop: the yardstick of
 * benchmarks/bench_batch.py.
 *
 * The same arithmetic as hdd_tools.engine.loop.run_loop, operation for operation (IEEE doubles, no contraction
 * into fused multiply-adds, the same polynomial exp, the same order of every sum), so with
 * -ffp-contract=off it gives the engine's bits (tests/unit/test_c_reference.py checks that). Written for speed:
 * runs in blocks whose state is structure-of-arrays, every loop over a block's runs vectorisable, the four RK4
 * stages of a sub-step fused into one loop, five fields recorded per sample (y, u, q, q', z) into rec (5, N, n).
 * What it leaves out, as a hand-written loop of one case would: input disturbances (kind none only), other
 * references than a step, anti-windup other than none, divergence checks and the bumpless switch.
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

#define BLOCK 64

/* Rows of the parameter array par (NPAR, N), one column per run. */
enum {
    P_TE, P_SUBSTEPS, P_S0, P_S1, P_S2, P_FC, P_FS_FC, P_INV_VS, P_INV_M, P_U_MAX, P_WOUT_AMP, P_WOUT_T, P_WOUT_W,
    C_TE, C_U_MAX, C_TARGET, C_STEP_TIME, C_POLE, C_KP, C_KD, C_DECAY, C_ALPHA1, C_GAIN, C_ALPHA2, C_BETA1,
    C_NN_ENABLED, C_NN_K, C_NN_KAPPA, C_SQ, C_SV, C_SA, C_INV_TWO_W2, NPAR
};
enum { R_Y, R_U, R_Q, R_V, R_Z, NREC };

static const double INV_LN2 = 1.4426950408889634;
static const double LN2_HI = 6.93147180369123816490e-01;
static const double LN2_LO = 1.90821492927058770002e-10;
static const double ROUND = 6755399441055744.0;
static const double X_MIN = -708.3964185322641;
static const double X_MAX = 709.0895657128241;
#define C2 (1.0 / 2.0)
#define C3 (1.0 / 6.0)
#define C4 (1.0 / 24.0)
#define C5 (1.0 / 120.0)
#define C6 (1.0 / 720.0)
#define C7 (1.0 / 5040.0)
#define C8 (1.0 / 40320.0)
#define C9 (1.0 / 362880.0)
#define C10 (1.0 / 3628800.0)
#define C11 (1.0 / 39916800.0)
#define C12 (1.0 / 479001600.0)
#define C13 (1.0 / 6227020800.0)

/* hdd_common.polynomial_exp for finite x (the loop's arguments are finite): 2^k from the exponent bits. */
static inline double poly_exp(double x) {
    double xc = x < X_MIN ? X_MIN : x;
    xc = xc > X_MAX ? X_MAX : xc;
    double kf = (xc * INV_LN2 + ROUND) - ROUND;
    double r = (xc - kf * LN2_HI) - kf * LN2_LO;
    double r2 = r * r, r4 = r2 * r2;
    double s0 = (C2 + r * C3) + r2 * (C4 + r * C5);
    double s1 = (C6 + r * C7) + r2 * (C8 + r * C9);
    double s2 = (C10 + r * C11) + r2 * (C12 + r * C13);
    double p = 1.0 + (r + r2 * (s0 + r4 * (s1 + r4 * s2)));
    /* 2^k: kf + 1023 + 2^52 holds kf + 1023 in its low mantissa bits, which the shift moves into the exponent
     * (the bits of ((int64) kf + 1023) << 52, without a conversion AVX2 has no vector instruction for). */
    double biased = kf + 1023.0 + 4503599627370496.0;
    uint64_t bits;
    memcpy(&bits, &biased, sizeof bits);
    bits <<= 52;
    double scale;
    memcpy(&scale, &bits, sizeof scale);
    double y = p * scale;
    return x < X_MIN ? 0.0 : y;
}

static inline double sat(double u, double limit) { return u > limit ? limit : (u < -limit ? -limit : u); }

/* (z', F) of hdd_plant_pkg.lugre.lugre_rates. */
#define LUGRE(v, z, zd, f)                                                                                   \
    do {                                                                                                     \
        double r_ = (v) * p[P_INV_VS * N + g];                                                              \
        zd = (v) - p[P_S0 * N + g] * fabs(v) * (z) / (p[P_FC * N + g] + p[P_FS_FC * N + g] * poly_exp(-r_ * r_)); \
        f = p[P_S0 * N + g] * (z) + p[P_S1 * N + g] * zd + p[P_S2 * N + g] * (v);                          \
    } while (0)

/* Run g's step reference and filtered velocity estimate at sample k (reference.reference_at,
 * derivative.filtered_difference): the tracking error e1 and its rate; updates the run's filter state. */
#define STEP_ERRORS(e1, e1_dot)                                                                              \
    do {                                                                                                     \
        double te_ = p[C_TE * N + g];                                                                       \
        double qd_ = kf * te_ >= p[C_STEP_TIME * N + g] ? p[C_TARGET * N + g] : 0.0;                        \
        double vv_ = vel[i];                                                                                 \
        if (k > 0) vv_ = p[C_POLE * N + g] * vv_ + (1.0 - p[C_POLE * N + g]) * ((y[i] - prev[i]) / te_);    \
        vel[i] = vv_;                                                                                        \
        prev[i] = y[i];                                                                                      \
        e1 = qd_ - y[i];                                                                                     \
        e1_dot = 0.0 - vv_;                                                                                  \
    } while (0)

/* Runs [lo, hi) of N for n samples. law 0: PD, 1: RISE-NN with L weights and centres (N, 3 (L - 1)). noise
 * (N, n); rec (5, N, n). Returns 0, or -1 for a block of runs whose sub-step counts differ. */
int lugre_loop(int law, long N, long n, long lo, long hi, long L, const double *p, const double *centres,
               const double *noise, double *rec) {
    double q[BLOCK], v[BLOCK], z[BLOCK], y[BLOCK], u[BLOCK];
    double vel[BLOCK], prev[BLOCK], offset[BLOCK], integral[BLOCK], e2_0[BLOCK], f_hat[BLOCK];
    double ws[BLOCK], e2s[BLOCK];
    double W[64][BLOCK], S[64][BLOCK];
    double cache[4][BLOCK];
    if (L > 64) return -2;
    for (long b0 = lo; b0 < hi; b0 += BLOCK) {
        long m = hi - b0 < BLOCK ? hi - b0 : BLOCK;
        int substeps = (int)p[P_SUBSTEPS * N + b0];
        for (long i = 0; i < m; i++)
            if ((int)p[P_SUBSTEPS * N + b0 + i] != substeps) return -1;
        for (long i = 0; i < m; i++) {
            q[i] = v[i] = z[i] = 0.0;
            vel[i] = prev[i] = offset[i] = integral[i] = e2_0[i] = f_hat[i] = 0.0;
            cache[0][i] = 0.0;
            for (long j = 0; j < L; j++) W[j][i] = S[j][i] = 0.0;
        }
        for (long k = 0; k < n; k++) {
            double kf = (double)k;
            /* measure */
            for (long i = 0; i < m; i++) {
                long g = b0 + i;
                double t = kf * p[P_TE * N + g];
                double amp = p[P_WOUT_AMP * N + g], t0 = p[P_WOUT_T * N + g];
                double w_out = (amp != 0.0 && t0 <= t && t < t0 + p[P_WOUT_W * N + g]) ? amp : 0.0;
                y[i] = q[i] + w_out + noise[g * n + k];
                rec[(R_Y * N + g) * n + k] = y[i];
                rec[(R_Q * N + g) * n + k] = q[i];
                rec[(R_V * N + g) * n + k] = v[i];
                rec[(R_Z * N + g) * n + k] = z[i];
            }
            /* control */
            if (law == 0) {
                for (long i = 0; i < m; i++) {
                    long g = b0 + i;
                    double e1, e1_dot;
                    STEP_ERRORS(e1, e1_dot);
                    double mu = p[C_KP * N + g] * e1 + p[C_KD * N + g] * e1_dot;
                    mu += offset[i];
                    offset[i] = offset[i] * p[C_DECAY * N + g];
                    u[i] = sat(mu, p[C_U_MAX * N + g]);
                }
            } else {
                for (long i = 0; i < m; i++) { /* the features sigma when x = (qd, qd', qd'') / scales moves */
                    long g = b0 + i;
                    double qd = kf * p[C_TE * N + g] >= p[C_STEP_TIME * N + g] ? p[C_TARGET * N + g] : 0.0;
                    double x0 = qd / p[C_SQ * N + g], x1 = 0.0 / p[C_SV * N + g], x2 = 0.0 / p[C_SA * N + g];
                    if (!(cache[0][i] != 0.0 && x0 == cache[1][i] && x1 == cache[2][i] && x2 == cache[3][i])) {
                        const double *c = centres + g * 3 * (L - 1);
                        double inv = p[C_INV_TWO_W2 * N + g];
                        S[0][i] = 1.0;
                        for (long j = 0; j < L - 1; j++) {
                            double d0 = c[3 * j] - x0, d1 = c[3 * j + 1] - x1, d2 = c[3 * j + 2] - x2;
                            S[j + 1][i] = poly_exp(-(d0 * d0 + d1 * d1 + d2 * d2) * inv);
                        }
                        cache[0][i] = 1.0;
                        cache[1][i] = x0;
                        cache[2][i] = x1;
                        cache[3][i] = x2;
                    }
                }
                for (long i = 0; i < m; i++) {
                    long g = b0 + i;
                    double e1, e1_dot;
                    STEP_ERRORS(e1, e1_dot);
                    double e2 = e1_dot + p[C_ALPHA1 * N + g] * e1;
                    if (k == 0) e2_0[i] = e2;
                    e2s[i] = e2;
                    ws[i] = 0.0;
                    u[i] = p[C_GAIN * N + g] * (e2 - e2_0[i]) + integral[i]; /* mu */
                }
                for (long j = 0; j < L; j++) { /* W_k . sigma and W_{k+1}, each run's sum left to right */
                    for (long i = 0; i < m; i++) {
                        long g = b0 + i;
                        double c = p[C_TE * N + g] * p[C_NN_K * N + g];
                        double wi = W[j][i], sg = S[j][i];
                        ws[i] += wi * sg;
                        W[j][i] = wi + c * (sg * e2s[i] - p[C_NN_KAPPA * N + g] * wi);
                    }
                }
                for (long i = 0; i < m; i++) {
                    long g = b0 + i;
                    double te = p[C_TE * N + g], e2 = e2s[i];
                    double fh = f_hat[i];
                    f_hat[i] = fh + te * ws[i];
                    double u_raw = fh + u[i];
                    double sgn = e2 > 0.0 ? 1.0 : (e2 < 0.0 ? -1.0 : 0.0);
                    double rate = p[C_GAIN * N + g] * p[C_ALPHA2 * N + g] * e2 + p[C_BETA1 * N + g] * sgn;
                    integral[i] = integral[i] + te * rate;
                    u[i] = sat(u_raw, p[C_U_MAX * N + g]);
                }
            }
            /* advance: sat(u) held over the sample, substeps RK4 steps, the four stages of a step fused */
            for (long i = 0; i < m; i++) {
                long g = b0 + i;
                rec[(R_U * N + g) * n + k] = u[i];
                u[i] = sat(u[i], p[P_U_MAX * N + g]);
            }
            for (int s = 0; s < substeps; s++) {
                for (long i = 0; i < m; i++) {
                    long g = b0 + i;
                    double uh = u[i];
                    double h = p[P_TE * N + g] / p[P_SUBSTEPS * N + g];
                    double inv_m = p[P_INV_M * N + g];
                    double vq = v[i], zq = z[i];
                    double zd1, f1, zd2, f2, zd3, f3, zd4, f4;
                    LUGRE(vq, zq, zd1, f1);
                    double a1 = (uh + 0.0 - f1) * inv_m;
                    double v2 = vq + 0.5 * h * a1, z2 = zq + 0.5 * h * zd1;
                    LUGRE(v2, z2, zd2, f2);
                    double a2 = (uh + 0.0 - f2) * inv_m;
                    double v3 = vq + 0.5 * h * a2, z3 = zq + 0.5 * h * zd2;
                    LUGRE(v3, z3, zd3, f3);
                    double a3 = (uh + 0.0 - f3) * inv_m;
                    double v4 = vq + 1.0 * h * a3, z4 = zq + 1.0 * h * zd3;
                    LUGRE(v4, z4, zd4, f4);
                    double a4 = (uh + 0.0 - f4) * inv_m;
                    double sixth = h / 6.0;
                    q[i] = q[i] + sixth * (vq + 2.0 * v2 + 2.0 * v3 + v4);
                    v[i] = vq + sixth * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
                    z[i] = zq + sixth * (zd1 + 2.0 * zd2 + 2.0 * zd3 + zd4);
                }
            }
        }
    }
    return 0;
}
