/*
 * Batch setter/getter for an acados OCP solver (acados v0.2.x C API), used by
 * a_star_mpc_planner/trackers/acados_backend.py and compiled into each cached solver.
 *
 * One C call per solve instead of ~450 ctypes calls (the stock Python wrapper re-sets
 * argtypes and queries dims on every set/get, ~5-10 us each). Uses only the generic
 * acados_c interface; the model-specific parameter setter is passed in as a pointer.
 */
#include <math.h>
#include <string.h>

#include "acados_c/ocp_nlp_interface.h"

typedef int (*update_params_t)(void *capsule, int stage, double *p, int np);
/* a casadi-generated function (the discrete dynamics x_{k+1} = phi(x_k, u_k, p_k)) */
typedef int (*casadi_fun_t)(const double **arg, double **res, int *iw, double *w, void *mem);

#define SHIM_MAX_DIM 4096
#define SHIM_MAX_WORK 4096   /* casadi work vector sizes the defect check can provide */

/* x0 -> stage 0 bounds; params (N+1, np); lbu/ubu (N, nu); lbx/ubx (N, nbx) for stages 1..N
 * (values of the structural idxbx); X (N+1, nx), U (N, nu) initial guess when set_guess;
 * duals: 0 keep, 1 shift one stage, 2 zero. */
int shim_load(void *config_, void *dims_, void *in_, void *out_, void *capsule,
              update_params_t update_params, int N, int nx, int nu, int np, int nbx,
              const double *x0, double *P, const double *lbu, const double *ubu,
              const double *lbx, const double *ubx, const double *X, const double *U,
              int set_guess, int duals)
{
    ocp_nlp_config *config = config_;
    ocp_nlp_dims *dims = dims_;
    ocp_nlp_in *in = in_;
    ocp_nlp_out *out = out_;
    int k;
    ocp_nlp_constraints_model_set(config, dims, in, 0, "lbx", (void *) x0);
    ocp_nlp_constraints_model_set(config, dims, in, 0, "ubx", (void *) x0);
    for (k = 0; k <= N; k++)
    {
        if (np > 0)
            update_params(capsule, k, P + k * np, np);
        if (k < N)
        {
            ocp_nlp_constraints_model_set(config, dims, in, k, "lbu", (void *) (lbu + k * nu));
            ocp_nlp_constraints_model_set(config, dims, in, k, "ubu", (void *) (ubu + k * nu));
        }
        if (k >= 1 && nbx > 0)
        {
            ocp_nlp_constraints_model_set(config, dims, in, k, "lbx", (void *) (lbx + (k - 1) * nbx));
            ocp_nlp_constraints_model_set(config, dims, in, k, "ubx", (void *) (ubx + (k - 1) * nbx));
        }
    }
    if (set_guess)
    {
        for (k = 0; k <= N; k++)
        {
            ocp_nlp_out_set(config, dims, out, k, "x", (void *) (X + k * nx));
            if (k < N)
                ocp_nlp_out_set(config, dims, out, k, "u", (void *) (U + k * nu));
        }
    }
    double buf[SHIM_MAX_DIM];
    if (duals == 1)
    {
        for (k = 0; k < N - 1; k++)          /* pi_k <- pi_{k+1} */
        {
            ocp_nlp_out_get(config, dims, out, k + 1, "pi", buf);
            ocp_nlp_out_set(config, dims, out, k, "pi", buf);
        }
        for (k = 1; k < N - 1; k++)          /* lam_k <- lam_{k+1} where sizes agree */
        {
            int n_this = ocp_nlp_dims_get_from_attr(config, dims, out, k, "lam");
            int n_next = ocp_nlp_dims_get_from_attr(config, dims, out, k + 1, "lam");
            if (n_this == n_next && n_this <= SHIM_MAX_DIM)
            {
                ocp_nlp_out_get(config, dims, out, k + 1, "lam", buf);
                ocp_nlp_out_set(config, dims, out, k, "lam", buf);
            }
        }
    }
    else if (duals == 2)
    {
        memset(buf, 0, sizeof(buf));
        for (k = 0; k <= N; k++)
        {
            if (k < N)
                ocp_nlp_out_set(config, dims, out, k, "pi", buf);
            int n = ocp_nlp_dims_get_from_attr(config, dims, out, k, "lam");
            if (n <= SHIM_MAX_DIM)
                ocp_nlp_out_set(config, dims, out, k, "lam", buf);
        }
    }
    return 0;
}

