/*
 * uavrig_nmpc.c: the sample of the NMPC's real-time iteration (see uavrig_nmpc.h).
 *
 * The same sequence, on the same functions, as the Python NMPC's direct path (uavrig/nmpc/direct.py):
 *   first sample of a run: x = [y, 0] with the EKF's initial covariance (with the model's additions
 *     the lagged input and the commands in flight at hover, no disturbance, and the QP's first state
 *     predicted through those commands, "x0"), the plan held at x_0 with the hover input, its QP data
 *     prepared now ("prep"), x_0 fixed;
 *   later samples: "rti_in" (the EKF update with y, x_0 fixed in the QP prepared last sample);
 *   then the QP (HPIPM, C API; more SQP iterations re-prepare at the new plan, "prep"), and "rti_out"
 *   (the input, the EKF prediction, the shifted plan and the next sample's QP data; the first sample
 *   does this with the separate "predict" and "shift_prep", as the Python code does).
 * The generated functions and their argument lists come from uavrig_nmpc_fns.c / uavrig_nmpc_data.h.
 */
#include "uavrig_nmpc.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#ifndef UAVRIG_NMPC_NO_CLOCK
#include <time.h>
#endif

#include "hpipm_d_ocp_qp.h"
#include "hpipm_d_ocp_qp_dim.h"
#include "hpipm_d_ocp_qp_ipm.h"
#include "hpipm_d_ocp_qp_sol.h"
#include "uavrig_nmpc_fns.h"

#define N_ UAVRIG_NMPC_N
#define NXQ UAVRIG_NMPC_NXQ
#define NV UAVRIG_NMPC_NV

typedef struct {
    struct d_ocp_qp_dim dim;
    struct d_ocp_qp qp;
    struct d_ocp_qp_sol sol;
    struct d_ocp_qp_ipm_arg arg;
    struct d_ocp_qp_ipm_ws ws;
    void *mem;
} hpipm_t;

static double now_s(void)
{
#ifndef UAVRIG_NMPC_NO_CLOCK
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
#else
    return 0.0;
#endif
}

/* the memory of one HPIPM structure, 64-byte aligned inside one block */
static size_t align64(size_t n) { return (n + 63u) & ~(size_t)63u; }

int uavrig_nmpc_init(uavrig_nmpc *c)
{
    int nxs[N_ + 1], nus[N_ + 1], zeros[N_ + 1], idx[NXQ + NV];
    double Q[NXQ * NXQ];
    size_t s_dim, s_qp, s_sol, s_arg, s_ws;
    char *p;
    hpipm_t *h;
    int k, i;

    memset(c, 0, sizeof *c);
    h = calloc(1, sizeof *h);
    if (!h) return -1;
    for (k = 0; k <= N_; k++) { nxs[k] = NXQ; nus[k] = k < N_ ? NV : 0; zeros[k] = 0; }
    for (i = 0; i < NXQ + NV; i++) idx[i] = i;
    /* the dimensions first (their memory is needed to size the rest), then one block for the others */
    s_dim = align64((size_t)d_ocp_qp_dim_memsize(N_));
    p = malloc(s_dim);
    if (!p) { free(h); return -1; }
    d_ocp_qp_dim_create(N_, &h->dim, p);
    d_ocp_qp_dim_set_all(nxs, nus, nxs, nus, zeros, zeros, &h->dim);
    s_qp = align64((size_t)d_ocp_qp_memsize(&h->dim));
    s_sol = align64((size_t)d_ocp_qp_sol_memsize(&h->dim));
    s_arg = align64((size_t)d_ocp_qp_ipm_arg_memsize(&h->dim));
    {
        /* the workspace's size depends on the options: set them on a scratch argument first */
        void *scratch = malloc(s_arg);
        if (!scratch) { free(p); free(h); return -1; }
        d_ocp_qp_ipm_arg_create(&h->dim, &h->arg, scratch);
        d_ocp_qp_ipm_arg_set_default((enum hpipm_mode)UAVRIG_NMPC_HPIPM_MODE, &h->arg);
        UAVRIG_NMPC_HPIPM_OPTIONS(h->arg);
        s_ws = align64((size_t)d_ocp_qp_ipm_ws_memsize(&h->dim, &h->arg));
        free(scratch);
    }
    free(p);
    h->mem = malloc(64 + s_dim + s_qp + s_sol + s_arg + s_ws);
    if (!h->mem) { free(h); return -1; }
    p = (char *)h->mem + (64 - ((size_t)h->mem & 63u)) % 64;
    d_ocp_qp_dim_create(N_, &h->dim, p);
    d_ocp_qp_dim_set_all(nxs, nus, nxs, nus, zeros, zeros, &h->dim);
    p += s_dim;
    d_ocp_qp_create(&h->dim, &h->qp, p);
    p += s_qp;
    d_ocp_qp_set_all_zero(&h->qp);
    d_ocp_qp_sol_create(&h->dim, &h->sol, p);
    p += s_sol;
    d_ocp_qp_ipm_arg_create(&h->dim, &h->arg, p);
    p += s_arg;
    d_ocp_qp_ipm_arg_set_default((enum hpipm_mode)UAVRIG_NMPC_HPIPM_MODE, &h->arg);
    UAVRIG_NMPC_HPIPM_OPTIONS(h->arg);
    d_ocp_qp_ipm_ws_create(&h->dim, &h->arg, &h->ws, p);
    /* the constant parts of the QP: the weights (HPIPM's Q, R are H / 2) and which variables are bounded */
    for (k = 0; k <= N_; k++) {
        memset(Q, 0, sizeof Q);
        for (i = 0; i < NXQ; i++) Q[i * NXQ + i] = UAVRIG_NMPC_QDIAG[k * NXQ + i];
        d_ocp_qp_set_Q(k, Q, &h->qp);
        d_ocp_qp_set_idxbx(k, idx, &h->qp);
        if (k < N_) {
            d_ocp_qp_set_R(k, (double *)UAVRIG_NMPC_RMAT, &h->qp);
#if UAVRIG_NMPC_HAS_S
            d_ocp_qp_set_S(k, (double *)UAVRIG_NMPC_SMAT, &h->qp); /* the motor-rate penalty's cross block */
#endif
            d_ocp_qp_set_idxbu(k, idx, &h->qp);
        }
    }
    c->hpipm = h;
    c->workspace_bytes = sizeof *h + 64 + s_dim + s_qp + s_sol + s_arg + s_ws;
    c->ok[1] = 1.0;
    uavrig_nmpc_reset(c);
    return 0;
}

