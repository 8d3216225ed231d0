/* snprintf for the model's refusal messages (cpg_common.c, nacpg.c): %s, %g and %%, no more.
 *
 * newlib's own snprintf would link its floating-point formatter, whose big-number arithmetic
 * allocates (malloc, _sbrk); the firmware has no heap. The messages come from range checks
 * ("must be > 0 rad/s"), so %g writes 6 significant digits as C's does, up to the last digit's
 * rounding, which may differ (the scaling by 10 rounds in double). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>

typedef struct {
    char *out;
    size_t size, length; /* length: what the whole text needs, as snprintf returns */
} text;

static void put(text *t, char c) {
    if (t->length + 1 < t->size) {
        t->out[t->length] = c;
    }
    t->length++;
}

static void put_string(text *t, const char *s) {
    while (*s) {
        put(t, *s++);
    }
}

static void put_digits(text *t, unsigned long long value, int digits) { /* at least `digits` */
    char reversed[24];
    int n = 0;
    do {
        reversed[n++] = (char)('0' + value % 10);
        value /= 10;
    } while (value != 0 || n < digits);
    while (n > 0) {
        put(t, reversed[--n]);
    }
}

static unsigned long long power_of_ten(int n) {
    unsigned long long power = 1;
    while (n-- > 0) {
        power *= 10;
    }
    return power;
}

/* %g: 6 significant digits, trailing zeros dropped, exponent form below 1e-4 and from 1e6 */
static void put_g(text *t, double value) {
    if (isnan(value)) {
        put_string(t, "nan");
        return;
    }
    if (signbit(value)) {
        put(t, '-');
        value = -value;
    }
    if (isinf(value)) {
        put_string(t, "inf");
        return;
    }
    int exponent = 0;
    unsigned long long digits = 0; /* the 6 significant digits, d.ddddd x 10^exponent */
    if (value != 0.0) {
        while (value >= 10.0) {
            value /= 10.0;
            exponent++;
        }
        while (value < 1.0) {
            value *= 10.0;
            exponent--;
        }
        digits = (unsigned long long)(value * 1e5 + 0.5);
        if (digits >= 1000000ull) {
            digits /= 10;
            exponent++;
        }
    }
    int decimals = 5; /* digits after the first */
    while (decimals > 0 && digits % 10 == 0) {
        digits /= 10;
        decimals--;
    }
    if (exponent < -4 || exponent >= 6) {
        const unsigned long long scale = power_of_ten(decimals);
        put_digits(t, digits / scale, 1);
        if (decimals > 0) {
            put(t, '.');
            put_digits(t, digits % scale, decimals);
        }
        put(t, 'e');
        put(t, exponent < 0 ? '-' : '+');
        put_digits(t, (unsigned long long)(exponent < 0 ? -exponent : exponent), 2);
    } else if (exponent >= 0) { /* ddd.dd */
        const int point = decimals - exponent; /* digits after the decimal point */
        const unsigned long long point_scale = power_of_ten(point);
        put_digits(t, point > 0 ? digits / point_scale : digits, 1);
        for (int k = point; k < 0; k++) {
            put(t, '0');
        }
        if (point > 0) {
            put(t, '.');
            put_digits(t, digits % point_scale, point);
        }
    } else { /* 0.000ddd */
        put_string(t, "0.");
        for (int k = -1; k > exponent; k--) {
            put(t, '0');
        }
        put_digits(t, digits, decimals + 1);
    }
}

int snprintf(char *out, size_t size, const char *format, ...) {
    text t = {out, size, 0};
    va_list arguments;
    va_start(arguments, format);
    for (const char *f = format; *f; f++) {
        if (*f != '%') {
            put(&t, *f);
        } else if (f[1] == 's') {
            put_string(&t, va_arg(arguments, const char *));
            f++;
        } else if (f[1] == 'g') {
            put_g(&t, va_arg(arguments, double));
            f++;
        } else if (f[1] == '%') {
            put(&t, '%');
            f++;
        } else {
            put_string(&t, "<?>"); /* a conversion this formatter lacks */
        }
    }
    va_end(arguments);
    if (size > 0) {
        out[t.length < size ? t.length : size - 1] = '\0';
    }
    return (int)t.length;
}
