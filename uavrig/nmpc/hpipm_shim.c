/* The HPIPM shim of uavrig.nmpc.direct: HPIPM's OCP QP structures and workspace created once, then one
   solve per call on the caller's buffers (compiled by uavrig.nmpc.cache against the casadi wheel's libhpipm). */
#include <stdlib.h>
#include <string.h>
#include "hpipm_d_ocp_qp_dim.h"
#include "hpipm_d_ocp_qp.h"
#include "hpipm_d_ocp_qp_sol.h"
#include "hpipm_d_ocp_qp_ipm.h"

typedef struct {
  int N, nx, nu, nnz;
  struct d_ocp_qp_dim dim; struct d_ocp_qp qp; struct d_ocp_qp_sol sol;
  struct d_ocp_qp_ipm_arg arg; struct d_ocp_qp_ipm_ws ws;
  void *m_dim, *m_qp, *m_sol, *m_arg, *m_ws;
  int *a_map; double *AB; double *tmp;
} shim_t;

/* HPIPM's options after the mode's defaults, as CasADi's interface sets them (the fields of the
   argument structure): opt[i] where set[i], in the order of uavrig.nmpc.direct.HPIPM_OPTIONS. */
static void set_options(struct d_ocp_qp_ipm_arg *a, const double *opt, const int *set) {
  double *d[] = {&a->mu0, &a->alpha_min, &a->res_g_max, &a->res_b_max, &a->res_d_max, &a->res_m_max,
                 &a->reg_prim, &a->lam_min, &a->t_min};
  int *n[] = {&a->iter_max, &a->stat_max, &a->pred_corr, &a->cond_pred_corr, &a->itref_pred_max,
              &a->itref_corr_max, &a->lq_fact, &a->warm_start, &a->abs_form, &a->comp_dual_sol_eq,
              &a->comp_res_exit};
  int i, nd = (int) (sizeof d / sizeof d[0]), nn = (int) (sizeof n / sizeof n[0]);
  for (i = 0; i < nd; i++) if (set[i]) *d[i] = opt[i];
  for (i = 0; i < nn; i++) if (set[nd + i]) *n[i] = (int) opt[nd + i];
}

/* a_map[e]: where nonzero e of the gap Jacobian goes in AB (stage k: A_k nx*nx, then B_k nx*nu,
   column-major), -1 for the -I entries. Qd: (N+1)*nx state weights (HPIPM's Q = H/2), Rm: nu*nu. */
void *uavrig_hpipm_create(int N, int nx, int nu, int nnz, const int *a_map, const double *Qd,
                          const double *Rm, int mode, const double *opt, const int *set) {
  shim_t *s = calloc(1, sizeof(shim_t));
  int k, i;
  if (!s) return NULL;
  int *nxs = malloc((N + 1) * sizeof(int)), *nus = malloc((N + 1) * sizeof(int));
  int *zeros = calloc(N + 1, sizeof(int));
  int *idx = malloc((nx + nu) * sizeof(int));
  double *Q = calloc(nx * nx, sizeof(double));
  s->N = N; s->nx = nx; s->nu = nu; s->nnz = nnz;
  for (k = 0; k <= N; k++) { nxs[k] = nx; nus[k] = k < N ? nu : 0; }
  s->m_dim = malloc(d_ocp_qp_dim_memsize(N));
  d_ocp_qp_dim_create(N, &s->dim, s->m_dim);
  d_ocp_qp_dim_set_all(nxs, nus, nxs, nus, zeros, zeros, &s->dim);
  s->m_qp = malloc(d_ocp_qp_memsize(&s->dim));
  d_ocp_qp_create(&s->dim, &s->qp, s->m_qp);
  d_ocp_qp_set_all_zero(&s->qp);
  s->m_sol = malloc(d_ocp_qp_sol_memsize(&s->dim));
  d_ocp_qp_sol_create(&s->dim, &s->sol, s->m_sol);
  s->m_arg = malloc(d_ocp_qp_ipm_arg_memsize(&s->dim));
  d_ocp_qp_ipm_arg_create(&s->dim, &s->arg, s->m_arg);
  d_ocp_qp_ipm_arg_set_default((enum hpipm_mode) mode, &s->arg);
  set_options(&s->arg, opt, set);
  s->m_ws = malloc(d_ocp_qp_ipm_ws_memsize(&s->dim, &s->arg));
  d_ocp_qp_ipm_ws_create(&s->dim, &s->arg, &s->ws, s->m_ws);
  for (i = 0; i < nx + nu; i++) idx[i] = i;
  for (k = 0; k <= N; k++) {
    memset(Q, 0, nx * nx * sizeof(double));
    for (i = 0; i < nx; i++) Q[i * nx + i] = Qd[k * nx + i];
    d_ocp_qp_set_Q(k, Q, &s->qp);
    d_ocp_qp_set_idxbx(k, idx, &s->qp);
    if (k < N) { d_ocp_qp_set_R(k, (double *) Rm, &s->qp); d_ocp_qp_set_idxbu(k, idx, &s->qp); }
  }
  s->a_map = malloc(nnz * sizeof(int)); memcpy(s->a_map, a_map, nnz * sizeof(int));
  s->AB = calloc(N * nx * (nx + nu), sizeof(double));
  s->tmp = malloc((nx + nu) * sizeof(double));
  free(nxs); free(nus); free(zeros); free(idx); free(Q);
  return s;
}

