/* The GRNN-SMC closed loop of scararepro.sim.simulate in plain C: the benchmark's
 * compiled baseline. Same equations and order as scararepro/engine.py's kernel, for the
 * subset the benchmark runs: GRNN or no observer, the three saturations, both law forms,
 * loop solve/previous, payload change, tanh/sign Coulomb; no noise, quantisation, u_max
 * or faults. Inputs come from a binary file written by benchmarks/run.py (the kernel's
 * own arrays), so both loops start from identical numbers.
 *
 * Build: gcc -O2 -I build -o build/grnn_smc grnn_smc.c -lm   Run: grnn_smc INPUT REPEATS
 * Prints: "<best-of-repeats seconds per run> <median seconds> <IAE [deg s]>".
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Slots of engine.py's fp / ip arrays (F_*, I_*) and the registries' codes (SAT_<NAME>,
 * OBS_<KIND>, LAW_<FORM>, LOOP_<MODE>) as C enums, generated from the Python registries by
 * benchmarks/run.py (codes_header) into build/codes.h each time it builds this file. */
#include "codes.h"

static double satf(int code, double x) {
    switch (code) {
    case SAT_SAT: return x > 1.0 ? 1.0 : (x < -1.0 ? -1.0 : x);
    case SAT_TANH: return tanh(x);
    case SAT_SIN_ATAN:
        if (isinf(x)) return x > 0 ? 1.0 : -1.0;
        return x / hypot(1.0, x);
    default: fprintf(stderr, "saturation code %d has no C form\n", code); exit(3);
    }
}
static double sgn(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : x); }

static void bias(double q1, double dq0, double dq1, const double *p, double *n0, double *n1) {
    double s2 = sin(q1);
    double c00 = p[3] * s2 * dq1, c01 = p[4] * s2 * (dq0 + dq1), c10 = p[5] * s2 * dq0;
    double g0, g1;
    if (p[10] > 0.0) { g0 = tanh(dq0 / p[10]); g1 = tanh(dq1 / p[10]); }
    else { g0 = sgn(dq0); g1 = sgn(dq1); }
    *n0 = (c00 * dq0 + c01 * dq1) + (p[6] * dq0 + p[8] * g0);
    *n1 = (c10 * dq0 + 0.0 * dq1) + (p[7] * dq1 + p[9] * g1);
}
static void mass(double q1, const double *p, double *m00, double *m01, double *m11) {
    double c2 = cos(q1);
    *m00 = p[0] + 2.0 * p[1] * c2; *m01 = p[2] + p[1] * c2; *m11 = p[2];
}
static void fdyn(double q0, double q1, double dq0, double dq1, double u0, double u1,
                 const double *p, double *a0, double *a1) {
    double m00, m01, m11, n0, n1;
    (void)q0;
    mass(q1, p, &m00, &m01, &m11);
    bias(q1, dq0, dq1, p, &n0, &n1);
    double r0 = u0 - n0, r1 = u1 - n1, det = m00 * m11 - m01 * m01;
    *a0 = (m11 * r0 - m01 * r1) / det;
    *a1 = (-m01 * r0 + m00 * r1) / det;
}
static double pairwise(const double *a, int64_t n) {
    if (n < 8) { double r = 0.0; for (int64_t i = 0; i < n; i++) r += a[i]; return r; }
    if (n <= 128) {
        double r[8]; int64_t i;
        for (i = 0; i < 8; i++) r[i] = a[i];
        for (i = 8; i < n - (n % 8); i += 8)
            for (int j = 0; j < 8; j++) r[j] += a[i + j];
        double res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (; i < n; i++) res += a[i];
        return res;
    }
    int64_t n2 = n / 2; n2 -= n2 % 8;
    return pairwise(a, n2) + pairwise(a + n2, n - n2);
}
static void norm_gauss(const double *x, const double *cen, int64_t n, int dim, double spread,
                       double *out) {
    double den = 2.0 * spread * spread, zmax = -INFINITY;
    for (int64_t k = 0; k < n; k++) {
        double d = cen[k * dim] - x[0], d2 = d * d;
        for (int j = 1; j < dim; j++) { d = cen[k * dim + j] - x[j]; d2 += d * d; }
        out[k] = -d2 / den;
        if (out[k] > zmax) zmax = out[k];
    }
    for (int64_t k = 0; k < n; k++) out[k] = exp(out[k] - zmax);
    double s = pairwise(out, n);
    for (int64_t k = 0; k < n; k++) out[k] /= s;
}

