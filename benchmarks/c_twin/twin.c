/* C twin of nanostage's compiled closed loop (sim/_loop.py closed_loop): the exported
   controller (nanostage_controller.c, included here so that the compiler sees the whole
   loop, as numba does) and the plant of plant.c, the same multirate pass per control
   period: controller on the delayed sample, DAC, then `ratio` sensor samples of `nsub`
   semi-implicit Euler substeps each, sensor noise, resolution and delay line.

   Differences from the Python loop, on purpose: the noise comes from xoshiro256+ and
   Marsaglia's polar method, not numpy's PCG64 and ziggurat (so noisy runs agree in cost,
   not in samples); the status logic (runaway, saturation, integration flips) is kept.

   Usage: twin INPUT.bin [TRACE.bin]; INPUT written by benchmarks/bench_export.py (see
   read_input). Prints "best_wall_s status done best_cpu_s". Build:
       cc -std=c99 -O2 -I<folder of the exported controller> twin.c plant.c -o twin -lm */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "nanostage_controller.c"
#include "plant.h"

enum { T_REF, T_X, T_Y, T_V, T_U, T_F, T_FHAT, T_INNOV, T_NIS, N_TRACE };
enum { OK = 0, DIVERGED = 1, SATURATED = 2, INTEGRATION = 3 };
#define FLIP_LIMIT 16
#define FLIP_AT_DIVERGENCE 3

/* header of the input: the plant, the run, then the friction model and the reference */
enum {
    H_MASS, H_KA, H_IMAX, H_LSB, H_RES, H_NOISE, H_FNOISE, H_OFFSET, H_RIPPLE_A,
    H_RIPPLE_P, H_RATIO, H_NSUB, H_DELAY, H_SENSOR_DT, H_RUNAWAY, H_SATLIMIT, H_SEED,
    H_REPEATS, H_FCODE, H_NFP, H_NFS, H_NREF, N_HEADER
};

typedef struct { uint64_t s[4]; int has_spare; double spare; } rng_t;

static uint64_t splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

static void rng_seed(rng_t *r, uint64_t seed)
{
    int i;
    for (i = 0; i < 4; ++i) {
        r->s[i] = splitmix64(&seed);
    }
    r->has_spare = 0;
}

static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

/* xoshiro256+ (Blackman & Vigna 2018), a uniform double in (-1, 1) */
static double rng_sym(rng_t *r)
{
    const uint64_t result = r->s[0] + r->s[3];
    const uint64_t t = r->s[1] << 17;
    r->s[2] ^= r->s[0];
    r->s[3] ^= r->s[1];
    r->s[1] ^= r->s[2];
    r->s[0] ^= r->s[3];
    r->s[2] ^= t;
    r->s[3] = rotl(r->s[3], 45);
    return (double)(result >> 11) * (2.0 / 9007199254740992.0) - 1.0;
}

/* standard normal, Marsaglia's polar method (two per accepted pair) */
static double rng_normal(rng_t *r)
{
    double u, v, q;
    if (r->has_spare) {
        r->has_spare = 0;
        return r->spare;
    }
    do {
        u = rng_sym(r);
        v = rng_sym(r);
        q = u * u + v * v;
    } while (q >= 1.0 || q == 0.0);
    q = sqrt(-2.0 * log(q) / q);
    r->spare = v * q;
    r->has_spare = 1;
    return u * q;
}

static double quantize(double value, double step)
{
    if (step > 0.0) {
        return step * floor(value / step + 0.5);
    }
    return value;
}

static double friction_step(int code, const double *p, double *s, double v, double dt)
{
    if (code == NS_GMS) {
        return ns_step_gms(p, s, v, dt);
    }
    if (code == NS_LUGRE) {
        return ns_step_lugre(p, s, v, dt);
    }
    return NAN;
}

