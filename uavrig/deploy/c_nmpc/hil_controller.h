/*
 * hil_controller.h: what hil_client.c runs, here the uavrig_nmpc library (the NMPC's real-time
 * iteration). As `uavrig hil client`: the reference of the last MEASUREMENT held over the horizon,
 * the command [T, M] mixed to the propellers with the server's arm a1 and sent unclipped (the plant
 * side clips, as the motors do).
 */
#ifndef HIL_CONTROLLER_H
#define HIL_CONTROLLER_H

#include <stdio.h>

#include "uavrig_nmpc.h"

#define HIL_CONTROLLER_NAME "uavrig_nmpc C"

static uavrig_nmpc hil_c; /* its vectors are static, not on the stack */
static double hil_a1, hil_step_sum, hil_step_max;
static long hil_fallbacks;

/* The server's sample period [s] and mixer arm [m] from SETUP: warn when they are not the design's. */
static void hil_controller_setup(double Ts, double a1)
{
    hil_a1 = a1;
    if (Ts != uavrig_nmpc_Ts())
        fprintf(stderr, "warning: the server's Ts = %g s, this design's Ts = %g s\n", Ts, uavrig_nmpc_Ts());
    if (a1 != uavrig_nmpc_a1())
        fprintf(stderr, "warning: the server's rig has a1 = %g m, this design's %g m\n", a1, uavrig_nmpc_a1());
}

static int hil_controller_init(void) { return uavrig_nmpc_init(&hil_c); }

/* One sample: measured outputs y and reference r (the first sample of a run resets) -> propeller thrusts. */
static void hil_controller_step(int first, const double y[4], const double r[2], double motors[2])
{
    double u[2];
    if (first) uavrig_nmpc_reset(&hil_c);
    hil_fallbacks += uavrig_nmpc_step(&hil_c, y, r, u) != UAVRIG_NMPC_OK;
    hil_step_sum += hil_c.info.step_s;
    if (hil_c.info.step_s > hil_step_max) hil_step_max = hil_c.info.step_s;
    motors[0] = 0.5 * (u[0] - u[1] / hil_a1);
    motors[1] = 0.5 * (u[0] + u[1] / hil_a1);
}

/* After the run (the samples answered): the fallbacks and the step's timing; HPIPM's memory freed. */
static void hil_controller_finish(long answered)
{
    fprintf(stderr, "%ld fallbacks; NMPC step mean %.3f ms, max %.3f ms\n", hil_fallbacks,
            answered ? 1e3 * hil_step_sum / (double)answered : 0.0, 1e3 * hil_step_max);
    uavrig_nmpc_free(&hil_c);
}

#endif /* HIL_CONTROLLER_H */