/* rti_phase, qp_warm_start < 0: leave that option alone. Returns the acados status. */
int shim_solve(void *config_, void *opts, void *solver, void *in, void *out, int rti_phase,
               int qp_warm_start)
{
    ocp_nlp_config *config = config_;
    if (rti_phase >= 0)
        ocp_nlp_solver_opts_set(config, opts, "rti_phase", &rti_phase);
    if (qp_warm_start >= 0)
        ocp_nlp_solver_opts_set(config, opts, "qp_warm_start", &qp_warm_start);
    return ocp_nlp_solve(solver, in, out);
}

/* max_k |x_{k+1} - phi(x_k, u_k, p_k)|; phi needs at most SHIM_MAX_WORK iw and w entries */
static double defect(casadi_fun_t phi, int N, int nx, int nu, int np, const double *X,
                     const double *U, const double *P)
{
    int iw[SHIM_MAX_WORK];
    double w[SHIM_MAX_WORK], next[SHIM_MAX_DIM], worst = 0.0;
    int k, i;
    for (k = 0; k < N; k++)
    {
        const double *arg[3] = {X + k * nx, U + k * nu, P + k * np};
        double *res[1] = {next};
        phi(arg, res, iw, w, NULL);
        for (i = 0; i < nx; i++)
        {
            double gap = fabs(X[(k + 1) * nx + i] - next[i]);
            if (!(gap <= worst))             /* also takes a NaN */
                worst = gap;
        }
    }
    return worst;
}

/* X (N+1, nx), U (N, nu); P (N+1, np) the parameters, for phi (NULL: no defect);
 * info: [sqp_iter, qp_status, qp_iter, res_stat, res_eq, res_ineq, res_comp, time_tot,
 * time_lin, time_qp, time_reg, n_nonfinite, cost, defect] (14 values; defect NAN when not
 * evaluated) */
void shim_get(void *config_, void *dims_, void *solver_, void *in_, void *out_, int N, int nx,
              int nu, double *X, double *U, double *info, int eval_residuals,
              casadi_fun_t phi, int np, const double *P)
{
    ocp_nlp_config *config = config_;
    ocp_nlp_dims *dims = dims_;
    ocp_nlp_solver *solver = solver_;
    ocp_nlp_out *out = out_;
    int k, i, bad = 0;
    for (k = 0; k <= N; k++)
    {
        ocp_nlp_out_get(config, dims, out, k, "x", X + k * nx);
        if (k < N)
            ocp_nlp_out_get(config, dims, out, k, "u", U + k * nu);
    }
    for (i = 0; i < (N + 1) * nx; i++)
        bad += !isfinite(X[i]);
    for (i = 0; i < N * nu; i++)
        bad += !isfinite(U[i]);
    int iv = 0;
    ocp_nlp_get(config, solver, "sqp_iter", &iv);
    info[0] = iv;
    iv = -1;
    ocp_nlp_get(config, solver, "qp_status", &iv);
    info[1] = iv;
    iv = -1;
    ocp_nlp_get(config, solver, "qp_iter", &iv);
    info[2] = iv;
    if (eval_residuals)
        ocp_nlp_eval_residuals(solver, in_, out_);
    ocp_nlp_get(config, solver, "res_stat", info + 3);
    ocp_nlp_get(config, solver, "res_eq", info + 4);
    ocp_nlp_get(config, solver, "res_ineq", info + 5);
    ocp_nlp_get(config, solver, "res_comp", info + 6);
    ocp_nlp_get(config, solver, "time_tot", info + 7);
    ocp_nlp_get(config, solver, "time_lin", info + 8);
    ocp_nlp_get(config, solver, "time_qp", info + 9);
    ocp_nlp_get(config, solver, "time_reg", info + 10);
    info[11] = bad;
    info[12] = NAN;
    info[13] = NAN;
    if (bad == 0)
    {
        ocp_nlp_eval_cost(solver, in_, out_);
        ocp_nlp_get(config, solver, "cost_value", info + 12);
        if (phi != NULL && nx <= SHIM_MAX_DIM)
            info[13] = defect(phi, N, nx, nu, np, X, U, P);
    }
}
