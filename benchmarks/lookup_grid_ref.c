/* Native reference for benchmarks/lookup_speed.py: the grid lookup of
 * fixedpoint_som/lookup/_kernels.py:lookup_grid written in C, to be compiled with
 * gcc -O3 -march=native on the machine that runs the benchmark.  It answers
 * "what does a native compiler make of the same algorithm on this host?": the
 * same blocks of BLOCK queries, the same software pipeline of distance DIST
 * (iteration r: steps 1-2 of query r and a prefetch of its record, steps 3-5 of
 * query r - DIST), the same fast paths (codes in range, outputs unsaturated) and
 * the same int64 arithmetic.  BLOCK and DIST must match the kernel's (-D to try others).
 *
 *   lookup_grid_ref IN OUT REPEATS
 *
 * IN  (written by lookup_speed.py, all little-endian):
 *     int64 header[17] = M, r_w, n0, n1, n2, bshift0..2, nbuckets0..2, s0..2, tmax0..2
 *     int64 W0[n0], W1[n1], W2[n2]; per axis int64 base[nb], thr[nb];
 *     int32 rec[n0 n1 n2][16]; int64 xq[M][3]
 * OUT: int64 out[M][3], uint8 status[M] of the last run (checked bit for bit by the script).
 * Prints the median seconds of REPEATS timed runs, after one untimed warm-up run.
 */
#define _POSIX_C_SOURCE 199309L
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#ifndef BLOCK
#define BLOCK 256
#endif
#ifndef DIST
#define DIST 4
#endif

static void *slurp(FILE *f, size_t n)
{
    void *p = malloc(n ? n : 1);
    if (!p || fread(p, 1, n, f) != n) { fprintf(stderr, "lookup_grid_ref: short input\n"); exit(2); }
    return p;
}

static int64_t clamp(int64_t v, int64_t hi) { return v < 0 ? 0 : (v > hi ? hi : v); }

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    if (argc != 4) { fprintf(stderr, "usage: lookup_grid_ref IN OUT REPEATS\n"); return 2; }
    FILE *f = fopen(argv[1], "rb");
    if (!f) { perror(argv[1]); return 2; }
    int64_t *h = slurp(f, 17 * 8);
    int64_t M = h[0], hi = ((int64_t)1 << h[1]) - 1, n[3] = {h[2], h[3], h[4]};
    int64_t *W[3], *base[3], *thr[3];
    for (int a = 0; a < 3; a++) W[a] = slurp(f, (size_t)n[a] * 8);
    for (int a = 0; a < 3; a++) { base[a] = slurp(f, (size_t)h[8 + a] * 8); thr[a] = slurp(f, (size_t)h[8 + a] * 8); }
    const int32_t (*rec)[16] = slurp(f, (size_t)(n[0] * n[1] * n[2]) * 64);
    const int64_t (*xq)[3] = slurp(f, (size_t)M * 24);
    fclose(f);
    int64_t (*out)[3] = malloc((size_t)M * 24 + 1);
    uint8_t *status = malloc((size_t)M + 1);
    int reps = atoi(argv[3]);
    if (reps < 1) { fprintf(stderr, "lookup_grid_ref: REPEATS must be >= 1\n"); return 2; }
    double *ts = malloc(sizeof(double) * (size_t)reps);
    /* step 4 as ((acc + half_i) >> sr_i) << sl_i, hoisted as in the kernel */
    int64_t sr[3], sl[3], half[3], tmax[3];
    for (int i = 0; i < 3; i++) {
        int64_t s = h[11 + i];
        sr[i] = s > 0 ? s : 0;
        sl[i] = s < 0 ? -s : 0;
        half[i] = ((int64_t)1 << sr[i]) >> 1;
        tmax[i] = h[14 + i];
    }
    for (int rep = -1; rep < reps; rep++) {
        double t0 = now();
        for (int64_t lo = 0; lo < M; lo += BLOCK) {
            int64_t L = M - lo < BLOCK ? M - lo : BLOCK, sc[BLOCK][4];
            uint8_t cl[BLOCK];
            for (int64_t r = 0; r < L + DIST; r++) {
                if (r < L) {                 /* steps 1-2 of query r, prefetch of its record */
                    const int64_t *a = xq[lo + r];
                    int64_t x[3], k[3];
                    if ((uint64_t)(a[0] | a[1] | a[2]) <= (uint64_t)hi) {
                        x[0] = a[0]; x[1] = a[1]; x[2] = a[2];
                        cl[r] = 0;
                    } else {
                        for (int i = 0; i < 3; i++) x[i] = clamp(a[i], hi);
                        cl[r] = (a[0] != x[0]) | (a[1] != x[1]) | (a[2] != x[2]);
                    }
                    for (int i = 0; i < 3; i++) {
                        int64_t g = x[i] >> h[5 + i];
                        k[i] = base[i][g] + (x[i] >= thr[i][g]);
                        sc[r][1 + i] = x[i] - W[i][k[i]];
                    }
                    sc[r][0] = (k[0] * n[1] + k[1]) * n[2] + k[2];
                    __builtin_prefetch(rec[sc[r][0]]);
                }
                if (r >= DIST) {             /* steps 3-5 of query r - DIST */
                    int64_t p = r - DIST, t[3];
                    const int32_t *rr = rec[sc[p][0]];
                    for (int i = 0; i < 3; i++) {
                        int64_t acc = (int64_t)rr[3 + 3 * i] * sc[p][1] + (int64_t)rr[4 + 3 * i] * sc[p][2]
                                      + (int64_t)rr[5 + 3 * i] * sc[p][3];
                        /* arithmetic right shift of a signed value: gcc defines it as floor division */
                        t[i] = (int64_t)rr[i] + (int64_t)((uint64_t)((acc + half[i]) >> sr[i]) << sl[i]);
                    }
                    int64_t *o = out[lo + p];
                    if (((uint64_t)t[0] <= (uint64_t)tmax[0]) & ((uint64_t)t[1] <= (uint64_t)tmax[1])
                        & ((uint64_t)t[2] <= (uint64_t)tmax[2])) {
                        o[0] = t[0]; o[1] = t[1]; o[2] = t[2];
                        status[lo + p] = cl[p];
                    } else {
                        int sat = 0;
                        for (int i = 0; i < 3; i++) {
                            o[i] = clamp(t[i], tmax[i]);
                            sat |= o[i] != t[i];
                        }
                        status[lo + p] = (uint8_t)(cl[p] | (sat << 1));
                    }
                }
            }
        }
        if (rep >= 0) ts[rep] = now() - t0;
    }
    qsort(ts, (size_t)reps, sizeof *ts, cmp);
    FILE *o = fopen(argv[2], "wb");
    if (!o || fwrite(out, 24, (size_t)M, o) != (size_t)M || fwrite(status, 1, (size_t)M, o) != (size_t)M) return 2;
    fclose(o);
    printf("%.9f\n", reps % 2 ? ts[reps / 2] : 0.5 * (ts[reps / 2 - 1] + ts[reps / 2]));
    return 0;
}