/* one run of the loop over ref; returns the status, *done the periods run */
static int closed_loop(const double *h, const double *fp, double *fs, const double *ref,
                       long n, double *trace, long *done)
{
    const double m = h[H_MASS], ka = h[H_KA], i_max = h[H_IMAX], res = h[H_RES];
    const double noise = h[H_NOISE], f_noise = h[H_FNOISE], offset = h[H_OFFSET];
    const double ripple_a = h[H_RIPPLE_A];
    const double ripple_k = 2.0 * 3.14159265358979323846 / h[H_RIPPLE_P];
    const int ratio = (int)h[H_RATIO], nsub = (int)h[H_NSUB], delay = (int)h[H_DELAY];
    const int fcode = (int)h[H_FCODE];
    const double dt = h[H_SENSOR_DT] / nsub;
    const double m_dt = m / dt, dt_m = dt / m;
    const double runaway = h[H_RUNAWAY];
    const long sat_limit = (long)h[H_SATLIMIT];
    double buf[64];
    double x = ref[0], v = 0.0, f = 0.0, u = 0.0;
    int head = 0, status = OK, flips = 0, i, j;
    long sat_run = 0, k;
    ns_controller c;
    rng_t rng;
    rng_seed(&rng, (uint64_t)h[H_SEED]);
    ns_controller_init_at(&c, ref[0]);
    for (i = 0; i <= delay; ++i) {
        buf[i] = quantize(x, res);
    }
    *done = n;
    for (k = 0; k < n; ++k) {
        const int oldest = head < delay ? head + 1 : 0;
        const double y = buf[oldest];
        double *row = trace + N_TRACE * k;
        int period_flips = 0;
        u = ns_controller_step(&c, ref[k], y);
        if (fabs(c.u_cmd) >= i_max) {
            ++sat_run;
            if (sat_run > sat_limit && status == OK) {
                status = SATURATED;
            }
        } else {
            sat_run = 0;
        }
        row[T_REF] = ref[k];
        row[T_X] = x;
        row[T_Y] = y;
        row[T_V] = v;
        row[T_U] = u;
        row[T_F] = f;
        row[T_FHAT] = c.f_hat;
        row[T_INNOV] = c.innovation;
        row[T_NIS] = c.nis;
        for (i = 0; i < ratio; ++i) {
            double f_base = ka * (u + offset);
            double meas;
            if (f_noise > 0.0) {
                f_base += f_noise * rng_normal(&rng);
            }
            for (j = 0; j < nsub; ++j) {
                double f_motor = f_base, f_hold, v_new;
                if (ripple_a != 0.0) {
                    f_motor += ripple_a * sin(ripple_k * x);
                }
                f_hold = f_motor + m_dt * v;
                f = friction_step(fcode, fp, fs, v, dt);
                v_new = dt_m * (f_hold - f);
                if (v_new * v < 0.0 && fabs(v_new) > fabs(v)) {
                    ++flips;
                    period_flips = flips > period_flips ? flips : period_flips;
                } else {
                    flips = 0;
                }
                v = v_new;
                x = x + dt * v;
            }
            meas = x;
            if (noise > 0.0) {
                meas += noise * rng_normal(&rng);
            }
            head = head < delay ? head + 1 : 0;
            buf[head] = quantize(meas, res);
        }
        if (period_flips >= FLIP_LIMIT) {
            *done = k + 1;
            return INTEGRATION;
        }
        if (!(isfinite(x) && isfinite(v)) || fabs(ref[k] - x) > runaway) {
            *done = k + 1;
            return period_flips >= FLIP_AT_DIVERGENCE ? INTEGRATION : DIVERGED;
        }
    }
    return status;
}

static double *read_doubles(FILE *in, long count)
{
    double *out = malloc(sizeof(double) * (size_t)(count > 0 ? count : 1));
    if (out == NULL || (long)fread(out, sizeof(double), (size_t)count, in) != count) {
        fprintf(stderr, "twin: short input\n");
        exit(1);
    }
    return out;
}

int main(int argc, char **argv)
{
    FILE *in;
    double h[N_HEADER], *fp, *fs0, *fs, *ref, *trace, best = INFINITY, best_cpu = INFINITY;
    long n, nfs, r, done = 0;
    int status = OK;
    if (argc < 2 || (in = fopen(argv[1], "rb")) == NULL) {
        fprintf(stderr, "usage: twin INPUT.bin [TRACE.bin]\n");
        return 2;
    }
    if (fread(h, sizeof(double), N_HEADER, in) != N_HEADER) {
        return 1;
    }
    if ((int)h[H_DELAY] > 62 || ((int)h[H_FCODE] != NS_GMS && (int)h[H_FCODE] != NS_LUGRE)) {
        fprintf(stderr, "twin: GMS and LuGre only, delay <= 62\n");
        return 2;
    }
    fp = read_doubles(in, (long)h[H_NFP]);
    nfs = (long)h[H_NFS];
    fs0 = read_doubles(in, nfs);
    n = (long)h[H_NREF];
    ref = read_doubles(in, n);
    fclose(in);
    fs = malloc(sizeof(double) * (size_t)(nfs > 0 ? nfs : 1));
    trace = malloc(sizeof(double) * N_TRACE * (size_t)n);
    if (fs == NULL || trace == NULL) {
        return 1;
    }
    for (r = 0; r < (long)h[H_REPEATS]; ++r) {
        struct timespec t0, t1, c0, c1;
        double wall, cpu;
        memcpy(fs, fs0, sizeof(double) * (size_t)nfs);
        clock_gettime(CLOCK_MONOTONIC, &t0);
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c0);
        status = closed_loop(h, fp, fs, ref, n, trace, &done);
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c1);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        wall = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
        cpu = (double)(c1.tv_sec - c0.tv_sec) + 1e-9 * (double)(c1.tv_nsec - c0.tv_nsec);
        best = wall < best ? wall : best;
        best_cpu = cpu < best_cpu ? cpu : best_cpu;
    }
    if (argc > 2) {
        FILE *out = fopen(argv[2], "wb");
        if (out == NULL) {
            return 1;
        }
        fwrite(trace, sizeof(double), N_TRACE * (size_t)done, out);
        fclose(out);
    }
    printf("%.9g %d %ld %.9g\n", best, status, done, best_cpu);
    return 0;
}
