/* benchmarks/nmpc_qp_variants.py's C part: one OCP QP of uavrig.nmpc.direct's shim layout solved by HPIPM
   `reps` times with one variant of its formulation or options, timed here (CLOCK_MONOTONIC, the QP's data
   set on every repetition as the shim sets it). Compiled by the benchmark against the casadi wheel's HPIPM. */
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "hpipm_d_ocp_qp_dim.h"
#include "hpipm_d_ocp_qp.h"
#include "hpipm_d_ocp_qp_sol.h"
#include "hpipm_d_ocp_qp_ipm.h"
#include "hpipm_d_part_cond.h"

/* The variant: bmask[i] boxes state i at stages 1..N (x_0 stays fixed by equal bounds unless elim_x0, which
   takes x_0 out of the QP: b_0 += A_0 x_0, r_0 += S_0 x_0); N2 > 0 partially condenses the N stages into N2
   blocks (HPIPM's d_part_cond_qp); mode and opt/set as the shim (uavrig.nmpc.direct.option_arrays); io: -1 or
   square_root_alg, pred_corr, cond_pred_corr, split_step, lq_fact, iter_max. Returns seconds per solve. */
double qpv_solve(int N, int nx, int nu, int nnz, const int *a_map, const double *Qd, const double *Rm,
                 const double *S, const double *Anz, const double *g, const double *b, const double *lbx,
                 const double *ubx, const int *bmask, int elim_x0, int N2, int mode, const double *opt,
                 const int *set, const int *io, int reps, double *dw, int *iter, int *status) {
  int n = nx + nu, k, i, j, e, r, nb = 0;
  double *AB = calloc((size_t) N * nx * n, sizeof(double));
  for (e = 0; e < nnz; e++) if (a_map[e] >= 0) AB[a_map[e]] = Anz[e];
  int *nxs = malloc((N + 1) * sizeof(int)), *nus = malloc((N + 1) * sizeof(int));
  int *nbx = malloc((N + 1) * sizeof(int)), *nbu = malloc((N + 1) * sizeof(int)), *zeros = calloc(N + 1, sizeof(int));
  int *idx = malloc(nx * sizeof(int)), *idx0 = malloc(nx * sizeof(int)), *idxu = malloc(nu * sizeof(int));
  for (i = 0; i < nx; i++) { idx0[i] = i; if (bmask[i]) idx[nb++] = i; }
  for (i = 0; i < nu; i++) idxu[i] = i;
  for (k = 0; k <= N; k++) { nxs[k] = nx; nus[k] = k < N ? nu : 0; nbx[k] = k ? nb : nx; nbu[k] = nus[k]; }
  if (elim_x0) { nxs[0] = 0; nbx[0] = 0; }
  struct d_ocp_qp_dim dim; void *m_dim = malloc(d_ocp_qp_dim_memsize(N));
  d_ocp_qp_dim_create(N, &dim, m_dim);
  d_ocp_qp_dim_set_all(nxs, nus, nbx, nbu, zeros, zeros, &dim);
  struct d_ocp_qp qp; void *m_qp = malloc(d_ocp_qp_memsize(&dim));
  d_ocp_qp_create(&dim, &qp, m_qp); d_ocp_qp_set_all_zero(&qp);
  struct d_ocp_qp_sol sol; void *m_sol = malloc(d_ocp_qp_sol_memsize(&dim));
  d_ocp_qp_sol_create(&dim, &sol, m_sol);
  struct d_ocp_qp_dim dim2; struct d_ocp_qp qp2; struct d_ocp_qp_sol sol2;
  struct d_part_cond_qp_arg carg; struct d_part_cond_qp_ws cws;
  int *bs = NULL; void *m_dim2 = NULL, *m_qp2 = NULL, *m_sol2 = NULL, *m_carg = NULL, *m_cws = NULL;
  struct d_ocp_qp_dim *sd = &dim; struct d_ocp_qp *sq = &qp; struct d_ocp_qp_sol *ss = &sol;
  if (N2 > 0) {
    bs = malloc((N2 + 1) * sizeof(int));
    d_part_cond_qp_compute_block_size(N, N2, bs);
    m_dim2 = malloc(d_ocp_qp_dim_memsize(N2)); d_ocp_qp_dim_create(N2, &dim2, m_dim2);
    d_part_cond_qp_compute_dim(&dim, bs, &dim2);
    m_qp2 = malloc(d_ocp_qp_memsize(&dim2)); d_ocp_qp_create(&dim2, &qp2, m_qp2);
    m_sol2 = malloc(d_ocp_qp_sol_memsize(&dim2)); d_ocp_qp_sol_create(&dim2, &sol2, m_sol2);
    m_carg = malloc(d_part_cond_qp_arg_memsize(N2)); d_part_cond_qp_arg_create(N2, &carg, m_carg);
    d_part_cond_qp_arg_set_default(&carg);
    m_cws = malloc(d_part_cond_qp_ws_memsize(&dim, bs, &dim2, &carg));
    d_part_cond_qp_ws_create(&dim, bs, &dim2, &carg, &cws, m_cws);
    sd = &dim2; sq = &qp2; ss = &sol2;
  }
  struct d_ocp_qp_ipm_arg arg; void *m_arg = malloc(d_ocp_qp_ipm_arg_memsize(sd));
  d_ocp_qp_ipm_arg_create(sd, &arg, m_arg);
  d_ocp_qp_ipm_arg_set_default((enum hpipm_mode) mode, &arg);
  {
    double *dd[] = {&arg.mu0, &arg.alpha_min, &arg.res_g_max, &arg.res_b_max, &arg.res_d_max, &arg.res_m_max,
                    &arg.reg_prim, &arg.lam_min, &arg.t_min};
    int *nn[] = {&arg.iter_max, &arg.stat_max, &arg.pred_corr, &arg.cond_pred_corr, &arg.itref_pred_max,
                 &arg.itref_corr_max, &arg.lq_fact, &arg.warm_start, &arg.abs_form, &arg.comp_dual_sol_eq,
                 &arg.comp_res_exit};
    int nd = (int) (sizeof dd / sizeof dd[0]), ni = (int) (sizeof nn / sizeof nn[0]);
    for (i = 0; i < nd; i++) if (set[i]) *dd[i] = opt[i];
    for (i = 0; i < ni; i++) if (set[nd + i]) *nn[i] = (int) opt[nd + i];
  }
  if (io[0] >= 0) arg.square_root_alg = io[0];
  if (io[1] >= 0) arg.pred_corr = io[1];
  if (io[2] >= 0) arg.cond_pred_corr = io[2];
  if (io[3] >= 0) arg.split_step = io[3];
  if (io[4] >= 0) arg.lq_fact = io[4];
  if (io[5] >= 0) arg.iter_max = io[5];
  struct d_ocp_qp_ipm_ws ws; void *m_ws = malloc(d_ocp_qp_ipm_ws_memsize(sd, &arg));
  d_ocp_qp_ipm_ws_create(sd, &arg, &ws, m_ws);
  double *Q = calloc((size_t) nx * nx, sizeof(double)), *t = malloc(n * sizeof(double));
  double *l = malloc(nx * sizeof(double)), *u = malloc(nx * sizeof(double));
  for (k = 0; k <= N; k++) {  /* the constant parts, once (as the shim) */
    if (elim_x0 && k == 0) { d_ocp_qp_set_R(k, (double *) Rm, &qp); d_ocp_qp_set_idxbu(k, idxu, &qp); continue; }
    memset(Q, 0, (size_t) nx * nx * sizeof(double));
    for (i = 0; i < nx; i++) Q[i * nx + i] = Qd[k * nx + i];
    d_ocp_qp_set_Q(k, Q, &qp);
    d_ocp_qp_set_idxbx(k, k ? idx : idx0, &qp);
    if (k < N) {
      d_ocp_qp_set_R(k, (double *) Rm, &qp); d_ocp_qp_set_idxbu(k, idxu, &qp);
      if (S) d_ocp_qp_set_S(k, (double *) S, &qp);
    }
  }
  struct timespec t0, t1;
  clock_gettime(CLOCK_MONOTONIC, &t0);
  for (r = 0; r < reps; r++) {
    for (k = 0; k <= N; k++) {
      const int o = k * n;
      const double *A = AB + (size_t) k * nx * n;
      if (k < N) {
        for (i = 0; i < nx; i++) t[i] = -b[k * nx + i];
        if (elim_x0 && k == 0) {
          for (i = 0; i < nx; i++) for (j = 0; j < nx; j++) t[i] += A[i + j * nx] * lbx[j];
        } else {
          d_ocp_qp_set_A(k, (double *) A, &qp);
        }
        d_ocp_qp_set_B(k, (double *) A + nx * nx, &qp);
        d_ocp_qp_set_b(k, t, &qp);
        for (i = 0; i < nu; i++) {
          t[i] = 0.5 * g[o + nx + i];
          if (elim_x0 && k == 0 && S) for (j = 0; j < nx; j++) t[i] += S[i + j * nu] * lbx[j];
        }
        d_ocp_qp_set_r(k, t, &qp);
        d_ocp_qp_set_lbu(k, (double *) lbx + o + nx, &qp);
        d_ocp_qp_set_ubu(k, (double *) ubx + o + nx, &qp);
      }
      if (elim_x0 && k == 0) continue;
      for (i = 0; i < nx; i++) t[i] = 0.5 * g[o + i];
      d_ocp_qp_set_q(k, t, &qp);
      if (k == 0) {
        d_ocp_qp_set_lbx(k, (double *) lbx, &qp); d_ocp_qp_set_ubx(k, (double *) ubx, &qp);
      } else {
        int m = 0;
        for (i = 0; i < nx; i++) if (bmask[i]) { l[m] = lbx[o + i]; u[m] = ubx[o + i]; m++; }
        d_ocp_qp_set_lbx(k, l, &qp); d_ocp_qp_set_ubx(k, u, &qp);
      }
    }
    if (N2 > 0) d_part_cond_qp_cond(&qp, &qp2, &carg, &cws);
    d_ocp_qp_ipm_solve(sq, ss, &arg, &ws);
    if (N2 > 0) d_part_cond_qp_expand_sol(&qp, &sol2, &sol, &carg, &cws);
  }
  clock_gettime(CLOCK_MONOTONIC, &t1);
  d_ocp_qp_ipm_get_status(&ws, status);
  d_ocp_qp_ipm_get_iter(&ws, iter);
  for (k = 0; k <= N; k++) {
    if (elim_x0 && k == 0) memcpy(dw, lbx, nx * sizeof(double));
    else d_ocp_qp_sol_get_x(k, &sol, dw + k * n);
    if (k < N) d_ocp_qp_sol_get_u(k, &sol, dw + k * n + nx);
  }
  free(AB); free(nxs); free(nus); free(nbx); free(nbu); free(zeros); free(idx); free(idx0); free(idxu);
  free(m_dim); free(m_qp); free(m_sol); free(m_arg); free(m_ws); free(Q); free(t); free(l); free(u);
  free(bs); free(m_dim2); free(m_qp2); free(m_sol2); free(m_carg); free(m_cws);
  return ((t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec)) / reps;
}