typedef struct {
    int64_t nf, ni, K, N, Nc;
    double *fp, *arm, *t, *qr, *dqr, *ddqr, *cen, *chi_cen;
    int64_t *ip;
} Input;

/* one trial; writes the 14 series columns per sample into ser, returns samples recorded */
static int64_t run(const Input *in, double *ser) {
    const double *fp = in->fp; const int64_t *ip = in->ip;
    int64_t K = ip[I_K], sub = ip[I_SUB], N = in->N, Nc = in->Nc;
    int kind = (int)ip[I_OBS], satc = (int)ip[I_SAT], asatc = (int)ip[I_ASAT];
    int textbook = ip[I_LAW] == LAW_TEXTBOOK, solve = ip[I_LOOP] == LOOP_SOLVE;
    int diag = ip[I_DIAG] == 1;
    double h = fp[F_H], hq = 0.5 * h, h6 = h / 6.0, ts = fp[F_TS];
    double al0 = fp[F_ALPHA], al1 = fp[F_ALPHA + 1], xi0 = fp[F_XI], xi1 = fp[F_XI + 1];
    double b1 = fp[F_B1], b2 = fp[F_B2], g3 = ts * fp[F_B3], g4 = ts * fp[F_B4];
    const double *model = in->arm, *pb = in->arm + 11, *pa = in->arm + 22;
    double *wa = calloc((size_t)(2 * N + 1), sizeof(double));
    double *wb = calloc((size_t)(4 * Nc + 1), sizeof(double));
    double *psi = malloc((size_t)(N + 1) * sizeof(double));
    double *chi = malloc((size_t)(Nc + 1) * sizeof(double));
    if (kind != OBS_GRNN) { N = 0; Nc = 0; }
    double q0 = fp[F_Q0], q1 = fp[F_Q0 + 1], dq0 = fp[F_DQ0], dq1 = fp[F_DQ0 + 1];
    double up0 = 0.0, up1 = 0.0, x[4], xc[2];
    int64_t last = K + 1;
    for (int64_t k = 0; k <= K; k++) {
        double e0 = q0 - in->qr[2 * k], e1 = q1 - in->qr[2 * k + 1];
        double de0 = dq0 - in->dqr[2 * k], de1 = dq1 - in->dqr[2 * k + 1];
        double r0 = de0 + al0 * e0, r1 = de1 + al1 * e1;
        double acc0 = in->ddqr[2 * k] - b1 * satf(satc, b2 * r0) - xi0 * sgn(r0);
        double acc1 = in->ddqr[2 * k + 1] - b1 * satf(satc, b2 * r1) - xi1 * sgn(r1);
        if (textbook) { acc0 -= al0 * de0; acc1 -= al1 * de1; }
        double m00, m01, m11, n0, n1;
        mass(q1, model, &m00, &m01, &m11);
        bias(q1, dq0, dq1, model, &n0, &n1);
        double v0 = n0 + (m00 * acc0 + m01 * acc1), v1 = n1 + (m01 * acc0 + m11 * acc1);
        double a0 = 0, a1 = 0, b00 = 0, b01 = 0, b10 = 0, b11 = 0;
        if (kind == OBS_GRNN) {
            x[0] = (q0 - fp[F_INOFF]) / fp[F_INSCALE];
            x[1] = (q1 - fp[F_INOFF + 1]) / fp[F_INSCALE + 1];
            x[2] = (dq0 - fp[F_INOFF + 2]) / fp[F_INSCALE + 2];
            x[3] = (dq1 - fp[F_INOFF + 3]) / fp[F_INSCALE + 3];
            xc[0] = (q0 - fp[F_CHIOFF]) / fp[F_CHISCALE];
            xc[1] = (q1 - fp[F_CHIOFF + 1]) / fp[F_CHISCALE + 1];
            norm_gauss(x, in->cen, N, 4, fp[F_SPREAD], psi);
            norm_gauss(xc, in->chi_cen, Nc, 2, fp[F_SPREAD], chi);
        }
        for (int64_t j = 0; j < N; j++) { a0 += wa[2 * j] * psi[j]; a1 += wa[2 * j + 1] * psi[j]; }
        for (int64_t j = 0; j < Nc; j++) {
            double c = chi[j];
            b00 += c * wb[4 * j]; b01 += c * wb[4 * j + 1];
            b10 += c * wb[4 * j + 2]; b11 += c * wb[4 * j + 3];
        }
        if (diag) { b01 = 0.0; b10 = 0.0; }
        double u0 = 0, u1 = 0, dh0 = 0, dh1 = 0;
        int fallback = !solve;
        if (solve) {
            double k00 = 1.0 + (m00 * b00 + m01 * b10), k01 = 0.0 + (m00 * b01 + m01 * b11);
            double k10 = 0.0 + (m01 * b00 + m11 * b10), k11 = 1.0 + (m01 * b01 + m11 * b11);
            double det = k00 * k11 - k01 * k10;
            if (fabs(det) >= fp[F_DETMIN]) {
                double rh0 = v0 - (m00 * a0 + m01 * a1), rh1 = v1 - (m01 * a0 + m11 * a1);
                u0 = (k11 * rh0 - k01 * rh1) / det;
                u1 = (-k10 * rh0 + k00 * rh1) / det;
                dh0 = a0 + (b00 * u0 + b01 * u1);
                dh1 = a1 + (b10 * u0 + b11 * u1);
            } else fallback = 1;
        }
        if (fallback) {
            dh0 = a0 + (b00 * up0 + b01 * up1); dh1 = a1 + (b10 * up0 + b11 * up1);
            u0 = v0 - (m00 * dh0 + m01 * dh1); u1 = v1 - (m01 * dh0 + m11 * dh1);
        }
        double s0 = satf(asatc, b2 * r0), s1 = satf(asatc, b2 * r1);
        for (int64_t j = 0; j < N; j++) { wa[2 * j] += g3 * (psi[j] * s0); wa[2 * j + 1] += g3 * (psi[j] * s1); }
        for (int64_t j = 0; j < Nc; j++) {
            double c = chi[j];
            wb[4 * j] += g4 * (c * s0 * u0); wb[4 * j + 3] += g4 * (c * s1 * u1);
            if (!diag) { wb[4 * j + 1] += g4 * (c * s0 * u1); wb[4 * j + 2] += g4 * (c * s1 * u0); }
        }
        up0 = u0; up1 = u1;
        double na2 = 0.0, nb2 = 0.0;
        for (int64_t j = 0; j < 2 * N; j++) na2 += wa[j] * wa[j];
        for (int64_t j = 0; j < 4 * Nc; j++) nb2 += wb[j] * wb[j];
        double *row = ser + 14 * k;
        row[0] = q0; row[1] = q1; row[2] = dq0; row[3] = dq1; row[4] = e0; row[5] = e1;
        row[6] = r0; row[7] = r1; row[8] = u0; row[9] = u1; row[10] = dh0; row[11] = dh1;
        row[12] = sqrt(na2); row[13] = sqrt(nb2);
        if (!(isfinite(u0) && isfinite(u1))) { last = k + 1; break; }
        if (k == K) break;
        const double *p = in->t[k] < fp[F_TCHANGE] ? pb : pa;
        for (int64_t s = 0; s < sub; s++) {
            double k1v0, k1v1, k2v0, k2v1, k3v0, k3v1, k4v0, k4v1;
            fdyn(q0, q1, dq0, dq1, u0, u1, p, &k1v0, &k1v1);
            double k2q0 = dq0 + hq * k1v0, k2q1 = dq1 + hq * k1v1;
            fdyn(q0 + hq * dq0, q1 + hq * dq1, k2q0, k2q1, u0, u1, p, &k2v0, &k2v1);
            double k3q0 = dq0 + hq * k2v0, k3q1 = dq1 + hq * k2v1;
            fdyn(q0 + hq * k2q0, q1 + hq * k2q1, k3q0, k3q1, u0, u1, p, &k3v0, &k3v1);
            double k4q0 = dq0 + h * k3v0, k4q1 = dq1 + h * k3v1;
            fdyn(q0 + h * k3q0, q1 + h * k3q1, k4q0, k4q1, u0, u1, p, &k4v0, &k4v1);
            double nq0 = q0 + h6 * (((dq0 + 2.0 * k2q0) + 2.0 * k3q0) + k4q0);
            double nq1 = q1 + h6 * (((dq1 + 2.0 * k2q1) + 2.0 * k3q1) + k4q1);
            dq0 = dq0 + h6 * (((k1v0 + 2.0 * k2v0) + 2.0 * k3v0) + k4v0);
            dq1 = dq1 + h6 * (((k1v1 + 2.0 * k2v1) + 2.0 * k3v1) + k4v1);
            q0 = nq0; q1 = nq1;
        }
        if (!(isfinite(q0) && isfinite(q1) && isfinite(dq0) && isfinite(dq1))) { last = k + 1; break; }
        if (fmax(fabs(dq0), fabs(dq1)) > fp[F_DQMAX]) { last = k + 1; break; }
    }
    free(wa); free(wb); free(psi); free(chi);
    return last;
}

