/*
 * uavrig_ctrl.c: the loop law of a linear uavrig design (see uavrig_ctrl.h). Every operation is the
 * one the Python controller does, in the same order, so a double build gives its commands to
 * round-off.
 */
#include "uavrig_ctrl.h"
#include "uavrig_ctrl_data.h"

#define NX UAVRIG_CTRL_NX
#define NXI UAVRIG_CTRL_NXI
#define NP UAVRIG_CTRL_NP
#define NY UAVRIG_CTRL_NY
#define NU UAVRIG_CTRL_NU
#define NI UAVRIG_CTRL_NI

double uavrig_ctrl_Ts(void) { return UAVRIG_CTRL_TS; }
double uavrig_ctrl_thrust_max(void) { return UAVRIG_CTRL_THRUST_MAX; }

void uavrig_ctrl_set_reference(uavrig_ctrl *c, const uavrig_real r[NI])
{
    int i;
    for (i = 0; i < NI; ++i) c->r[i] = r[i];
}

void uavrig_ctrl_reset(uavrig_ctrl *c, const uavrig_real r[NI])
{
    int i;
    for (i = 0; i < NXI; ++i) c->x_pred[i] = 0;
    for (i = 0; i < NX; ++i) c->x_hat[i] = X_E[i];
#if NP > 0
    for (i = 0; i < NP; ++i) c->past[i] = 0;
#endif
    for (i = 0; i < NI; ++i) c->x_int[i] = 0;
    for (i = 0; i < NU; ++i) c->u[i] = U_E[i];
    c->motors[0] = c->motors[1] = 0;
    c->started = 0;
    c->saturated = 0;
    c->integrating = 0;
    uavrig_ctrl_set_reference(c, r);
}

void uavrig_ctrl_init(uavrig_ctrl *c)
{
    uavrig_real r[NI];
    int i;
    for (i = 0; i < NI; ++i) r[i] = X_E[i];
    uavrig_ctrl_reset(c, r);
}

void uavrig_ctrl_step(uavrig_ctrl *c, const uavrig_real y[NY], uavrig_real motors[2])
{
    uavrig_real dy[NY], innov[NY], xh[NXI], z[NXI + NP + NI], m[2], mc[2], ua[NU], du_app[NU], next[NXI];
    uavrig_real acc;
    int i, j, sat, integrate;

    for (i = 0; i < NY; ++i) dy[i] = y[i] - Y_E[i];
    if (!c->started) {
        for (i = 0; i < NXI; ++i) c->x_pred[i] = 0;
#if UAVRIG_CTRL_OBSERVER_INIT_MEASUREMENT
        /* the outputs are the first NY states (C_d = [I 0]): the first estimate is the measurement */
        for (i = 0; i < NY; ++i) c->x_pred[i] = dy[i];
#endif
        c->started = 1;
    }
    /* innovation e = dy - C_d x_pred */
    for (i = 0; i < NY; ++i) {
        acc = 0;
        for (j = 0; j < NXI; ++j) acc += C_D[i][j] * c->x_pred[j];
        innov[i] = dy[i] - acc;
    }
    /* estimate xh = x_pred + M_current e (current form) or x_pred (predictor form) */
    for (i = 0; i < NXI; ++i) {
#if UAVRIG_CTRL_OBSERVER_CURRENT
        acc = 0;
        for (j = 0; j < NY; ++j) acc += M_CURRENT[i][j] * innov[j];
        xh[i] = c->x_pred[i] + acc;
#else
        xh[i] = c->x_pred[i];
#endif
    }
    /* u = u_e - K [xh; p; x_I] (p: the commands in flight, with a latency model) */
    for (i = 0; i < NXI; ++i) z[i] = xh[i];
#if NP > 0
    for (i = 0; i < NP; ++i) z[NXI + i] = c->past[i];
#endif
    for (i = 0; i < NI; ++i) z[NXI + NP + i] = c->x_int[i];
    for (i = 0; i < NU; ++i) {
        acc = 0;
        for (j = 0; j < NXI + NP + NI; ++j) acc += (-K[i][j]) * z[j];
        c->u[i] = U_E[i] + acc;
    }
    /* the mixer and the motors' limits: m = [(T - M/a1)/2, (T + M/a1)/2] clipped to 0..thrust_max */
    m[0] = (uavrig_real)0.5 * (c->u[0] - c->u[1] / A1);
    m[1] = (uavrig_real)0.5 * (c->u[0] + c->u[1] / A1);
    sat = 0;
    for (i = 0; i < 2; ++i) {
        /* a non-finite command (NaN) is not > 0: the motor gets 0 and the step counts as saturated */
        mc[i] = !(m[i] > 0) ? 0 : (m[i] > THRUST_MAX ? THRUST_MAX : m[i]);
        if (mc[i] != m[i]) sat = 1;
    }
    ua[0] = mc[0] + mc[1];
    ua[1] = (-A1) * mc[0] + A1 * mc[1];
    /* next prediction x_pred <- A_d x_pred + B_d (ua - u_e) [+ G_past p] + L e */
    for (i = 0; i < NU; ++i) du_app[i] = ua[i] - U_E[i];
    for (i = 0; i < NXI; ++i) {
        uavrig_real a = 0, b = 0, l = 0;
        for (j = 0; j < NXI; ++j) a += A_D[i][j] * c->x_pred[j];
        for (j = 0; j < NU; ++j) b += B_D[i][j] * du_app[j];
        for (j = 0; j < NY; ++j) l += L_GAIN[i][j] * innov[j];
#if NP > 0
        {
            uavrig_real g = 0;
            for (j = 0; j < NP; ++j) g += G_PAST[i][j] * c->past[j];
            next[i] = a + b + g + l;
        }
#else
        next[i] = a + b + l;
#endif
    }
#if UAVRIG_CTRL_LATENCY
    /* the present state x_hat = P_now [xh; p] + x_e (for logging) */
    for (i = 0; i < NX; ++i) {
        acc = 0;
        for (j = 0; j < NXI + NP; ++j) acc += P_NOW[i][j] * z[j];
        c->x_hat[i] = acc + X_E[i];
    }
#else
    for (i = 0; i < NX; ++i) c->x_hat[i] = xh[i] + X_E[i];
#endif
    for (i = 0; i < NXI; ++i) c->x_pred[i] = next[i];
#if NP > 0
    for (i = NP - 1; i >= NU; --i) c->past[i] = c->past[i - NU];
    for (i = 0; i < NU; ++i) c->past[i] = du_app[i];
#endif
    /* integrator x_I <- x_I + (r - x_e[:2]) - dy[:2], held while a motor saturates (conditional) */
    integrate = !(sat && UAVRIG_CTRL_ANTI_WINDUP_CONDITIONAL);
    if (integrate)
        for (i = 0; i < NI; ++i) c->x_int[i] = (c->x_int[i] + (c->r[i] - X_E[i])) - dy[i];
    c->saturated = sat;
    c->integrating = integrate;
    c->motors[0] = motors[0] = mc[0];
    c->motors[1] = motors[1] = mc[1];
}