void uavrig_nmpc_free(uavrig_nmpc *c)
{
    hpipm_t *h = c->hpipm;
    if (!h) return;
    free(h->mem);
    free(h);
    c->hpipm = NULL;
}

void uavrig_nmpc_reset(uavrig_nmpc *c)
{
    c->started = 0;
    c->cur = 0;
    memset(&c->info, 0, sizeof c->info);
}

double uavrig_nmpc_Ts(void) { return UAVRIG_NMPC_TS; }
double uavrig_nmpc_a1(void) { return UAVRIG_NMPC_A1; }
double uavrig_nmpc_thrust_max(void) { return UAVRIG_NMPC_THRUST_MAX; }

/* One QP on c->A, g, b, lb0, ub0 -> c->dw; HPIPM's status. */
static int solve_qp(uavrig_nmpc *c, int *iter)
{
    hpipm_t *h = c->hpipm;
    const int n = NXQ + NV;
    double *t = c->tmp;
    int e, k, i, status = 0;

    for (e = 0; e < UAVRIG_NMPC_NNZ_A; e++)
        if (UAVRIG_NMPC_A_MAP[e] >= 0) c->ab[UAVRIG_NMPC_A_MAP[e]] = c->A[e];
    for (k = 0; k <= N_; k++) {
        const int o = k * n;
        if (k < N_) {
            d_ocp_qp_set_A(k, c->ab + k * NXQ * n, &h->qp);
            d_ocp_qp_set_B(k, c->ab + k * NXQ * n + NXQ * NXQ, &h->qp);
            for (i = 0; i < NXQ; i++) t[i] = -c->b[k * NXQ + i];
            d_ocp_qp_set_b(k, t, &h->qp);
            for (i = 0; i < NV; i++) t[i] = 0.5 * c->g[o + NXQ + i];
            d_ocp_qp_set_r(k, t, &h->qp);
            d_ocp_qp_set_lbu(k, c->lb0 + o + NXQ, &h->qp);
            d_ocp_qp_set_ubu(k, c->ub0 + o + NXQ, &h->qp);
        }
        for (i = 0; i < NXQ; i++) t[i] = 0.5 * c->g[o + i];
        d_ocp_qp_set_q(k, t, &h->qp);
        d_ocp_qp_set_lbx(k, c->lb0 + o, &h->qp);
        d_ocp_qp_set_ubx(k, c->ub0 + o, &h->qp);
    }
    if (h->arg.warm_start) { /* the guess CasADi's interface gives: zero */
        memset(t, 0, sizeof c->tmp);
        for (k = 0; k <= N_; k++) {
            d_ocp_qp_sol_set_x(k, t, &h->sol);
            if (k < N_) d_ocp_qp_sol_set_u(k, t, &h->sol);
        }
    }
    d_ocp_qp_ipm_solve(&h->qp, &h->sol, &h->arg, &h->ws);
    d_ocp_qp_ipm_get_status(&h->ws, &status);
    d_ocp_qp_ipm_get_iter(&h->ws, iter);
    for (k = 0; k <= N_; k++) {
        d_ocp_qp_sol_get_x(k, &h->sol, c->dw + k * n);
        if (k < N_) d_ocp_qp_sol_get_u(k, &h->sol, c->dw + k * n + NXQ);
    }
    return status;
}