static double *readd(FILE *f, int64_t n) {
    double *a = malloc((size_t)(n > 0 ? n : 1) * sizeof(double));
    if (n > 0 && fread(a, sizeof(double), (size_t)n, f) != (size_t)n) { perror("read"); exit(2); }
    return a;
}
static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv) {
    if (argc < 3) { fprintf(stderr, "usage: %s INPUT REPEATS\n", argv[0]); return 2; }
    FILE *f = fopen(argv[1], "rb");
    if (!f) { perror(argv[1]); return 2; }
    Input in; int64_t hdr[5];
    if (fread(hdr, sizeof(int64_t), 5, f) != 5) { perror("header"); return 2; }
    in.nf = hdr[0]; in.ni = hdr[1]; in.K = hdr[2]; in.N = hdr[3]; in.Nc = hdr[4];
    in.fp = readd(f, in.nf);
    in.ip = malloc((size_t)in.ni * sizeof(int64_t));
    if (fread(in.ip, sizeof(int64_t), (size_t)in.ni, f) != (size_t)in.ni) { perror("ip"); return 2; }
    in.arm = readd(f, 33);
    int64_t n = in.K + 1;
    in.t = readd(f, n); in.qr = readd(f, 2 * n); in.dqr = readd(f, 2 * n); in.ddqr = readd(f, 2 * n);
    in.cen = readd(f, 4 * in.N); in.chi_cen = readd(f, 2 * in.Nc);
    fclose(f);
    int reps = atoi(argv[2]);
    if (reps < 1) reps = 1;
    double *ser = malloc((size_t)(14 * n) * sizeof(double));
    double *times = malloc((size_t)reps * sizeof(double));
    int64_t last = 0;
    for (int r = 0; r < reps; r++) {
        struct timespec a, b;
        clock_gettime(CLOCK_MONOTONIC, &a);
        last = run(&in, ser);
        clock_gettime(CLOCK_MONOTONIC, &b);
        times[r] = (double)(b.tv_sec - a.tv_sec) + 1e-9 * (double)(b.tv_nsec - a.tv_nsec);
    }
    /* IAE [deg s], trapezoid rule as metrics.iae */
    double iae = 0.0, scale = 180.0 / M_PI;
    for (int64_t k = 0; k + 1 < last; k++) {
        double y0 = fabs(ser[14 * k + 4] * scale) + fabs(ser[14 * k + 5] * scale);
        double y1 = fabs(ser[14 * (k + 1) + 4] * scale) + fabs(ser[14 * (k + 1) + 5] * scale);
        iae += (in.t[k + 1] - in.t[k]) * (y1 + y0) / 2.0;
    }
    double best = times[0];
    for (int r = 1; r < reps; r++) if (times[r] < best) best = times[r];
    qsort(times, (size_t)reps, sizeof(double), cmp);
    printf("%.9f %.9f %.17g %lld\n", best, times[reps / 2], iae, (long long)last);
    return 0;
}
