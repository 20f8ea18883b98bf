/* Effective clock of this core for benchmarks/lookup_speed.py: a chain of dependent
 * 64-bit adds runs at one add per cycle on any x86-64 core since 2006, so adds per
 * second = cycles per second actually delivered to this (possibly shared, virtual) CPU.
 * Prints the median GHz of 5 runs of 10^9 adds. */
#define _POSIX_C_SOURCE 199309L
#include <stdint.h>
#include <stdio.h>
#include <time.h>

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(void)
{
    const long n = 1000000000L;
    double g[5];
    uint64_t x = 1;
    for (int r = 0; r < 5; r++) {
        double t = now();
        for (long i = 0; i < n; i++)
            __asm__ volatile("add $1, %0" : "+r"(x));
        g[r] = (double)n / (now() - t) / 1e9;
    }
    for (int i = 0; i < 5; i++)          /* median of 5 by insertion sort */
        for (int j = i; j > 0 && g[j] < g[j - 1]; j--) { double s = g[j]; g[j] = g[j - 1]; g[j - 1] = s; }
    printf("%.3f %llu\n", g[2], (unsigned long long)(x & 1));
    return 0;
}