static int step_is_finite(const uavrig_nmpc *c)
{
    double s = 0.0;
    int i;
    for (i = 0; i < UAVRIG_NMPC_NW; i++) s += c->dw[i] * c->dw[i];
    return isfinite(s);
}

/* the disturbance estimate in x (the EKF's state) into c->d, the preparations' input (offset-free) */
static void disturbance_from(uavrig_nmpc *c, const double *x)
{
#if UAVRIG_NMPC_HAS_D
    c->d[0] = x[UAVRIG_NMPC_D_INDEX];
    c->d[1] = x[UAVRIG_NMPC_D_INDEX + 1];
#else
    (void)x;
    c->d[0] = c->d[1] = 0.0;
#endif
}

/* the first sample of a run: the estimate from y at rest, the plan held there, its QP data now */
static void first_sample(uavrig_nmpc *c, const double y[UAVRIG_NMPC_NY])
{
    double *W = c->W[0];
    int i, k;

    for (i = 0; i < UAVRIG_NMPC_NX; i++) c->x_upd[i] = i < UAVRIG_NMPC_NY ? y[i] : UAVRIG_NMPC_X_INIT[i];
    memset(c->P_upd, 0, sizeof c->P_upd);
    for (i = 0; i < UAVRIG_NMPC_NX; i++) c->P_upd[i * UAVRIG_NMPC_NX + i] = UAVRIG_NMPC_P0[i];
#if UAVRIG_NMPC_AUGMENTED
    UAVRIG_NMPC_CALL_X0(c);
#else
    for (i = 0; i < NXQ; i++) c->x_0[i] = c->x_upd[i];
#endif
    disturbance_from(c, c->x_upd); /* the update's estimate, as the general path's preparation takes it */
    for (k = 0; k <= N_; k++) {
        for (i = 0; i < NXQ; i++) W[k * (NXQ + NV) + i] = c->x_0[i];
        if (k < N_)
            for (i = 0; i < NV; i++) W[k * (NXQ + NV) + NXQ + i] = UAVRIG_NMPC_V_HOVER[i];
    }
    c->cur = 0;
    UAVRIG_NMPC_CALL_PREP(c, W, c->R[0]);
}

/* the step bounds of the prepared QP with x_0 fixed to the QP's first state (the general path's fix_x0) */
static void fix_x0(uavrig_nmpc *c, const double *w)
{
#if UAVRIG_NMPC_AUGMENTED
    const double *x0 = c->x_0;
#else
    const double *x0 = c->x_upd; /* the estimate (x_0 is set on a run's first sample only) */
#endif
    int i;
    for (i = 0; i < UAVRIG_NMPC_NW; i++) {
        c->lb0[i] = i < NXQ ? x0[i] - w[i] : c->lbx[i];
        c->ub0[i] = i < NXQ ? x0[i] - w[i] : c->ubx[i];
    }
}

static double clip(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }

/* The end of a run's first sample, as the Python NMPC's general path does it: the input from the
 * plan, the EKF prediction with what the motors give, the shift and the next QP, as separate
 * functions in the same order and with the same operations as the Python code. */
