/*
 * hil_controller.h: what hil_client.c runs, here the uavrig_ctrl library (a linear design).
 * The library computes in uavrig_real (double, or float with -DUAVRIG_CTRL_FLOAT), mixes with its
 * design's arm and clips the propellers itself.
 */
#ifndef HIL_CONTROLLER_H
#define HIL_CONTROLLER_H

#include <stdio.h>

#include "uavrig_ctrl.h"

#define HIL_CONTROLLER_NAME "uavrig_ctrl C"

static uavrig_ctrl hil_c;

/* The server's sample period [s] and mixer arm [m] from SETUP: warn when Ts is not the design's. */
static void hil_controller_setup(double Ts, double a1)
{
    (void)a1;
    if (Ts != uavrig_ctrl_Ts())
        fprintf(stderr, "warning: the server's Ts = %g s, this design's Ts = %g s\n", Ts, uavrig_ctrl_Ts());
}

static int hil_controller_init(void)
{
    uavrig_ctrl_init(&hil_c);
    return 0;
}

/* One sample: measured outputs y and reference r (the first sample of a run resets) -> propeller thrusts. */
static void hil_controller_step(int first, const double y[4], const double r[2], double motors[2])
{
    uavrig_real yy[4], rr[2], m[2];
    int i;
    for (i = 0; i < 4; ++i) yy[i] = (uavrig_real)y[i];
    for (i = 0; i < 2; ++i) rr[i] = (uavrig_real)r[i];
    if (first) uavrig_ctrl_reset(&hil_c, rr); else uavrig_ctrl_set_reference(&hil_c, rr);
    uavrig_ctrl_step(&hil_c, yy, m);
    motors[0] = (double)m[0];
    motors[1] = (double)m[1];
}

/* After the run (the samples answered). */
static void hil_controller_finish(long answered) { (void)answered; }

#endif /* HIL_CONTROLLER_H */
