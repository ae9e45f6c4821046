/*
 * uavrig_nmpc: the uavrig NMPC's real-time iteration as a C library (CasADi-generated code + HPIPM).
 *
 * One call per sample does what the Python NMPC does on its direct path: the EKF update with the new
 * measurement, the QP prepared during the previous sample (HPIPM's OCP QP, C API), the plan's first
 * input (or, when the QP fails or the step overruns its budget, the previous plan's next input), the
 * EKF prediction with what the motors will give, and the shift and linearization of the next QP.
 *
 * Every size is fixed at export (uavrig_nmpc_data.h); the struct below holds every vector, and
 * uavrig_nmpc_init allocates HPIPM's structures once. uavrig_nmpc_step allocates nothing.
 *
 * Use:
 *     static uavrig_nmpc c;
 *     if (uavrig_nmpc_init(&c) != 0) { ... no memory ... }
 *     uavrig_nmpc_reset(&c);                       // before a run
 *     every Ts seconds:
 *         uavrig_nmpc_step(&c, y, r, u);           // y = [x, y, theta, phi], r = [x_ref, y_ref] -> u = [T, M]
 *     uavrig_nmpc_free(&c);
 *
 * The reference r is held over the horizon (the controller sees no preview), as the HIL link gives it.
 *
 * With the model's additions (the `robust` preset: motor lag, command and measurement delays, input
 * disturbances, the motor-rate penalty; UAVRIG_NMPC_AUGMENTED 1) the EKF's state holds the lagged
 * input, the disturbances and the commands in flight (UAVRIG_NMPC_NX of them), the QP starts from the
 * state predicted through those commands (x_0), and HPIPM takes the rate penalty's cross block S.
 */
#ifndef UAVRIG_NMPC_H
#define UAVRIG_NMPC_H

#include <stddef.h>

#include "uavrig_nmpc_data.h"

#define UAVRIG_NMPC_OK 0        /* the input is the new plan's */
#define UAVRIG_NMPC_FALLBACK 1  /* the QP failed or the feedback overran: the previous plan's next input */

typedef struct {
    /* set by every step, for logging */
    int status;                         /* UAVRIG_NMPC_OK or UAVRIG_NMPC_FALLBACK */
    int qp_status;                      /* HPIPM's return code of the last QP (0 success) */
    int qp_iterations;                  /* HPIPM's interior-point iterations, summed over the SQP iterations */
    int sqp_iterations;                 /* QPs solved in this step */
    int overrun;                        /* 1 when the feedback phase took longer than the budget */
    double cost;                        /* the applied plan's cost for this sample's reference */
    double step_s, feedback_s, qp_s;    /* wall time of the step, of its feedback phase, of the QPs [s] */
    double x_hat[UAVRIG_NMPC_NX];       /* the EKF's estimate after the update (the QP starts from its
                                           first NXQ entries, or with the additions from x_0) */
    double u[2];                        /* the input returned [T, M] */
} uavrig_nmpc_info;

typedef struct {
    /* the EKF's state between samples and after the update */
    double x_pred[UAVRIG_NMPC_NX], P_pred[UAVRIG_NMPC_NX * UAVRIG_NMPC_NX];
    double x_upd[UAVRIG_NMPC_NX], P_upd[UAVRIG_NMPC_NX * UAVRIG_NMPC_NX];
    double y[UAVRIG_NMPC_NY];
    double x_0[UAVRIG_NMPC_NXQ];        /* the QP's first state (with the additions: predicted through the
                                           commands in flight; else the estimate's first NXQ entries) */
    double d[2];                        /* the disturbance estimate the preparations take (offset-free) */
    /* the QP data prepared for the next sample, and the step bounds with x_0 fixed */
    double A[UAVRIG_NMPC_NNZ_A], g[UAVRIG_NMPC_NW], b[UAVRIG_NMPC_NB];
    double lbx[UAVRIG_NMPC_NW], ubx[UAVRIG_NMPC_NW], lb0[UAVRIG_NMPC_NW], ub0[UAVRIG_NMPC_NW];
    double W[2][UAVRIG_NMPC_NW];        /* the plan, double-buffered */
    double R[2][UAVRIG_NMPC_NR];        /* this sample's and the next sample's reference vectors */
    double dw[UAVRIG_NMPC_NW];          /* the QP's step */
    double w_sqp[UAVRIG_NMPC_NW];       /* SQP iterations: the plan after all but the last step */
    double ok[2];                       /* 0 and 1, the fallback flag as an input */
    double u_gen[2], cost_gen;          /* outputs of the generated step */
    double plan[UAVRIG_NMPC_NW];        /* the general path's applied plan */
    double u_motors[2];                 /* the general path's input for the EKF prediction (motors clipped) */
    double ab[UAVRIG_NMPC_N * UAVRIG_NMPC_NXQ * (UAVRIG_NMPC_NXQ + UAVRIG_NMPC_NV)]; /* A_k, B_k blocks */
    double tmp[UAVRIG_NMPC_NXQ + UAVRIG_NMPC_NV];
    /* the generated functions' work vectors */
    const double *arg[UAVRIG_NMPC_SZ_ARG];
    double *res[UAVRIG_NMPC_SZ_RES];
    long long iwork[UAVRIG_NMPC_SZ_IW];
    double work[UAVRIG_NMPC_SZ_W];
    int cur;                            /* which plan buffer holds the current plan */
    int started;                        /* 0 until the first step of a run */
    /* HPIPM's structures (made by uavrig_nmpc_init) */
    void *hpipm;
    size_t workspace_bytes;             /* what uavrig_nmpc_init allocated */
    uavrig_nmpc_info info;
} uavrig_nmpc;

/* Allocate HPIPM's structures (once) and reset; 0 on success, -1 when memory runs out. */
int uavrig_nmpc_init(uavrig_nmpc *c);

/* Start a run: forget the estimate and the plan (the next step starts from its measurement at rest). */
void uavrig_nmpc_reset(uavrig_nmpc *c);

/* One sample: measured outputs y = [x, y, theta, phi] (m, m, rad, rad) and the reference
 * r = [x_ref, y_ref] (m) -> the input u_out = [T, M] (N, N m); returns c->info.status. */
int uavrig_nmpc_step(uavrig_nmpc *c, const double y[UAVRIG_NMPC_NY], const double r[2], double u_out[2]);

/* Free what uavrig_nmpc_init allocated (the struct itself is the caller's). */
void uavrig_nmpc_free(uavrig_nmpc *c);

/* The export's sample period [s], the mixer's arm [m] and the motor limit [N]. */
double uavrig_nmpc_Ts(void);
double uavrig_nmpc_a1(void);
double uavrig_nmpc_thrust_max(void);

#endif /* UAVRIG_NMPC_H */
