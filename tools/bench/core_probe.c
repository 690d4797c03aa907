// What the core this runs on delivers right now (issue 19; the guest has no
// performance counters): the clock, from a chain of dependent one-cycle
// integer adds, and the integer issue rate left to this thread, from six
// independent chains of adds, in adds per cycle of that clock. One line per
// round (ROUNDS, default 1).
//
//   cc -O2 -o core_probe tools/bench/core_probe.c && ./core_probe [ROUNDS]
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

#define ADD(r) "add $1," r "\n\t"
#define CHAIN10 ADD("%0") ADD("%0") ADD("%0") ADD("%0") ADD("%0") \
                ADD("%0") ADD("%0") ADD("%0") ADD("%0") ADD("%0")
#define SIX ADD("%0") ADD("%1") ADD("%2") ADD("%3") ADD("%4") ADD("%5")

int main(int argc, char **argv) {
    int rounds = argc > 1 ? atoi(argv[1]) : 1;
    const long n = 100000000;
    unsigned long x = 0, a = 0, b = 0, c = 0, d = 0, e = 0, f = 0;
    for (int r = 0; r < rounds; r++) {
        double t0 = now();
        for (long i = 0; i < n; i++) __asm__ volatile(CHAIN10 : "+r"(x));
        double t1 = now();
        for (long i = 0; i < n; i++)
            __asm__ volatile(SIX SIX SIX SIX SIX SIX SIX SIX SIX SIX
                             : "+r"(a), "+r"(b), "+r"(c), "+r"(d), "+r"(e), "+r"(f));
        double t2 = now();
        double ghz = 10.0 * n / (t1 - t0) / 1e9;
        double adds = 60.0 * n / (t2 - t1) / 1e9;
        printf("clock %.3f GHz  independent adds %.2f G/s = %.2f per cycle\n", ghz, adds,
               adds / ghz);
    }
    return (int)((x ^ a ^ b ^ c ^ d ^ e ^ f) & 1);
}
