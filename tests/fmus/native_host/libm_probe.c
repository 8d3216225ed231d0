/* The C library's mathematical functions the native models call, on COUNT arguments each over the
 * ranges the models use, printed as IEEE-754 bit patterns (16 hex digits, written by hand): run on
 * each platform, the outputs say where its libm rounds differently from another's.
 *
 * Usage: libm_probe COUNT. Output: one line per function, "name,bits,bits,...".
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void print_bits(double value) {
    uint64_t bits;
    memcpy(&bits, &value, sizeof bits);
    char text[17];
    for (int i = 15; i >= 0; --i, bits >>= 4) text[i] = "0123456789abcdef"[bits & 15u];
    text[16] = '\0';
    printf(",%s", text);
}

/* The k-th of count arguments spread over [low, high]: the same doubles on every platform. */
static double spread(double low, double high, long k, long count) {
    return low + (high - low) * ((double)k / (double)count);
}

int main(int argc, char **argv) {
    const long count = argc == 2 ? strtol(argv[1], NULL, 10) : 0;
    if (count <= 0) {
        fprintf(stderr, "usage: libm_probe COUNT\n");
        return 2;
    }
    const char *names[] = {"sin", "cos", "exp", "log", "atan2", "hypot", "fmod", "remainder", "sqrt"};
    for (int f = 0; f < (int)(sizeof names / sizeof names[0]); ++f) {
        printf("%s", names[f]);
        for (long k = 0; k < count; ++k) {
            const double x = spread(-40.0, 40.0, k, count), y = spread(-3.0, 5.0, (k * 7919) % count, count);
            double value = 0.0;
            switch (f) {
            case 0: value = sin(x); break;
            case 1: value = cos(x); break;
            case 2: value = exp(spread(-40.0, 5.0, k, count)); break;
            case 3: value = log(spread(1e-9, 100.0, k + 1, count)); break;
            case 4: value = atan2(y, x); break;
            case 5: value = hypot(x, y); break;
            case 6: value = fmod(x, 6.283185307179586); break;
            case 7: value = remainder(x, 6.283185307179586); break;
            case 8: value = sqrt(fabs(x)); break;
            }
            print_bits(value);
        }
        printf("\n");
    }
    return 0;
}
