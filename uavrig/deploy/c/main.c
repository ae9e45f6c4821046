/*
 * main.c: a small example of the uavrig_ctrl library, and a replay tool.
 *
 * Reads one sample per line from standard input, "x_ref y_ref x y theta phi" (m, m, m, m, rad, rad;
 * blank lines and '#' lines skipped; a malformed line is named on stderr and ends the run with status 2),
 * runs one controller step per line and prints "T M T_l T_r saturated" (N, N m, N, N, 0/1) with 17
 * significant digits. The first line also resets the controller with its reference.
 *
 *     ./example < samples.txt
 *
 * On a board, the loop body is the same: read the encoders, call uavrig_ctrl_step every Ts seconds,
 * send motors[] to the ESCs.
 */
#include <stdio.h>

#include "sample_line.h"
#include "uavrig_ctrl.h"

int main(void)
{
    uavrig_ctrl c;
    double v[6];
    uavrig_real r[2], y[4], motors[2];
    long k = 0, line = 0;
    int got;
    int i;

    uavrig_ctrl_init(&c);
    while ((got = uavrig_read_sample(stdin, "example", v, &line)) == 1) {
        for (i = 0; i < 2; ++i) r[i] = (uavrig_real)v[i];
        for (i = 0; i < 4; ++i) y[i] = (uavrig_real)v[2 + i];
        for (i = 0; i < 6; ++i)
            if (!isfinite((double)(i < 2 ? r[i] : y[i - 2]))) { /* a float build: beyond float's range */
                fprintf(stderr, "example: line %ld: number %d (%g) is beyond uavrig_real's range\n", line, i + 1, v[i]);
                return 2;
            }
        if (k == 0)
            uavrig_ctrl_reset(&c, r);
        else
            uavrig_ctrl_set_reference(&c, r);
        uavrig_ctrl_step(&c, y, motors);
        printf("%.17g %.17g %.17g %.17g %d\n", (double)c.u[0], (double)c.u[1], (double)motors[0],
               (double)motors[1], c.saturated);
        ++k;
    }
    if (got < 0)
        return 2; /* the malformed line is named on stderr; the samples before it were printed */
    fprintf(stderr, "%ld samples, Ts = %g s\n", k, uavrig_ctrl_Ts());
    return 0;
}