static void finish_general(uavrig_nmpc *c, const double *plan, int cur)
{
    const double a1 = UAVRIG_NMPC_A1, tmax = UAVRIG_NMPC_THRUST_MAX;
    double v[2], left, right, lc, rc;
    int i;

    for (i = 0; i < 2; i++) v[i] = clip(plan[NXQ + i], UAVRIG_NMPC_V_LO[i], UAVRIG_NMPC_V_HI[i]);
    /* the 2x2 products as numpy's (OpenBLAS's) dgemv forms them on the Python side: one fused
       multiply-add, so the first sample is the same to the bit */
    for (i = 0; i < 2; i++) c->u_gen[i] = fma(UAVRIG_NMPC_G[2 * i], v[0], UAVRIG_NMPC_G[2 * i + 1] * v[1]);
    /* coords.clip_motors: mixed to the motors, each clipped to 0..thrust_max, mixed back */
    left = 0.5 * (c->u_gen[0] - c->u_gen[1] / a1);
    right = 0.5 * (c->u_gen[0] + c->u_gen[1] / a1);
    lc = left < 0.0 ? 0.0 : (left > tmax ? tmax : left);
    rc = right < 0.0 ? 0.0 : (right > tmax ? tmax : right);
    c->u_motors[0] = lc + rc;
    c->u_motors[1] = fma(-a1, lc, a1 * rc);
    UAVRIG_NMPC_CALL_PREDICT(c);
    disturbance_from(c, c->x_pred); /* the next preparation takes the prediction's */
    UAVRIG_NMPC_CALL_SHIFT_PREP(c, plan, c->R[cur], c->R[1 - cur], c->W[1 - cur]);
}

int uavrig_nmpc_step(uavrig_nmpc *c, const double y[UAVRIG_NMPC_NY], const double r[2], double u_out[2])
{
    uavrig_nmpc_info *info = &c->info;
    const double t_start = now_s();
    double t0, t_fb;
    const double *w_base;
    int i, it, failed = 0, iter, qp_iter = 0, ok, cur, status = 0, general = 0;

    for (i = 0; i < UAVRIG_NMPC_NY; i++) c->y[i] = y[i];
    if (!c->started) {
        for (i = 0; i < UAVRIG_NMPC_NR; i++) c->R[0][i] = r[i % 2];
        first_sample(c, y);
        c->started = 1;
        general = 1;
        fix_x0(c, c->W[0]);
    } else {
        UAVRIG_NMPC_CALL_RTI_IN(c, c->W[c->cur]);
    }
    cur = c->cur;
    w_base = c->W[cur];
    t0 = now_s();
    for (it = 0; it < UAVRIG_NMPC_SQP_ITERATIONS; it++) {
        if (it) { /* the plan after the previous step, the QP prepared there, x_0 fixed */
            if (it == 1) memcpy(c->w_sqp, c->W[cur], sizeof c->w_sqp);
            for (i = 0; i < UAVRIG_NMPC_NW; i++) c->w_sqp[i] += c->dw[i];
            if (!general) disturbance_from(c, c->x_pred); /* the one this sample's QP was prepared with */
            UAVRIG_NMPC_CALL_PREP(c, c->w_sqp, c->R[cur]);
            fix_x0(c, c->w_sqp);
            w_base = c->w_sqp;
        }
        status = solve_qp(c, &iter);
        qp_iter += iter;
        if (status != 0 || !step_is_finite(c)) { failed = 1; it++; break; }
        if (UAVRIG_NMPC_SQP_ITERATIONS > 1) {
            double m = 0.0;
            for (i = 0; i < UAVRIG_NMPC_NW; i++) m = fabs(c->dw[i]) > m ? fabs(c->dw[i]) : m;
            if (m < UAVRIG_NMPC_SQP_TOL) { it++; break; }
        }
    }
    info->qp_s = now_s() - t0;
    info->sqp_iterations = it;
    t_fb = now_s() - t_start;
    info->overrun = t_fb > UAVRIG_NMPC_BUDGET_S;
    ok = !(failed || info->overrun);
    if (!ok) w_base = c->W[cur]; /* the fallback: the previous plan, shifted */
    for (i = 0; i < UAVRIG_NMPC_NR; i++) c->R[1 - cur][i] = r[i % 2];
    if (general) {
        for (i = 0; i < UAVRIG_NMPC_NW; i++) c->plan[i] = ok ? w_base[i] + c->dw[i] : w_base[i];
        finish_general(c, c->plan, cur);
    } else {
        UAVRIG_NMPC_CALL_RTI_OUT(c, w_base, ok, c->R[cur], c->R[1 - cur], c->W[1 - cur]);
    }
    c->cur = 1 - cur;
    info->status = ok ? UAVRIG_NMPC_OK : UAVRIG_NMPC_FALLBACK;
    info->qp_status = status;
    info->qp_iterations = qp_iter;
    info->cost = c->cost_gen;
    info->feedback_s = t_fb;
    memcpy(info->x_hat, c->x_upd, sizeof info->x_hat);
    u_out[0] = info->u[0] = c->u_gen[0];
    u_out[1] = info->u[1] = c->u_gen[1];
    info->step_s = now_s() - t_start;
    return info->status;
}
