/* model_repr: Python's repr() of a double, for messages (see repr.h). */
#include "repr.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>


const char *model_repr(double v, char buf[32])
{
    char e[40], digits[20];
    int prec, nd = 0, exp10, decpt, i, n = 0;
    const char *q;

    if (isnan(v))
        return strcpy(buf, "nan");
    if (isinf(v))
        return strcpy(buf, v > 0 ? "inf" : "-inf");
    if (v == 0.0)
        return strcpy(buf, signbit(v) ? "-0.0" : "0.0");
    for (prec = 1; prec < 17; prec++) { /* the shortest that reads back */
        snprintf(e, sizeof e, "%.*e", prec - 1, v);
        if (strtod(e, NULL) == v)
            break;
    }
    snprintf(e, sizeof e, "%.*e", prec - 1, v);
    for (q = e; *q && *q != 'e' && *q != 'E'; q++)
        if (*q >= '0' && *q <= '9' && nd < (int)sizeof digits - 1)
            digits[nd++] = *q;
    digits[nd] = '\0';
    exp10 = atoi(q + 1);
    decpt = exp10 + 1; /* v = 0.d1d2... * 10^decpt */
    if (v < 0)
        buf[n++] = '-';
    if (decpt <= -4 || decpt > 16) { /* Python's 'r' format switches to an exponent there */
        buf[n++] = digits[0];
        if (nd > 1) {
            buf[n++] = '.';
            for (i = 1; i < nd; i++)
                buf[n++] = digits[i];
        }
        snprintf(buf + n, (size_t)(32 - n), "e%c%02d", exp10 < 0 ? '-' : '+', exp10 < 0 ? -exp10 : exp10);
    } else if (decpt <= 0) {
        buf[n++] = '0';
        buf[n++] = '.';
        for (i = 0; i < -decpt; i++)
            buf[n++] = '0';
        for (i = 0; i < nd; i++)
            buf[n++] = digits[i];
        buf[n] = '\0';
    } else {
        for (i = 0; i < decpt; i++)
            buf[n++] = i < nd ? digits[i] : '0';
        buf[n++] = '.';
        if (decpt >= nd)
            buf[n++] = '0';
        for (i = decpt; i < nd; i++)
            buf[n++] = digits[i];
        buf[n] = '\0';
    }
    return buf;
}
