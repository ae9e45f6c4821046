/*
 * main.c: a small example of the uavrig_nmpc library, and a replay tool.
 *
 * Reads one sample per line from standard input, "x_ref y_ref x y theta phi" (m, m, m, m, rad, rad;
 * blank lines and '#' lines skipped; a malformed line is named on stderr and ends the run with status 2),
 * runs one NMPC step per line and prints "T M status qp_iterations step_us" (N, N m, 0 ok / 1
 * fallback, HPIPM's iterations, the step's wall time in microseconds) with 17 significant digits.
 *
 *     ./example < samples.txt
 *
 * On a board, the loop body is the same: read the encoders, call uavrig_nmpc_step every Ts seconds,
 * mix [T, M] to the propellers and send them to the ESCs.
 */
#include <stdio.h>

#include "sample_line.h"
#include "uavrig_nmpc.h"

static uavrig_nmpc c; /* about a megabyte of vectors: static, not on the stack */

int main(void)
{
    double v[6], u[2];
    long k = 0, line = 0;
    int got;

    if (uavrig_nmpc_init(&c) != 0) {
        fprintf(stderr, "uavrig_nmpc_init: out of memory\n");
        return 1;
    }
    while ((got = uavrig_read_sample(stdin, "example", v, &line)) == 1) {
        uavrig_nmpc_step(&c, v + 2, v, u);
        printf("%.17g %.17g %d %d %.3f\n", u[0], u[1], c.info.status, c.info.qp_iterations, 1e6 * c.info.step_s);
        ++k;
    }
    if (got < 0) {
        uavrig_nmpc_free(&c);
        return 2; /* the malformed line is named on stderr; the samples before it were printed */
    }
    fprintf(stderr, "%ld samples, Ts = %g s; static_bytes %lu workspace_bytes %lu\n", k, uavrig_nmpc_Ts(),
            (unsigned long)sizeof c, (unsigned long)c.workspace_bytes);
    uavrig_nmpc_free(&c);
    return 0;
}