/* Everything uavrig_hpipm_create allocated (NULL: nothing). */
void uavrig_hpipm_free(void *p) {
  shim_t *s = p;
  if (!s) return;
  free(s->m_dim); free(s->m_qp); free(s->m_sol); free(s->m_arg); free(s->m_ws);
  free(s->a_map); free(s->AB); free(s->tmp); free(s);
}

/* One QP: A's nonzeros, g (nw), b (N nx: A dw = b), step bounds lbx/ubx (nw) -> dw (nw); status. */
int uavrig_hpipm_solve(void *p, const double *Anz, const double *g, const double *b,
                       const double *lbx, const double *ubx, double *dw, int *iter) {
  shim_t *s = p;
  int N = s->N, nx = s->nx, nu = s->nu, n = nx + nu, e, k, i, status;
  double *t = s->tmp;
  for (e = 0; e < s->nnz; e++) if (s->a_map[e] >= 0) s->AB[s->a_map[e]] = Anz[e];
  for (k = 0; k <= N; k++) {
    const int o = k * n;
    if (k < N) {
      d_ocp_qp_set_A(k, s->AB + k * nx * n, &s->qp);
      d_ocp_qp_set_B(k, s->AB + k * nx * n + nx * nx, &s->qp);
      for (i = 0; i < nx; i++) t[i] = -b[k * nx + i];
      d_ocp_qp_set_b(k, t, &s->qp);
      for (i = 0; i < nu; i++) t[i] = 0.5 * g[o + nx + i];
      d_ocp_qp_set_r(k, t, &s->qp);
      d_ocp_qp_set_lbu(k, (double *) lbx + o + nx, &s->qp);
      d_ocp_qp_set_ubu(k, (double *) ubx + o + nx, &s->qp);
    }
    for (i = 0; i < nx; i++) t[i] = 0.5 * g[o + i];
    d_ocp_qp_set_q(k, t, &s->qp);
    d_ocp_qp_set_lbx(k, (double *) lbx + o, &s->qp);
    d_ocp_qp_set_ubx(k, (double *) ubx + o, &s->qp);
  }
  if (s->arg.warm_start) {  /* the guess CasADi's interface gives without x0: zero */
    memset(t, 0, (nx + nu) * sizeof(double));
    for (k = 0; k <= N; k++) {
      d_ocp_qp_sol_set_x(k, t, &s->sol);
      if (k < N) d_ocp_qp_sol_set_u(k, t, &s->sol);
    }
  }
  d_ocp_qp_ipm_solve(&s->qp, &s->sol, &s->arg, &s->ws);
  d_ocp_qp_ipm_get_status(&s->ws, &status);
  d_ocp_qp_ipm_get_iter(&s->ws, iter);
  for (k = 0; k <= N; k++) {
    d_ocp_qp_sol_get_x(k, &s->sol, dw + k * n);
    if (k < N) d_ocp_qp_sol_get_u(k, &s->sol, dw + k * n + nx);
  }
  return status;
}

/* The stage cross blocks S (nu x nx, column-major; HPIPM's S of the cost's v' S x term) of stages 0..N-1,
   for a cost that couples the state and the input (the NMPC's motor-rate penalty); zero unless set. */
void uavrig_hpipm_set_S(void *p, const double *S) {
  shim_t *s = p;
  int k;
  for (k = 0; k < s->N; k++) d_ocp_qp_set_S(k, (double *) S, &s->qp);
}
