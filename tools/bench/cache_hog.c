// A cache and memory hog for tools/bench/cache_hog.sh: reads and rewrites one
// word per 64-byte line of a buffer of MB megabytes, forever.
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

int main(int argc, char **argv) {
    size_t mb = argc > 1 ? (size_t)atoi(argv[1]) : 16;
    size_t n = mb * 1024 * 1024 / sizeof(uint64_t);
    uint64_t *a = malloc(n * sizeof(uint64_t));
    if (!a) return 1;
    for (size_t i = 0; i < n; i++) a[i] = i;
    uint64_t s = 0;
    for (;;) {
        for (size_t i = 0; i < n; i += 8) {
            s += a[i];
            a[i] = s;
        }
        if (s == 42) printf("x\n"); // keeps the loop's result live
    }
}
