/*
 * uavrig_ctrl: a linear uavrig controller (pole placement or LQR) as a self-contained C99 library.
 *
 * The law is the one the Python controller runs, sample by sample: an observer (current or
 * predictor form) on the measured outputs, an integrator on the position errors with conditional
 * anti-windup, state feedback about hover, and the mixer that turns the command [T, M] into the two
 * propeller thrusts, each clipped to 0..UAVRIG_CTRL_THRUST_MAX. A design with a latency model (the
 * `robust` presets) also keeps the motors' state and the commands in flight in its estimate.
 *
 * Fixed-size static memory, no allocation, no dependency beyond the C library. The numbers of one
 * design live in uavrig_ctrl_data.h, written by `uavrig export-c`. Build with -DUAVRIG_CTRL_FLOAT to
 * compute in float instead of double.
 *
 * Use:
 *     uavrig_ctrl c;
 *     uavrig_ctrl_init(&c);
 *     uavrig_ctrl_reset(&c, r);            // r = [x_ref, y_ref] in m
 *     every Ts seconds:
 *         uavrig_ctrl_set_reference(&c, r); // when the reference changes
 *         uavrig_ctrl_step(&c, y, motors);  // y = [x, y, theta, phi] (m, m, rad, rad) -> motors [N]
 */
#ifndef UAVRIG_CTRL_H
#define UAVRIG_CTRL_H

#ifdef UAVRIG_CTRL_FLOAT
typedef float uavrig_real;
#else
typedef double uavrig_real;
#endif

#define UAVRIG_CTRL_NX 8   /* state [x, y, theta, phi, xd, yd, thetad, phid] */
#define UAVRIG_CTRL_NY 4   /* measured outputs [x, y, theta, phi] */
#define UAVRIG_CTRL_NU 2   /* command [T, M] (N, N m) */
#define UAVRIG_CTRL_NI 2   /* integrator states (x and y position errors) */

/* UAVRIG_CTRL_NXI (the estimated states: 8, or more with a motor lag), UAVRIG_CTRL_NP (the commands in
 * flight kept: 2 per whole sample of delay, 0 without) and UAVRIG_CTRL_LATENCY (1 for a design with a
 * latency model), written by `uavrig export-c` for the design. */
#include "uavrig_ctrl_dims.h"

typedef struct {
    uavrig_real x_pred[UAVRIG_CTRL_NXI]; /* observer's one-step prediction, deviation from hover */
#if UAVRIG_CTRL_NP > 0
    uavrig_real past[UAVRIG_CTRL_NP];   /* commands in flight, newest first, deviation from hover */
#endif
    uavrig_real x_int[UAVRIG_CTRL_NI];  /* integrator state */
    uavrig_real r[UAVRIG_CTRL_NI];      /* position reference [x_ref, y_ref] (m, absolute) */
    int started;                        /* 0 until the first step initialised the estimate */
    /* Set by each step, for logging: */
    uavrig_real u[UAVRIG_CTRL_NU];      /* command [T, M] before the motors' limits */
    uavrig_real motors[2];              /* propeller thrusts [T_l, T_r] after clipping (N) */
    uavrig_real x_hat[UAVRIG_CTRL_NX];  /* state estimate used for u (absolute) */
    int saturated;                      /* 1 when a propeller command was outside 0..thrust_max */
    int integrating;                    /* 1 when the integrator advanced in this step */
} uavrig_ctrl;

/* Zero everything; the reference is the design's operating point. */
void uavrig_ctrl_init(uavrig_ctrl *c);

/* Start a run: clear the estimate and the integrator, set the reference r = [x_ref, y_ref]. */
void uavrig_ctrl_reset(uavrig_ctrl *c, const uavrig_real r[UAVRIG_CTRL_NI]);

/* Change the reference (takes effect at the next step). */
void uavrig_ctrl_set_reference(uavrig_ctrl *c, const uavrig_real r[UAVRIG_CTRL_NI]);

/* One sample: measured outputs y -> propeller thrusts motors = [T_l, T_r] (N), clipped to the
 * motors' range. c->u holds the command [T, M] it came from. */
void uavrig_ctrl_step(uavrig_ctrl *c, const uavrig_real y[UAVRIG_CTRL_NY], uavrig_real motors[2]);

/* The design's sample period [s] and motor limit [N]. */
double uavrig_ctrl_Ts(void);
double uavrig_ctrl_thrust_max(void);

#endif /* UAVRIG_CTRL_H */
