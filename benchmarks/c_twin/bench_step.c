/* Cycle time of ns_controller_step (benchmarks/bench_export.py): reads x0 and
   (reference, position) pairs as float64, steps the controller over them `repeats`
   times (re-initialised each time), prints the best ns per step (wall), a checksum and the best CPU ns per step.
   The controller is a separate translation unit, as a user links it.
   Build: cc -std=c99 -O2 -I<export folder> bench_step.c <export>/nanostage_controller.c -lm */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "nanostage_controller.h"

int main(int argc, char **argv)
{
    FILE *in;
    double x0, *data, best = 1e300, best_cpu = 1e300, sum = 0.0;
    long n, cap = 1 << 20, k, r, repeats;
    ns_controller c;
    if (argc != 3 || (in = fopen(argv[1], "rb")) == NULL) {
        fprintf(stderr, "usage: bench_step INPUT.bin REPEATS\n");
        return 2;
    }
    repeats = atol(argv[2]);
    data = malloc(sizeof(double) * (size_t)cap);
    if (data == NULL || fread(&x0, sizeof x0, 1, in) != 1) {
        return 1;
    }
    n = (long)fread(data, sizeof(double), (size_t)cap, in) / 2;
    fclose(in);
    for (r = 0; r < repeats; ++r) {
        struct timespec t0, t1, c0, c1;
        double ns, cpu;
        ns_controller_init_at(&c, x0);
        clock_gettime(CLOCK_MONOTONIC, &t0);
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c0);
        for (k = 0; k < n; ++k) {
            sum += ns_controller_step(&c, data[2 * k], data[2 * k + 1]);
        }
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c1);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        ns = (1e9 * (double)(t1.tv_sec - t0.tv_sec) + (double)(t1.tv_nsec - t0.tv_nsec)) / n;
        cpu = (1e9 * (double)(c1.tv_sec - c0.tv_sec) + (double)(c1.tv_nsec - c0.tv_nsec)) / n;
        best = ns < best ? ns : best;
        best_cpu = cpu < best_cpu ? cpu : best_cpu;
    }
    printf("%.6g %.17g %.6g\n", best, sum, best_cpu);
    free(data);
    return 0;
}
