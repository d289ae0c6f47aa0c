/*
 * edsm_qp._native: the whole SafetyFilter call of the exact path in compiled code.
 *
 * The mathematics is that of edsm_qp/qp/rows.py (rows_reference; eval_rows below is its
 * "c_eval_rows" path), edsm_qp/qp/problem.py (normalise; prepare below is its "c_prepare"
 * path) and edsm_qp/qp/projection.py (finish), which stay the reference implementation; the
 * tests hold this file equal to them (tests/test_paths_qp.py by path, tests/test_native.py on
 * whole calls).  One call:
 *
 *   rows      n_i = Gr_i / |Gr_i|, b_i = target_i / |Gr_i| (|Gr_i| <= 1e-12: inactive row);
 *   clip      z0 = clip(r, zl, zu)  (fixed components have zl = zu);
 *   scale     sigma = max_i (b_i - n_i z0); at most the round-off floor: z0 is the answer
 *             ("shortcut");
 *   QP        in delta = (z - z0) / sigma:
 *                 min 1/2 sum_j w_j (delta_j - rt_j)^2 + sum_i phi(bt_i - n_i delta)
 *                 s.t. dl <= delta <= du,
 *             phi(t) = 1/2 rho_s max(t, 0)^2 + c max(t, 0): the projection QP of
 *             projection.py with its slacks eliminated (s_i = max(0, bt_i - n_i delta));
 *   finish    z = clip(z0 + sigma delta), slack / active / violated as projection.finish.
 *
 * The QP is solved with its slacks by a primal active-set method from a feasible start
 * (qp_solve below).  It answers only at a point whose multipliers are all >= -1e-11 (scaled)
 * and whose step is below 1e-11 in the normalised units: the KKT conditions of the strictly
 * convex QP, so the optimum up to round-off.  A call that does not get there within max_iter
 * iterations (or meets a breakdown, or non-finite data) returns CODE_DEFER / CODE_NONFINITE,
 * and Python solves it with DAQP or raises the input error.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* the return codes CODE_* and the shared tolerances (GRAD_EPS, ROUNDOFF, INACTIVE,
 * SOLVER_INF, TINY, KKT_TOL, REG): generated from edsm_qp/constants.py (see setup.py) */
#include "_constants.h"

#define C_FREE 0
#define C_LO 1
#define C_UP 2
#define C_FIX 3
#define R_DEAD 4 /* rs[i] bits: 1 = row in the working set, 2 = s_i >= 0 in it */

typedef struct {
    PyObject_HEAD
    int n, N;
    double *w;
    double w_max, rho_s, rho_1, slack_tol, active_tol, shortcut_tol;
    int max_iter;
    /* obstacles for the fused evaluation: kind 0 axis-aligned ellipsoids (C0, V, inv_a),
     * kind 1 static half-spaces h = n.x - off (unit normals n in C0, offsets in off) */
    int has_obs, kind, moving, mode; /* mode 0: cbf rows, 1: edsm rows with power xi */
    double gamma, power_inv;
    double *C0, *V, *inv_a, *off;
    /* per-call work */
    double *G, *b, *norm, *target, *Gr, *z0, *rn, *dl, *du, *delta, *pre, *t, *mu, *zl, *zu;
    double sigma, c; /* of the problem kept by prepare */
    double *q, *u, *S, *S0, *rhs, *tmp, *Q, *ell, *Y, *mu2, *res;
    int *cs, *rs, *on_idx, *free_idx;
} Work;

/* ---------------------------------------------------------------------------------------- */
/* small dense linear algebra (row-major, p x p)                                             */

static int chol(double *A, int p)
{
    for (int j = 0; j < p; j++) {
        double s = A[j * p + j];
        for (int k = 0; k < j; k++) s -= A[j * p + k] * A[j * p + k];
        if (!(s > 0.0)) return -1;
        double d = sqrt(s);
        A[j * p + j] = d;
        for (int i = j + 1; i < p; i++) {
            double v = A[i * p + j];
            for (int k = 0; k < j; k++) v -= A[i * p + k] * A[j * p + k];
            A[i * p + j] = v / d;
        }
    }
    return 0;
}

static void chol_solve(const double *L, int p, double *x)
{
    for (int i = 0; i < p; i++) {
        double v = x[i];
        for (int k = 0; k < i; k++) v -= L[i * p + k] * x[k];
        x[i] = v / L[i * p + i];
    }
    for (int i = p - 1; i >= 0; i--) {
        double v = x[i];
        for (int k = i + 1; k < p; k++) v -= L[k * p + i] * x[k];
        x[i] = v / L[i * p + i];
    }
}

/* ---------------------------------------------------------------------------------------- */
/* the normalised QP                                                                          */

/* Returns 0 (converged, W->delta holds the optimum) or -1 (not converged / breakdown).
 *
 * The primal active-set method (Nocedal and Wright, Numerical Optimization, 2nd ed.,
 * Algorithm 16.3) on y = [delta (n); s (N)], H = diag(w, rho_s), gradient
 * [w (delta - rt); rho_s s + c], constraints dl <= delta <= du, s >= 0,
 * n_i delta + s_i >= bt_i.  The start delta = 0, s_i = max(bt_i, 0) is feasible; the working
 * set holds the bounds the clipped reference sits on, s_i >= 0 where bt_i <= 0 and the row
 * where bt_i > 0.  Each iteration solves the working set's equality-constrained QP for the
 * step p, then either steps to the nearest blocking constraint (added to the set) or, at the
 * working set's optimum, drops the constraint of the most negative multiplier; with every
 * multiplier >= 0 the point meets the KKT conditions.
 *
 * The step's QP is solved in the free components of delta only: a row in the set with its
 * slack free ("slackened") fixes p_s = -n_i p_delta and adds rho_s n_i n_i^T to the Hessian
 * Q = diag(w_F) + ...; a row in the set with s_i = 0 ("hard") is the constraint n_i p = 0,
 * handled by the Schur complement A Q^-1 A^T (at most n of them unless degenerate); a slack
 * outside the set moves alone, p_s = -(s + c / rho_s).  So the systems are n x n, whatever
 * the number of rows. */
static int qp_solve(Work *W, double c, int *iters)
{
    const int n = W->n, N = W->N;
    const double *G = W->G, *b = W->b, *rn = W->rn, *dl = W->dl, *du = W->du, *w = W->w;
    const double rho_s = W->rho_s;
    double *d = W->delta, *s = W->t, *lam = W->mu, *grad = W->pre;
    double *pd = W->u, *ps = W->q; /* the step of delta (n) and of s (N) */
    double *Q = W->Q, *ell = W->ell, *Y = W->Y, *M = W->S, *M0 = W->S0, *rhs = W->rhs,
           *tmp = W->tmp;
    int *cs = W->cs, *rs = W->rs, *O = W->on_idx, *F = W->free_idx;
    double rmax = 0.0, wmin = rho_s;
    for (int j = 0; j < n; j++) {
        d[j] = 0.0;
        if (dl[j] == du[j]) { cs[j] = C_FIX; d[j] = dl[j]; }
        else if (rn[j] < dl[j]) cs[j] = C_LO;
        else if (rn[j] > du[j]) cs[j] = C_UP;
        else cs[j] = C_FREE;
        double a = fabs(rn[j]) * w[j];
        if (a > rmax && a < SOLVER_INF) rmax = a;
        if (w[j] < wmin) wmin = w[j];
    }
    for (int i = 0; i < N; i++) {
        if (!(b[i] > INACTIVE)) { rs[i] = R_DEAD; s[i] = 0.0; }
        else if (b[i] > 0.0) { rs[i] = 1; s[i] = b[i]; }
        else { rs[i] = 2; s[i] = 0.0; }
    }
    const double mtol = KKT_TOL * (1.0 + c + rmax);
    /* round-off of a step: the multipliers (~ c + rmax) divided by the weights */
    const double proff = 1e-14 * (c + rmax) / wmin;
    int at_min = 0; /* the last step was a full one: the point is the set's optimum */
    for (int it = 0; it < W->max_iter; it++) {
        *iters = it + 1;
        double ymax = 0.0;
        int nf = 0, nh = 0;
        for (int j = 0; j < n; j++) {
            grad[j] = w[j] * (d[j] - rn[j]);
            if (fabs(d[j]) > ymax) ymax = fabs(d[j]);
            if (cs[j] == C_FREE) F[nf++] = j;
        }
        /* Q = diag(w_F) + rho_s sum_slackened n n^T, ell = grad_F - sum_slackened gs n */
        for (int a = 0; a < nf; a++) {
            for (int e = 0; e < nf; e++) Q[a * nf + e] = 0.0;
            Q[a * nf + a] = w[F[a]];
            ell[a] = grad[F[a]];
        }
        for (int i = 0; i < N; i++) {
            if (rs[i] == R_DEAD) continue;
            if (s[i] > ymax) ymax = s[i];
            if (rs[i] == 3) O[nh++] = i;
            if (rs[i] != 1) continue;
            const double *gi = G + i * n;
            double gs = rho_s * s[i] + c;
            for (int a = 0; a < nf; a++) {
                double ga = gi[F[a]];
                ell[a] -= gs * ga;
                for (int e = 0; e <= a; e++) Q[a * nf + e] += rho_s * ga * gi[F[e]];
            }
        }
        for (int a = 0; a < nf; a++)
            for (int e = 0; e < a; e++) Q[e * nf + a] = Q[a * nf + e];
        if (nf && chol(Q, nf)) return -1;
        /* p = Q^-1 (A^T mu - ell), A Q^-1 A^T mu = A Q^-1 ell over the hard rows */
        for (int a = 0; a < nf; a++) tmp[a] = ell[a];
        if (nf) chol_solve(Q, nf, tmp); /* Q^-1 ell */
        for (int k = 0; k < nh; k++) {
            const double *gk = G + O[k] * n;
            double *y = Y + k * n;
            for (int a = 0; a < nf; a++) y[a] = gk[F[a]];
            if (nf) chol_solve(Q, nf, y);
        }
        double dmax = 0.0;
        for (int k = 0; k < nh; k++) {
            const double *gk = G + O[k] * n;
            double r0 = 0.0;
            for (int a = 0; a < nf; a++) r0 += gk[F[a]] * tmp[a];
            rhs[k] = r0;
            for (int l = 0; l <= k; l++) {
                const double *y = Y + l * n;
                double v = 0.0;
                for (int a = 0; a < nf; a++) v += gk[F[a]] * y[a];
                M0[k * nh + l] = M0[l * nh + k] = v;
            }
            if (M0[k * nh + k] > dmax) dmax = M0[k * nh + k];
        }
        for (int i = 0; i < N; i++) lam[i] = 0.0;
        if (nh) {
            double reg = REG * (1.0 + dmax);
            double *mu = W->mu2, *res = W->res;
            memcpy(M, M0, sizeof(double) * nh * nh);
            for (int k = 0; k < nh; k++) M[k * nh + k] += reg;
            if (chol(M, nh)) return -1;
            for (int k = 0; k < nh; k++) mu[k] = rhs[k];
            chol_solve(M, nh, mu);
            for (int k = 0; k < nh; k++) { /* one step of iterative refinement */
                double v = rhs[k];
                for (int l = 0; l < nh; l++) v -= M0[k * nh + l] * mu[l];
                res[k] = v;
            }
            chol_solve(M, nh, res);
            for (int k = 0; k < nh; k++) lam[O[k]] = mu[k] + res[k];
        }
        /* the step */
        double pmax = 0.0;
        for (int j = 0; j < n; j++) pd[j] = 0.0;
        for (int a = 0; a < nf; a++) {
            double v = -tmp[a];
            for (int k = 0; k < nh; k++) v += lam[O[k]] * Y[k * n + a];
            pd[F[a]] = v;
            if (fabs(v) > pmax) pmax = fabs(v);
        }
        for (int i = 0; i < N; i++) {
            ps[i] = 0.0;
            if (rs[i] == 1) { /* slackened: s follows the row */
                const double *gi = G + i * n;
                double v = 0.0;
                for (int a = 0; a < nf; a++) v -= gi[F[a]] * pd[F[a]];
                ps[i] = v;
                lam[i] = rho_s * (s[i] + v) + c;
            } else if (rs[i] == 0) {
                ps[i] = -(s[i] + c / rho_s);
            }
            if (fabs(ps[i]) > pmax) pmax = fabs(ps[i]);
        }
        if (!isfinite(pmax)) return -1;
        if (at_min || pmax <= KKT_TOL * (1.0 + ymax) + proff) {
            /* at the working set's optimum: the most negative multiplier */
            at_min = 0;
            double worst = -mtol;
            int kind = -1, idx = -1;
            for (int j = 0; j < n; j++) {
                if (cs[j] != C_LO && cs[j] != C_UP) continue;
                double v = grad[j];
                for (int i = 0; i < N; i++)
                    if (rs[i] == 1 || rs[i] == 3) v -= lam[i] * G[i * n + j];
                if (cs[j] == C_UP) v = -v;
                if (v < worst) { worst = v; kind = 0; idx = j; }
            }
            for (int i = 0; i < N; i++) {
                if (rs[i] != 3) continue; /* hard rows: the row's and the slack's multiplier */
                if (lam[i] < worst) { worst = lam[i]; kind = 1; idx = i; }
                double v = c - lam[i];
                if (v < worst) { worst = v; kind = 2; idx = i; }
            }
            if (kind < 0) { /* KKT */
                for (int j = 0; j < n; j++) {
                    if (d[j] < dl[j]) d[j] = dl[j];
                    if (d[j] > du[j]) d[j] = du[j];
                }
                return 0;
            }
            if (kind == 0) cs[idx] = C_FREE;
            else if (kind == 1) rs[idx] &= ~1;
            else rs[idx] &= ~2;
            continue;
        }
        /* step to the nearest blocking constraint */
        double alpha = 1.0;
        int kind = -1, idx = -1;
        for (int j = 0; j < n; j++) {
            if (cs[j] != C_FREE || pd[j] == 0.0) continue;
            double a = pd[j] < 0.0 ? (d[j] - dl[j]) / -pd[j] : (du[j] - d[j]) / pd[j];
            if (a < alpha) { alpha = a; kind = pd[j] < 0.0 ? 0 : 1; idx = j; }
        }
        for (int i = 0; i < N; i++) {
            if (rs[i] == R_DEAD) continue;
            if (!(rs[i] & 2) && ps[i] < 0.0) {
                double a = s[i] / -ps[i];
                if (a < alpha) { alpha = a; kind = 2; idx = i; }
            }
            if (!(rs[i] & 1)) {
                const double *gi = G + i * n;
                double rate = ps[i], r0 = s[i] - b[i];
                for (int j = 0; j < n; j++) { rate += gi[j] * pd[j]; r0 += gi[j] * d[j]; }
                if (rate < 0.0) {
                    double a = r0 / -rate;
                    if (a < alpha) { alpha = a; kind = 3; idx = i; }
                }
            }
        }
        if (alpha < 0.0) alpha = 0.0;
        for (int j = 0; j < n; j++) d[j] += alpha * pd[j];
        for (int i = 0; i < N; i++) s[i] += alpha * ps[i];
        switch (kind) {
        case 0: cs[idx] = C_LO; d[idx] = dl[idx]; break;
        case 1: cs[idx] = C_UP; d[idx] = du[idx]; break;
        case 2: rs[idx] |= 2; s[idx] = 0.0; break;
        case 3: rs[idx] |= 1; break;
        default: at_min = 1; break;
        }
    }
    return -1;
}

/* ---------------------------------------------------------------------------------------- */
/* one call: rows, normalisation, QP, finish                                                  */

/* Gr (N x n) raw gradients and target (N) in W->Gr / W->target; r, zl, zu (n).
 * out: value (n), slack (N); outb: active (N), violated (N). */
/* Rows, clip, scale and (unless the shortcut answers) the normalised problem, kept in W for
 * solve_and_finish / finish_delta.  Returns CODE_SHORTCUT (outputs written), CODE_NONFINITE or
 * CODE_SOLVE. */
static int prepare(Work *W, const double *r, const double *zl, const double *zu, double *value,
                   double *slack, unsigned char *active, unsigned char *violated,
                   double *scale_out)
{
    const int n = W->n, N = W->N;
    double *G = W->G, *b = W->b, *norm = W->norm, *z0 = W->z0;
    const double *Gr = W->Gr, *target = W->target;
    for (int i = 0; i < N; i++) {
        double s = 0.0;
        for (int j = 0; j < n; j++) s += Gr[i * n + j] * Gr[i * n + j];
        double nm = sqrt(s);
        /* a bound of +inf or NaN, or an infinite norm, is an overflow (Python raises) */
        if (!(target[i] < INFINITY) || !(nm < INFINITY)) return CODE_NONFINITE;
        norm[i] = nm;
        if (nm > GRAD_EPS) {
            b[i] = target[i] / nm;
            for (int j = 0; j < n; j++) G[i * n + j] = Gr[i * n + j] / nm;
        } else {
            b[i] = -INFINITY;
            for (int j = 0; j < n; j++) G[i * n + j] = Gr[i * n + j];
        }
    }
    double mag = 0.0;
    for (int j = 0; j < n; j++) {
        if (!(fabs(r[j]) < SOLVER_INF)) return CODE_NONFINITE; /* also NaN */
        W->zl[j] = zl[j];
        W->zu[j] = zu[j];
        double v = r[j];
        if (v < zl[j]) v = zl[j];
        if (v > zu[j]) v = zu[j];
        z0[j] = v;
        if (fabs(v) > mag) mag = fabs(v);
    }
    double sigma = -INFINITY, bstar = 0.0;
    double *gap = W->pre; /* reused: the QP recomputes pre */
    for (int i = 0; i < N; i++) {
        double s = 0.0;
        for (int j = 0; j < n; j++) s += G[i * n + j] * z0[j];
        gap[i] = b[i] - s;
        if (gap[i] > sigma) { sigma = gap[i]; bstar = b[i]; }
    }
    if (sigma == -INFINITY && N > 0) bstar = b[0];
    double tol = ROUNDOFF * (mag + fabs(bstar));
    double stol = W->shortcut_tol * mag;
    if (stol > tol) tol = stol;
    if (!(sigma > tol) || !isfinite(sigma)) {
        double scale = mag > TINY ? mag : TINY;
        double atol = W->active_tol * scale;
        for (int j = 0; j < n; j++) value[j] = z0[j];
        for (int i = 0; i < N; i++) {
            double g = gap[i];
            double sh = g > 0.0 ? g : 0.0;
            slack[i] = sh * norm[i];
            active[i] = g >= -atol;
            violated[i] = 0;
        }
        *scale_out = 1.0;
        return CODE_SHORTCUT;
    }
    const double inv = 1.0 / sigma;
    double *rn = W->rn, *dl = W->dl, *du = W->du;
    double out = -INFINITY;
    for (int j = 0; j < n; j++) {
        double lo = zl[j], hi = zu[j];
        dl[j] = isfinite(lo) ? fmax((lo - z0[j]) * inv, -SOLVER_INF) : lo;
        du[j] = isfinite(hi) ? fmin((hi - z0[j]) * inv, SOLVER_INF) : hi;
        double v = (r[j] - z0[j]) * inv;
        rn[j] = fmin(fmax(v, -SOLVER_INF), SOLVER_INF);
        double o1 = rn[j] - du[j], o2 = dl[j] - rn[j];
        if (o1 > out) out = o1;
        if (o2 > out) out = o2;
    }
    for (int i = 0; i < N; i++) b[i] = fmax(gap[i] * inv, -SOLVER_INF);
    W->c = 0.0;
    if (W->rho_1 > 0.0) {
        double o = W->w_max * out;
        W->c = W->rho_1 * (o > 1.0 ? o : 1.0);
    }
    W->sigma = sigma;
    *scale_out = sigma;
    return CODE_SOLVE;
}

/* The end of a call from the normalised solution d (n): z = clip(z0 + sigma clip(d)), slack,
 * active, violated (projection.finish).  CODE_DEFER for a non-finite d. */
static int finish_delta(Work *W, const double *d, double *value, double *slack,
                        unsigned char *active, unsigned char *violated)
{
    const int n = W->n, N = W->N;
    const double *G = W->G, *b = W->b, *norm = W->norm, *z0 = W->z0, *dl = W->dl,
                 *du = W->du, *zl = W->zl, *zu = W->zu;
    const double sigma = W->sigma;
    int any = 0;
    for (int j = 0; j < n; j++)
        if (!isfinite(d[j])) return CODE_DEFER;
    for (int j = 0; j < n; j++) {
        double v = d[j];
        if (v < dl[j]) v = dl[j];
        if (v > du[j]) v = du[j];
        v = v * sigma + z0[j];
        if (v < zl[j]) v = zl[j];
        if (v > zu[j]) v = zu[j];
        value[j] = v;
    }
    for (int i = 0; i < N; i++) {
        double s = 0.0;
        for (int j = 0; j < n; j++) s += G[i * n + j] * (value[j] - z0[j]);
        double g = b[i] * sigma - s;
        double sh = g > 0.0 ? g : 0.0;
        violated[i] = sh > W->slack_tol * sigma;
        any |= violated[i];
        active[i] = g / sigma >= -W->active_tol;
        slack[i] = sh * norm[i];
    }
    return any ? CODE_SLACK : CODE_SOLVED;
}

/* The normalised problem kept by prepare, solved by qp_solve, then finished. */
static int solve_and_finish(Work *W, double *value, double *slack, unsigned char *active,
                            unsigned char *violated, int *iters_out)
{
    *iters_out = 0;
    if (qp_solve(W, W->c, iters_out)) return CODE_DEFER;
    return finish_delta(W, W->delta, value, slack, active, violated);
}

static int call_core(Work *W, const double *r, const double *zl, const double *zu,
                     double *value, double *slack, unsigned char *active,
                     unsigned char *violated, double *scale_out, int *iters_out)
{
    *iters_out = 0;
    int code = prepare(W, r, zl, zu, value, slack, active, violated, scale_out);
    if (code != CODE_SOLVE) return code;
    return solve_and_finish(W, value, slack, active, violated, iters_out);
}

/* The normalised problem kept by prepare written into an OSQPCore's vectors (layout of
 * edsm_qp.qp.core.osqp_problem): Ax (each column j < n: the box entry, then n_i[j]),
 * q (-w rt, the anchor's -1, then c), l / u (box, then the rows' bounds), bounds clamped to
 * +-osqp_inf. */
static int load_osqp(Work *W, double *Ax, double *q, double *l, double *u, double inf)
{
    const int n = W->n, N = W->N;
    for (int j = 0; j < n; j++) {
        double *col = Ax + (size_t)j * (N + 1) + 1;
        for (int i = 0; i < N; i++) col[i] = W->G[i * n + j];
        l[j] = fmax(W->dl[j], -inf);
        u[j] = fmin(W->du[j], inf);
        q[j] = -W->w[j] * W->rn[j];
    }
    int reachable = 1;
    for (int i = 0; i < N; i++) {
        l[n + i] = fmax(W->b[i], -inf);
        if (W->rho_1 > 0.0) q[n + 1 + i] = W->c;
        /* as OSQPCore.rows_reachable: the largest G_i z over the (clamped) box */
        double sup = 0.0;
        for (int j = 0; j < n; j++) {
            double g = W->G[i * n + j];
            sup += fmax(g * l[j], g * u[j]);
        }
        if (sup < l[n + i]) reachable = 0;
    }
    return reachable;
}

/* the fused obstacle evaluation and rows (axis-aligned ellipsoids, SafetyFilter._data) */
static int eval_rows(Work *W, const double *x, const double *f, double t)
{
    const int n = W->n, N = W->N;
    double *Gr = W->Gr, *target = W->target;
    for (int i = 0; i < N; i++) {
        double H = -1.0, ht = 0.0, gf = 0.0;
        if (W->kind == 1) { /* half-space: h = n.x - off, grad n, dh/dt 0 */
            H = 0.0;
            for (int j = 0; j < n; j++) {
                int k = i * n + j;
                Gr[k] = W->C0[k];
                H += W->C0[k] * x[j];
                gf += W->C0[k] * f[j];
            }
            H -= W->off[i];
            if (!isfinite(H) || !isfinite(gf)) return -1; /* far out: Python's path */
        } else {
            for (int j = 0; j < n; j++) {
                int k = i * n + j;
                double cj = W->moving ? W->C0[k] + W->V[k] * t : W->C0[k];
                double s = (x[j] - cj) * W->inv_a[k];
                if (!(fabs(s) < 1e149)) return -1;
                H += s * s;
                double g = 2.0 * W->inv_a[k] * s;
                Gr[k] = g;
                if (W->moving) ht -= g * W->V[k];
                gf += g * f[j];
            }
        }
        double tg;
        if (W->mode == 1) {
            double hc = H > 0.0 ? H : 0.0;
            double xi = -expm1(-W->power_inv * log1p(hc));
            double e = xi * (gf + ht), cb = H * -W->gamma;
            tg = e < cb ? e : cb;
            if (isnan(e)) tg = e;
        } else {
            tg = H * -W->gamma;
        }
        target[i] = tg - ht;
    }
    return 0;
}

/* ---------------------------------------------------------------------------------------- */
/* Python glue                                                                                */

static int get_buf(PyObject *o, Py_buffer *v, Py_ssize_t nbytes, int writable, const char *name)
{
    if (PyObject_GetBuffer(o, v, writable ? (PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS)
                                          : PyBUF_C_CONTIGUOUS) < 0)
        return -1;
    if (v->len != nbytes) {
        PyErr_Format(PyExc_ValueError, "%s: expected %zd bytes, got %zd", name, nbytes, v->len);
        PyBuffer_Release(v);
        return -1;
    }
    return 0;
}

static void Work_dealloc(Work *W)
{
    double *ptrs[] = {W->w, W->C0, W->V, W->inv_a, W->off, W->G, W->b, W->norm, W->target, W->Gr,
                      W->z0, W->rn, W->dl, W->du, W->delta, W->zl, W->zu, W->pre, W->t, W->mu, W->q,
                      W->u, W->S, W->S0, W->rhs, W->tmp, W->Q, W->ell, W->Y,
                      W->mu2, W->res};
    for (size_t k = 0; k < sizeof(ptrs) / sizeof(ptrs[0]); k++) free(ptrs[k]);
    free(W->cs);
    free(W->rs);
    free(W->on_idx);
    free(W->free_idx);
    Py_TYPE(W)->tp_free((PyObject *)W);
}

static int Work_init(Work *W, PyObject *args, PyObject *kwds)
{
    static char *kwlist[] = {"n", "N", "weights", "rho_s", "rho_1", "slack_tol", "active_tol",
                             "shortcut_tol", "max_iter", NULL};
    int n, N, max_iter;
    PyObject *wobj;
    double rho_s, rho_1, slack_tol, active_tol, shortcut_tol;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "iiOdddddi", kwlist, &n, &N, &wobj, &rho_s,
                                     &rho_1, &slack_tol, &active_tol, &shortcut_tol, &max_iter))
        return -1;
    if (n < 1 || N < 1 || max_iter < 1) {
        PyErr_SetString(PyExc_ValueError, "n, N and max_iter must be >= 1");
        return -1;
    }
    Py_buffer wb;
    if (get_buf(wobj, &wb, (Py_ssize_t)sizeof(double) * n, 0, "weights")) return -1;
    W->n = n;
    W->N = N;
    W->w = malloc(sizeof(double) * n);
    memcpy(W->w, wb.buf, sizeof(double) * n);
    PyBuffer_Release(&wb);
    W->w_max = 0.0;
    for (int j = 0; j < n; j++)
        if (W->w[j] > W->w_max) W->w_max = W->w[j];
    W->rho_s = rho_s;
    W->rho_1 = rho_1;
    W->slack_tol = slack_tol;
    W->active_tol = active_tol;
    W->shortcut_tol = shortcut_tol;
    W->max_iter = max_iter;
    size_t nN = (size_t)n * N, m = (size_t)(N > n ? N : n);
#define ALLOC(field, count) W->field = calloc((count), sizeof(*W->field))
    ALLOC(G, nN); ALLOC(b, N); ALLOC(norm, N); ALLOC(target, N); ALLOC(Gr, nN);
    ALLOC(z0, n); ALLOC(zl, n); ALLOC(zu, n); ALLOC(rn, n); ALLOC(dl, n); ALLOC(du, n); ALLOC(delta, n);
    ALLOC(pre, m); ALLOC(t, N); ALLOC(mu, N); ALLOC(q, N); ALLOC(u, n);
    ALLOC(S, (size_t)N * N); ALLOC(S0, (size_t)N * N); ALLOC(rhs, m); ALLOC(tmp, m);
    ALLOC(cs, n); ALLOC(rs, N); ALLOC(on_idx, N); ALLOC(free_idx, n);
    ALLOC(Q, (size_t)n * n); ALLOC(ell, n); ALLOC(Y, nN); ALLOC(mu2, N); ALLOC(res, N);
#undef ALLOC
    if (!W->G || !W->b || !W->norm || !W->target || !W->Gr || !W->z0 || !W->rn || !W->dl ||
        !W->du || !W->delta || !W->zl || !W->zu || !W->pre || !W->t || !W->mu || !W->q || !W->u || !W->S ||
        !W->S0 || !W->rhs || !W->tmp || !W->cs || !W->rs || !W->on_idx || !W->free_idx ||
        !W->Q || !W->ell || !W->Y || !W->mu2 || !W->res) {
        PyErr_NoMemory();
        return -1;
    }
    return 0;
}

/* Copy the buffer o (nb bytes) into *dst, allocated on first use: 0, or -1 with an
 * exception. */
static int copy_in(PyObject *o, double **dst, Py_ssize_t nb, const char *name)
{
    Py_buffer b;
    if (get_buf(o, &b, nb, 0, name)) return -1;
    if (!*dst) *dst = malloc(nb ? (size_t)nb : 1);
    if (!*dst) {
        PyBuffer_Release(&b);
        PyErr_NoMemory();
        return -1;
    }
    memcpy(*dst, b.buf, (size_t)nb);
    PyBuffer_Release(&b);
    return 0;
}

/* set_obstacles(C0, V, inv_a, moving, gamma, mode, power_inv): axis-aligned ellipsoids */
static PyObject *Work_set_obstacles(Work *W, PyObject *args)
{
    PyObject *c0, *v, *ia;
    int moving, mode;
    double gamma, power_inv;
    if (!PyArg_ParseTuple(args, "OOOpdid", &c0, &v, &ia, &moving, &gamma, &mode, &power_inv))
        return NULL;
    Py_ssize_t nb = (Py_ssize_t)sizeof(double) * W->n * W->N;
    W->has_obs = 0; /* until every array is in */
    if (copy_in(c0, &W->C0, nb, "C0") || copy_in(v, &W->V, nb, "V")
        || copy_in(ia, &W->inv_a, nb, "inv_a"))
        return NULL;
    W->has_obs = 1;
    W->kind = 0;
    W->moving = moving;
    W->gamma = gamma;
    W->mode = mode;
    W->power_inv = power_inv;
    Py_RETURN_NONE;
}

/* set_halfspaces(normals (N, n), offsets (N), gamma, mode, power_inv): static half-spaces
 * h = n.x - offset */
static PyObject *Work_set_halfspaces(Work *W, PyObject *args)
{
    PyObject *nrm, *off;
    int mode;
    double gamma, power_inv;
    if (!PyArg_ParseTuple(args, "OOdid", &nrm, &off, &gamma, &mode, &power_inv)) return NULL;
    Py_ssize_t d = (Py_ssize_t)sizeof(double);
    W->has_obs = 0; /* until every array is in */
    if (copy_in(nrm, &W->C0, d * W->n * W->N, "normals")
        || copy_in(off, &W->off, d * W->N, "offsets"))
        return NULL;
    W->has_obs = 1;
    W->kind = 1;
    W->moving = 0;
    W->gamma = gamma;
    W->mode = mode;
    W->power_inv = power_inv;
    Py_RETURN_NONE;
}

/* the shared end of call / call_rows: r, zl, zu, out (n + N doubles), outb (2N bytes) */
static PyObject *finish_call(Work *W, PyObject *const *args)
{
    const int n = W->n, N = W->N;
    Py_buffer br, bl, bu, bo, bb;
    Py_ssize_t nb = (Py_ssize_t)sizeof(double) * n;
    if (get_buf(args[0], &br, nb, 0, "r")) return NULL;
    if (get_buf(args[1], &bl, nb, 0, "zl")) goto e1;
    if (get_buf(args[2], &bu, nb, 0, "zu")) goto e2;
    if (get_buf(args[3], &bo, (Py_ssize_t)sizeof(double) * (n + N), 1, "out")) goto e3;
    if (get_buf(args[4], &bb, (Py_ssize_t)2 * N, 1, "outb")) goto e4;
    double *o = bo.buf;
    unsigned char *ob = bb.buf;
    double scale = 1.0;
    int iters = 0;
    int code = call_core(W, br.buf, bl.buf, bu.buf, o, o + n, ob, ob + N, &scale, &iters);
    PyBuffer_Release(&bb);
    PyBuffer_Release(&bo);
    PyBuffer_Release(&bu);
    PyBuffer_Release(&bl);
    PyBuffer_Release(&br);
    return Py_BuildValue("iid", code, iters, scale);
e4:
    PyBuffer_Release(&bo);
e3:
    PyBuffer_Release(&bu);
e2:
    PyBuffer_Release(&bl);
e1:
    PyBuffer_Release(&br);
    return NULL;
}

/* Rows from Python: Gr (N x n) and target (N) copied into W.  0, or -1 with an exception. */
static int load_rows(Work *W, PyObject *const *args)
{
    Py_buffer bg, bt;
    if (get_buf(args[0], &bg, (Py_ssize_t)sizeof(double) * W->n * W->N, 0, "Gr")) return -1;
    if (get_buf(args[1], &bt, (Py_ssize_t)sizeof(double) * W->N, 0, "target")) {
        PyBuffer_Release(&bg);
        return -1;
    }
    memcpy(W->Gr, bg.buf, sizeof(double) * W->n * W->N);
    memcpy(W->target, bt.buf, sizeof(double) * W->N);
    PyBuffer_Release(&bt);
    PyBuffer_Release(&bg);
    return 0;
}

/* Rows of the obstacles of set_obstacles at (x, f, t) = args[0..2].  0; 1 where they are not
 * finite (CODE_NONFINITE); -1 with an exception. */
static int load_fused(Work *W, PyObject *const *args)
{
    if (!W->has_obs) {
        PyErr_SetString(PyExc_RuntimeError, "set_obstacles() or set_halfspaces() first");
        return -1;
    }
    Py_buffer bx, bf;
    Py_ssize_t nb = (Py_ssize_t)sizeof(double) * W->n;
    double t = PyFloat_AsDouble(args[2]);
    if (t == -1.0 && PyErr_Occurred()) return -1;
    if (get_buf(args[0], &bx, nb, 0, "x")) return -1;
    if (get_buf(args[1], &bf, nb, 0, "f")) { PyBuffer_Release(&bx); return -1; }
    int bad = eval_rows(W, bx.buf, bf.buf, t);
    PyBuffer_Release(&bf);
    PyBuffer_Release(&bx);
    return bad ? 1 : 0;
}

/* rows(x, f, t, Gr, target) -> code: the fused rows alone (eval_rows), copied into Gr (N x n)
 * and target (N); 0, or CODE_NONFINITE where eval_rows hands the call back to Python.  Not on
 * any call path: tests/test_paths_qp.py holds it equal to the Python rows by name. */
static PyObject *Work_rows(Work *W, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 5) {
        PyErr_SetString(PyExc_TypeError, "rows(x, f, t, Gr, target)");
        return NULL;
    }
    int got = load_fused(W, args);
    if (got < 0) return NULL;
    if (got) return PyLong_FromLong(CODE_NONFINITE);
    Py_buffer bg, bt;
    if (get_buf(args[3], &bg, (Py_ssize_t)sizeof(double) * W->n * W->N, 1, "Gr")) return NULL;
    if (get_buf(args[4], &bt, (Py_ssize_t)sizeof(double) * W->N, 1, "target")) {
        PyBuffer_Release(&bg);
        return NULL;
    }
    memcpy(bg.buf, W->Gr, sizeof(double) * W->n * W->N);
    memcpy(bt.buf, W->target, sizeof(double) * W->N);
    PyBuffer_Release(&bt);
    PyBuffer_Release(&bg);
    return PyLong_FromLong(0);
}

/* call(x, f, t, r, zl, zu, out, outb): fused evaluation of the obstacles set by
 * set_obstacles, rows, QP, finish.  Returns (code, iterations, scale). */
static PyObject *Work_call(Work *W, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 8) {
        PyErr_SetString(PyExc_TypeError, "call(x, f, t, r, zl, zu, out, outb)");
        return NULL;
    }
    int got = load_fused(W, args);
    if (got < 0) return NULL;
    if (got) return Py_BuildValue("iid", CODE_NONFINITE, 0, 1.0);
    return finish_call(W, args + 3);
}

/* call_rows(Gr, target, r, zl, zu, out, outb): rows given (any obstacle), QP, finish. */
static PyObject *Work_call_rows(Work *W, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "call_rows(Gr, target, r, zl, zu, out, outb)");
        return NULL;
    }
    if (load_rows(W, args)) return NULL;
    return finish_call(W, args + 2);
}

/* batch(Gr (K,N,n), target (K,N), R, ZL, ZU (K,n), out (K,n+N), outb (K,2N),
 *       codes (K) int32, iters (K) int32, scales (K)): call_rows for K states. */
static PyObject *Work_batch(Work *W, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 10) {
        PyErr_SetString(PyExc_TypeError,
                        "batch(Gr, target, R, ZL, ZU, out, outb, codes, iters, scales)");
        return NULL;
    }
    const int n = W->n, N = W->N;
    Py_buffer bs[10];
    int got = 0;
    Py_buffer probe;
    if (PyObject_GetBuffer(args[9], &probe, PyBUF_C_CONTIGUOUS) < 0) return NULL;
    Py_ssize_t K = probe.len / (Py_ssize_t)sizeof(double);
    PyBuffer_Release(&probe);
    Py_ssize_t sizes[10] = {K * N * n * 8, K * N * 8, K * n * 8, K * n * 8, K * n * 8,
                            K * (n + N) * 8, K * 2 * N, K * 4, K * 4, K * 8};
    const char *names[10] = {"Gr", "target", "R", "ZL", "ZU", "out", "outb", "codes", "iters",
                             "scales"};
    for (; got < 10; got++)
        if (get_buf(args[got], &bs[got], sizes[got], got >= 5, names[got])) break;
    if (got < 10) {
        for (int k = 0; k < got; k++) PyBuffer_Release(&bs[k]);
        return NULL;
    }
    const double *Gr = bs[0].buf, *tg = bs[1].buf, *R = bs[2].buf, *ZL = bs[3].buf,
                 *ZU = bs[4].buf;
    double *out = bs[5].buf, *scales = bs[9].buf;
    unsigned char *outb = bs[6].buf;
    int *codes = bs[7].buf, *iters = bs[8].buf;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t k = 0; k < K; k++) {
        memcpy(W->Gr, Gr + k * N * n, sizeof(double) * N * n);
        memcpy(W->target, tg + k * N, sizeof(double) * N);
        double *o = out + k * (n + N);
        unsigned char *ob = outb + k * 2 * N;
        codes[k] = call_core(W, R + k * n, ZL + k * n, ZU + k * n, o, o + n, ob, ob + N,
                             scales + k, iters + k);
    }
    Py_END_ALLOW_THREADS
    for (int k = 0; k < 10; k++) PyBuffer_Release(&bs[k]);
    Py_RETURN_NONE;
}

/* The OSQP half: prepare_osqp(x, f, t, r, zl, zu, out, outb, Ax, q, l, u, inf) (obstacles of
 * set_obstacles) or prepare_osqp_rows(Gr, target, r, zl, zu, out, outb, Ax, q, l, u, inf):
 * rows, scale, and the normalised problem loaded into an OSQPCore's vectors.  Returns
 * (code, scale, reachable): code SHORTCUT (outputs written), NONFINITE, or SOLVE (solve with
 * OSQP, then finish(x, out, outb) or solve_stored(out, outb)); reachable is False when some
 * row cannot be met anywhere in the box (the hard QP is infeasible). */
static PyObject *prepare_osqp_tail(Work *W, PyObject *const *args)
{
    const int n = W->n, N = W->N;
    double inf = PyFloat_AsDouble(args[9]);
    if (inf == -1.0 && PyErr_Occurred()) return NULL;
    Py_buffer bs[9];
    const Py_ssize_t d = (Py_ssize_t)sizeof(double);
    Py_ssize_t sizes[9] = {d * n, d * n, d * n, d * (n + N), (Py_ssize_t)2 * N,
                           d * ((Py_ssize_t)n * (N + 1) + 2 * N + 1), d * (n + N + 1),
                           d * (n + 2 * N + 1), d * (n + 2 * N + 1)};
    const char *names[9] = {"r", "zl", "zu", "out", "outb", "Ax", "q", "l", "u"};
    int got = 0;
    for (; got < 9; got++)
        if (get_buf(args[got], &bs[got], sizes[got], got >= 3, names[got])) break;
    if (got < 9) {
        for (int i = 0; i < got; i++) PyBuffer_Release(&bs[i]);
        return NULL;
    }
    double *o = bs[3].buf, scale = 1.0;
    unsigned char *ob = bs[4].buf;
    int code = prepare(W, bs[0].buf, bs[1].buf, bs[2].buf, o, o + n, ob, ob + N, &scale);
    int reachable = 0;
    if (code == CODE_SOLVE)
        reachable = load_osqp(W, bs[5].buf, bs[6].buf, bs[7].buf, bs[8].buf, inf);
    for (int i = 0; i < 9; i++) PyBuffer_Release(&bs[i]);
    return Py_BuildValue("idO", code, scale, reachable ? Py_True : Py_False);
}

static PyObject *Work_prepare_osqp(Work *W, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 13) {
        PyErr_SetString(PyExc_TypeError,
                        "prepare_osqp(x, f, t, r, zl, zu, out, outb, Ax, q, l, u, inf)");
        return NULL;
    }
    int got = load_fused(W, args);
    if (got < 0) return NULL;
    if (got) return Py_BuildValue("idO", CODE_NONFINITE, 1.0, Py_False);
    return prepare_osqp_tail(W, args + 3);
}

static PyObject *Work_prepare_osqp_rows(Work *W, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 12) {
        PyErr_SetString(PyExc_TypeError,
                        "prepare_osqp_rows(Gr, target, r, zl, zu, out, outb, Ax, q, l, u, inf)");
        return NULL;
    }
    if (load_rows(W, args)) return NULL;
    return prepare_osqp_tail(W, args + 2);
}

/* finish(x, out, outb) -> code: the end of the call from OSQP's solution x (its first n
 * entries), for the problem the last prepare kept. */
static PyObject *Work_finish(Work *W, PyObject *const *args, Py_ssize_t nargs)
{
    const int n = W->n, N = W->N;
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "finish(x, out, outb)");
        return NULL;
    }
    Py_buffer bx, bo, bb;
    if (PyObject_GetBuffer(args[0], &bx, PyBUF_C_CONTIGUOUS) < 0) return NULL;
    if (bx.len < (Py_ssize_t)sizeof(double) * n) {
        PyBuffer_Release(&bx);
        PyErr_SetString(PyExc_ValueError, "x: too short");
        return NULL;
    }
    if (get_buf(args[1], &bo, (Py_ssize_t)sizeof(double) * (n + N), 1, "out")) {
        PyBuffer_Release(&bx);
        return NULL;
    }
    if (get_buf(args[2], &bb, (Py_ssize_t)2 * N, 1, "outb")) {
        PyBuffer_Release(&bo);
        PyBuffer_Release(&bx);
        return NULL;
    }
    double *o = bo.buf;
    unsigned char *ob = bb.buf;
    int code = finish_delta(W, bx.buf, o, o + n, ob, ob + N);
    PyBuffer_Release(&bb);
    PyBuffer_Release(&bo);
    PyBuffer_Release(&bx);
    return PyLong_FromLong(code);
}

/* solve_stored(out, outb) -> (code, iterations): the problem the last prepare kept, solved
 * by qp_solve (where OSQP did not solve it). */
static PyObject *Work_solve_stored(Work *W, PyObject *const *args, Py_ssize_t nargs)
{
    const int n = W->n, N = W->N;
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "solve_stored(out, outb)");
        return NULL;
    }
    Py_buffer bo, bb;
    if (get_buf(args[0], &bo, (Py_ssize_t)sizeof(double) * (n + N), 1, "out")) return NULL;
    if (get_buf(args[1], &bb, (Py_ssize_t)2 * N, 1, "outb")) {
        PyBuffer_Release(&bo);
        return NULL;
    }
    double *o = bo.buf;
    unsigned char *ob = bb.buf;
    int iters = 0;
    int code = solve_and_finish(W, o, o + n, ob, ob + N, &iters);
    PyBuffer_Release(&bb);
    PyBuffer_Release(&bo);
    return Py_BuildValue("ii", code, iters);
}

static PyMethodDef Work_methods[] = {
    {"prepare_osqp", (PyCFunction)(void (*)(void))Work_prepare_osqp, METH_FASTCALL,
     "prepare_osqp(x, f, t, r, zl, zu, out, outb, Ax, q, l, u, inf) -> (code, scale, reachable)"},
    {"prepare_osqp_rows", (PyCFunction)(void (*)(void))Work_prepare_osqp_rows, METH_FASTCALL,
     "prepare_osqp_rows(Gr, target, r, zl, zu, out, outb, Ax, q, l, u, inf) -> (code, scale, "
     "reachable)"},
    {"finish", (PyCFunction)(void (*)(void))Work_finish, METH_FASTCALL,
     "finish(x, out, outb) -> code"},
    {"solve_stored", (PyCFunction)(void (*)(void))Work_solve_stored, METH_FASTCALL,
     "solve_stored(out, outb) -> (code, iterations)"},
    {"set_obstacles", (PyCFunction)Work_set_obstacles, METH_VARARGS,
     "set_obstacles(C0, V, inv_a, moving, gamma, mode, power_inv): the ellipsoids of call()"},
    {"set_halfspaces", (PyCFunction)Work_set_halfspaces, METH_VARARGS,
     "set_halfspaces(normals, offsets, gamma, mode, power_inv): the half-spaces of call()"},
    {"call", (PyCFunction)(void (*)(void))Work_call, METH_FASTCALL,
     "call(x, f, t, r, zl, zu, out, outb) -> (code, iterations, scale)"},
    {"call_rows", (PyCFunction)(void (*)(void))Work_call_rows, METH_FASTCALL,
     "call_rows(Gr, target, r, zl, zu, out, outb) -> (code, iterations, scale)"},
    {"rows", (PyCFunction)(void (*)(void))Work_rows, METH_FASTCALL,
     "rows(x, f, t, Gr, target) -> code: the fused rows only (tests)"},
    {"batch", (PyCFunction)(void (*)(void))Work_batch, METH_FASTCALL,
     "batch(Gr, target, R, ZL, ZU, out, outb, codes, iters, scales)"},
    {NULL, NULL, 0, NULL},
};

/* a type of this module: C struct T, its __init__ T_init, dealloc T_dealloc, methods */
#define NATIVE_TYPE(var, T, name, doc)                                                        \
    static PyTypeObject var = {                                                               \
        PyVarObject_HEAD_INIT(NULL, 0)                                                        \
        .tp_name = name,                                                                      \
        .tp_basicsize = sizeof(T),                                                            \
        .tp_flags = Py_TPFLAGS_DEFAULT,                                                       \
        .tp_doc = doc,                                                                        \
        .tp_new = PyType_GenericNew,                                                          \
        .tp_init = (initproc)T##_init,                                                        \
        .tp_dealloc = (destructor)T##_dealloc,                                                \
        .tp_methods = T##_methods,                                                            \
    }

NATIVE_TYPE(WorkType, Work, "edsm_qp._native.Workspace",
            "The compiled exact path of one SafetyFilter (see edsm_qp/qp/exact.py).");

/* ---------------------------------------------------------------------------------------- */
/* The safe rule of EDSM at one state (edsm_qp/modulation/safe.py, path "native_one")          */
/*                                                                                            */
/* The mathematics is that of safe.fast_one (the general path; safe.reference is the          */
/* reference, tests/test_paths_modulation.py holds this equal to it): evaluate every obstacle */
/* once (axis-aligned quadrics in linear motion, expanded balls, half-spaces: the formulas of */
/* edsm_qp/obstacles.py), the single-obstacle terms with the tail blend, the inverse-distance */
/* blend, the rate bounds (relaxed for expanded balls with unequal gains, safe.relax), and,   */
/* only when the blend breaks a bound, the least-distance completion by the enumeration of    */
/* ldp.ldp_batch (every active set of at most n - l rows).  Covered: continuous time,         */
/* orthogonal free vectors, power(rho) scaling, |f| in [SCALE_LO, SCALE_HI].  Everything else */
/* -- a vanishing or non-finite gradient, incompatible bounds, a dead completion row,        */
/* more than 4096 candidate active sets, any non-finite number -- returns 0 ("defer") and the */
/* Python path answers, so the statuses are those of the reference.                          */

typedef struct {
    PyObject_HEAD
    int n, N, l, rates, brake, bd, ps, is;
    int *kind, *ix, *group, *bix, *id, *cmb, *warm, nwarm;
    double *P, *low, *cdot, *Q, *cs;
    double pinv, eps, indep, brtol, band, row_eps, enum_tol, slo, shi, mu, hcut;
    double *h, *G, *ht, *xi, *nh, *rt, *a, *w, *sc, *beta, *y, *rows, *c, *D, *bestD, *M, *lam;
} Safe;

static void Safe_dealloc(Safe *S)
{
    double *ptrs[] = {S->P, S->low, S->cdot, S->h, S->G, S->ht, S->xi, S->nh, S->rt, S->a, S->w,
                      S->sc, S->beta, S->y, S->rows, S->c, S->D, S->bestD, S->M, S->lam};
    for (size_t k = 0; k < sizeof(ptrs) / sizeof(ptrs[0]); k++) free(ptrs[k]);
    free(S->kind);
    free(S->ix);
    free(S->group);
    free(S->bix);
    free(S->id);
    free(S->cmb);
    free(S->warm);
    free(S->Q);
    free(S->cs);
    Py_TYPE(S)->tp_free((PyObject *)S);
}

static int copy_int(PyObject *o, int **dst, Py_ssize_t count, const char *name)
{
    Py_buffer v;
    if (get_buf(o, &v, count * (Py_ssize_t)sizeof(int), 0, name) < 0) return -1;
    *dst = malloc((size_t)(count > 0 ? count : 1) * sizeof(int));
    if (!*dst) {
        PyBuffer_Release(&v);
        PyErr_NoMemory();
        return -1;
    }
    if (count) memcpy(*dst, v.buf, (size_t)count * sizeof(int));
    PyBuffer_Release(&v);
    return 0;
}

/* SafeKernel(n, N, l, kinds, ix, P, lowmask, params, group, bix, cdot)
 *   kinds (N,) int32: 0 quadric, 1 expanded ball, 2 half-space;
 *   ix (N, 2n + 1) int32: d, the d position indices, the d speed indices (expanded balls);
 *   P (N, 3n + 4): centre / normal, velocity, 1/axes, then R, alpha, k, offset;
 *   params: power_inv, eps, indep_tol, BOUND_RTOL, TAIL_BAND, ROW_EPS, ENUM_TOL, SCALE_LO,
 *           SCALE_HI, mu, rates, brake, hcut (h >= hcut: certainly out of influence);
 *   group (N,) int32, bix (2 bd,) int32, cdot (bd,): the Brake (bd = 0: none). */
static int Safe_init(Safe *S, PyObject *args, PyObject *kwds)
{
    int n, N, l;
    PyObject *ok, *oi, *op, *ol, *oq, *og, *ob, *oc;
    (void)kwds;
    if (!PyArg_ParseTuple(args, "iiiOOOOOOOO", &n, &N, &l, &ok, &oi, &op, &ol, &oq, &og, &ob,
                          &oc))
        return -1;
    if (n < 1 || n > 64 || N < 1 || l < 0 || l >= n) {
        PyErr_SetString(PyExc_ValueError, "SafeKernel: bad sizes");
        return -1;
    }
    S->n = n;
    S->N = N;
    S->l = l;
    S->ps = 3 * n + 4;
    S->is = 2 * n + 1;
    double par[13];
    Py_buffer v;
    if (get_buf(oq, &v, 13 * (Py_ssize_t)sizeof(double), 0, "params") < 0) return -1;
    memcpy(par, v.buf, sizeof(par));
    PyBuffer_Release(&v);
    S->pinv = par[0];
    S->eps = par[1];
    S->indep = par[2];
    S->brtol = par[3];
    S->band = par[4];
    S->row_eps = par[5];
    S->enum_tol = par[6];
    S->slo = par[7];
    S->shi = par[8];
    S->mu = par[9];
    S->rates = par[10] != 0.0;
    S->brake = par[11] != 0.0;
    S->hcut = par[12];
    Py_buffer vb;
    if (PyObject_GetBuffer(oc, &vb, PyBUF_C_CONTIGUOUS) < 0) return -1;
    S->bd = (int)(vb.len / (Py_ssize_t)sizeof(double));
    PyBuffer_Release(&vb);
    if (copy_int(ok, &S->kind, N, "kinds") < 0 || copy_int(oi, &S->ix, (Py_ssize_t)N * S->is, "ix") < 0
        || copy_in(op, &S->P, (Py_ssize_t)N * S->ps * (Py_ssize_t)sizeof(double), "P") < 0
        || copy_in(ol, &S->low, n * (Py_ssize_t)sizeof(double), "lowmask") < 0
        || copy_int(og, &S->group, N, "group") < 0
        || copy_int(ob, &S->bix, 2 * (Py_ssize_t)S->bd, "bix") < 0
        || copy_in(oc, &S->cdot, S->bd * (Py_ssize_t)sizeof(double), "cdot") < 0)
        return -1;
    size_t Nn = (size_t)N * (size_t)n, nn = (size_t)n * (size_t)n;
    double **bufs[] = {&S->h, &S->G, &S->ht, &S->xi, &S->nh, &S->rt, &S->a, &S->w, &S->sc,
                       &S->beta, &S->y, &S->rows, &S->c, &S->D, &S->bestD, &S->M, &S->lam};
    size_t sizes[] = {N, Nn, N, N, Nn, N, N, N, N, N, n, Nn, N, n, n, nn, n};
    for (size_t k = 0; k < sizeof(sizes) / sizeof(sizes[0]); k++) {
        *bufs[k] = calloc(sizes[k] + 1, sizeof(double));
        if (!*bufs[k]) {
            PyErr_NoMemory();
            return -1;
        }
    }
    S->id = calloc((size_t)N + 1, sizeof(int));
    S->cmb = calloc((size_t)n + 1, sizeof(int));
    S->warm = calloc((size_t)n + 1, sizeof(int));
    S->nwarm = 0;
    S->Q = calloc((size_t)N * (size_t)N + 1, sizeof(double));
    S->cs = calloc((size_t)N + 1, sizeof(double));
    if (!S->id || !S->cmb || !S->warm || !S->Q || !S->cs) {
        PyErr_NoMemory();
        return -1;
    }
    return 0;
}

/* Gaussian elimination with partial pivoting of the s x s matrix A (overwritten) with the
 * right-hand side b (overwritten by the solution where det != 0); returns det(A). */
static double lu_solve(double *A, double *b, int s)
{
    double det = 1.0;
    for (int j = 0; j < s; j++) {
        int piv = j;
        double best = fabs(A[j * s + j]);
        for (int i = j + 1; i < s; i++)
            if (fabs(A[i * s + j]) > best) {
                best = fabs(A[i * s + j]);
                piv = i;
            }
        if (piv != j) {
            for (int k = 0; k < s; k++) {
                double tmp = A[j * s + k];
                A[j * s + k] = A[piv * s + k];
                A[piv * s + k] = tmp;
            }
            double tb = b[j];
            b[j] = b[piv];
            b[piv] = tb;
            det = -det;
        }
        double d = A[j * s + j];
        det *= d;
        if (d == 0.0) return 0.0;
        for (int i = j + 1; i < s; i++) {
            double m = A[i * s + j] / d;
            for (int k = j + 1; k < s; k++) A[i * s + k] -= m * A[j * s + k];
            b[i] -= m * b[j];
        }
    }
    for (int j = s - 1; j >= 0; j--) {
        double v = b[j];
        for (int k = j + 1; k < s; k++) v -= A[j * s + k] * b[k];
        b[j] = v / A[j * s + j];
    }
    return det;
}

/* One candidate active set cm[0..s) of Safe_enumerate (Gram matrix Q of the scaled rows, cs
 * the scaled bounds): 0 rejected (singular, a negative multiplier, a broken row: the tests of
 * ldp.ldp_batch), 1 accepted (delta in S->D, |delta|^2 in *nrm), 2 accepted with a margin (every
 * multiplier above 1e-9, every other row met by 1e-9 (1 + |c|) more than its bound: the KKT
 * point of the strictly convex problem, found exactly, so no other set can be better). */
static int Safe_candidate(Safe *S, const double *R, const double *Q, const double *cs, int p,
                          int s, const int *cm, double scale, double *nrm)
{
    int n = S->n;
    double *M = S->M, *lam = S->lam, *D = S->D;
    double gram = 1.0;
    for (int i = 0; i < s; i++) {
        for (int j = 0; j < s; j++) M[i * s + j] = Q[cm[i] * p + cm[j]];
        gram *= M[i * s + i];
        lam[i] = cs[cm[i]];
    }
    double det = lu_solve(M, lam, s);
    if (!(det > S->enum_tol * fmax(gram, TINY))) return 0;
    int strict = 1;
    for (int i = 0; i < s; i++) {
        if (!(lam[i] >= -S->enum_tol)) return 0;
        if (!(lam[i] > 1e-9)) strict = 0;
    }
    for (int k = 0; k < n; k++) D[k] = 0.0;
    for (int i = 0; i < s; i++) {
        const double *ri = R + (size_t)cm[i] * n;
        for (int k = 0; k < n; k++) D[k] += lam[i] * (ri[k] / scale);
    }
    for (int r = 0; r < p; r++) {
        const double *rr = R + (size_t)r * n;
        double v = 0.0;
        for (int k = 0; k < n; k++) v += (rr[k] / scale) * D[k];
        double tol = 1e-9 * (1.0 + fabs(cs[r]));
        if (!(v >= cs[r] - tol)) return 0;
        int on = 0;
        for (int i = 0; i < s; i++) on |= cm[i] == r;
        if (!on && !(v > cs[r] + tol)) strict = 0;
    }
    double v = 0.0;
    for (int k = 0; k < n; k++) v += D[k] * D[k];
    *nrm = v;
    return 1 + strict;
}

/* ldp.ldp_batch for one problem: rows R (p, n) (unit), c (p,) (max 1); the least-norm delta
 * over every active set of at most `rank` rows (its tests, its order).  The active set of
 * the previous call (S->warm, by obstacle) is tried first, and the search stops at a set
 * accepted with a margin (Safe_candidate: the exact optimum, which the enumeration would
 * return too).  Returns 1 (found, delta in out), 0 (none: incompatible bounds or round-off;
 * the caller defers), -1 (more than 4096 candidate sets). */
static int Safe_enumerate(Safe *S, const double *R, const double *c, int p, int rank,
                          double *out)
{
    int n = S->n;
    int smax = rank < p ? rank : p;
    double cnt = 0.0, bin = 1.0;
    for (int s = 1; s <= smax; s++) {
        bin = bin * (double)(p - s + 1) / (double)s;
        cnt += bin;
    }
    if (cnt > 4096.0) return -1;
    double scale = 0.0;
    for (int i = 0; i < p * n; i++) scale = fmax(scale, fabs(R[i]));
    for (int i = 0; i < p; i++) scale = fmax(scale, fmax(c[i], 0.0));
    if (!(scale > 0.0)) scale = 1.0;
    double *Q = S->Q, *cs = S->cs;
    for (int i = 0; i < p; i++) {
        cs[i] = c[i] / scale;
        for (int j = 0; j <= i; j++) {
            const double *ri = R + (size_t)i * n, *rj = R + (size_t)j * n;
            double v = 0.0;
            for (int k = 0; k < n; k++) v += (ri[k] / scale) * (rj[k] / scale);
            Q[i * p + j] = Q[j * p + i] = v;
        }
    }
    double best = INFINITY, nrm;
    int *cm = S->cmb, bs = 0;
    /* warm start: the previous call's active set, where its obstacles are all rows now */
    int sw = 0;
    for (int i = 0; i < S->nwarm; i++)
        for (int q = 0; q < p; q++)
            if (S->id[q] == S->warm[i]) cm[sw++] = q;
    if (sw == S->nwarm && sw >= 1 && sw <= smax) {
        int r = Safe_candidate(S, R, Q, cs, p, sw, cm, scale, &nrm);
        if (r == 2) {
            memcpy(out, S->D, (size_t)n * sizeof(double));
            return 1;
        }
    }
    for (int s = 1; s <= smax; s++) {
        for (int i = 0; i < s; i++) cm[i] = i;
        for (;;) {
            int r = Safe_candidate(S, R, Q, cs, p, s, cm, scale, &nrm);
            if (r == 2 || (r && nrm < best)) {
                best = nrm;
                bs = s;
                memcpy(out, S->D, (size_t)n * sizeof(double));
                for (int i = 0; i < s; i++) S->warm[i] = S->id[cm[i]];
            }
            if (r == 2) { /* the optimum, with a margin: nothing can be better */
                S->nwarm = s;
                return 1;
            }
            /* next combination (lexicographic, as itertools.combinations) */
            int i = s - 1;
            while (i >= 0 && cm[i] == p - s + i) i--;
            if (i < 0) break;
            cm[i]++;
            for (int j = i + 1; j < s; j++) cm[j] = cm[j - 1] + 1;
        }
    }
    S->nwarm = isfinite(best) ? bs : 0;
    return isfinite(best) ? 1 : 0;
}

/* one state: returns 1 with the answer in y, 0 to defer to the Python path */
static int Safe_run(Safe *S, const double *x, const double *f, double t, double *yout)
{
    const int n = S->n, N = S->N, l = S->l, ps = S->ps, is = S->is;
    double ff = 0.0;
    for (int j = 0; j < n; j++) ff += f[j] * f[j];
    if (!(ff >= S->slo * S->slo && ff <= S->shi * S->shi)) return 0;
    const double fn = sqrt(ff);
    /* 1. every obstacle once: h, gradient, dh/dt */
    for (int i = 0; i < N; i++) {
        const double *Pi = S->P + (size_t)i * ps;
        const double *C0 = Pi, *V = Pi + n, *ia = Pi + 2 * n;
        double *g = S->G + (size_t)i * n;
        double hv = 0.0, htv = 0.0;
        for (int j = 0; j < n; j++) g[j] = 0.0;
        int kd = S->kind[i];
        if (kd == 0) { /* axis-aligned quadric: h = |(x - c(t)) / a|^2 - 1 */
            double acc = 0.0;
            for (int j = 0; j < n; j++) {
                double s = (x[j] - (C0[j] + V[j] * t)) * ia[j];
                if (!(fabs(s) < 1e149)) return 0;
                g[j] = (2.0 * ia[j]) * s;
                acc += s * s;
                htv -= g[j] * V[j];
            }
            hv = acc - 1.0;
        } else if (kd == 1) { /* expanded ball: h = k (rho - R - alpha) + u.(v - cdot) */
            const int *ix = S->ix + (size_t)i * is;
            int d = ix[0];
            const int *pos = ix + 1, *spd = ix + 1 + d;
            double R = Pi[3 * n], al = Pi[3 * n + 1], k = Pi[3 * n + 2];
            double Pv[64], W[64], U[64];
            double rr = 0.0;
            for (int j = 0; j < d; j++) {
                Pv[j] = x[pos[j]] - (C0[j] + V[j] * t);
                if (!(fabs(Pv[j]) < 1e150)) return 0;
                W[j] = x[spd[j]] - V[j];
                rr += Pv[j] * Pv[j];
            }
            double rho = sqrt(rr), tiny = 1e-12 * fmax(R, 1.0), rs;
            if (rho > tiny) {
                for (int j = 0; j < d; j++) U[j] = Pv[j] / rho;
                rs = rho;
            } else {
                for (int j = 0; j < d; j++) U[j] = j == 0 ? 1.0 : 0.0;
                rs = tiny;
            }
            double uw = 0.0;
            for (int j = 0; j < d; j++) uw += U[j] * W[j];
            hv = k * (rho - R - al) + uw;
            double uv = 0.0, tv = 0.0;
            for (int j = 0; j < d; j++) {
                double tg = (W[j] - uw * U[j]) / rs;
                g[pos[j]] = k * U[j] + tg;
                g[spd[j]] = U[j];
                uv += U[j] * V[j];
                tv += tg * V[j];
            }
            htv = -k * uv - tv;
        } else { /* half-space: h = n.x - offset */
            for (int j = 0; j < n; j++) {
                g[j] = C0[j];
                hv += C0[j] * x[j];
            }
            hv -= Pi[3 * n + 3];
        }
        double gg = 0.0;
        for (int j = 0; j < n; j++) gg += g[j] * g[j];
        if (!(gg > GRAD_EPS * GRAD_EPS) || !isfinite(gg) || !isfinite(hv) || !isfinite(htv))
            return 0; /* a vanishing gradient: the Python path (fallback normals) */
        S->h[i] = hv;
        S->ht[i] = htv;
        S->sc[i] = gg; /* |n_i|^2 for now */
    }
    /* 2. within influence: xi < 1 - eps */
    const double lim = 1.0 - S->eps;
    int p = 0;
    double hs = INFINITY;
    for (int i = 0; i < N; i++) { /* xi odd inside (safe.xi_odd): -xi(-h) for h < 0 */
        double hv = S->h[i];
        if (hv >= S->hcut) continue; /* far out of influence: xi >= 1 - eps, no xi needed */
        double xv = hv >= 0.0 ? -expm1(-S->pinv * log1p(hv))
                              : -expm1(-S->pinv * log1p(0.0)) + expm1(-S->pinv * log1p(-hv));
        if (hv < 0.0) S->h[i] = 0.0; /* h_+ = max(h, 0) from here on */
        if (xv < lim) {
            S->id[p] = i;
            S->xi[p] = xv;
            p++;
            if (S->h[i] < hs) hs = S->h[i];
        }
    }
    double *y = S->y;
    memcpy(y, f, (size_t)n * sizeof(double));
    if (p == 0) {
        memcpy(yout, y, (size_t)n * sizeof(double));
        return 1;
    }
    /* 3. normals, rates, weights */
    double wsum = 0.0;
    for (int q = 0; q < p; q++) {
        int i = S->id[q];
        double gn = sqrt(S->sc[i]);
        const double *g = S->G + (size_t)i * n;
        double *nh = S->nh + (size_t)q * n;
        double av = 0.0;
        for (int j = 0; j < n; j++) {
            nh[j] = g[j] / gn;
            av += nh[j] * f[j];
        }
        S->rt[q] = S->rates ? S->ht[i] / gn : 0.0;
        S->a[q] = av;
        S->c[q] = gn; /* |n_i|, for the relaxation */
        double ph = fmin((lim - S->xi[q]) / lim, 1.0);
        double hp = S->h[i];
        double wv = hs > 0.0 ? ph * (hs / hp) : (hp > 0.0 ? 0.0 : ph);
        S->w[q] = wv;
        S->beta[q] = ph; /* phi for now */
        wsum += wv;
    }
    /* 4. the single-obstacle terms of the approaching obstacles, blended */
    for (int q = 0; q < p; q++) {
        int i = S->id[q];
        double w = S->w[q] / wsum, xv = S->xi[q], av = S->a[q], rt = S->rt[q];
        double rate = av + rt, scale = fn + fabs(rt);
        double ph = S->beta[q];
        S->w[q] = w;
        S->sc[i] = scale; /* by obstacle from here on */
        /* the rate bound beta (safe.bound; inside, xi < 0: the outward rate |xi| |r(f)|) */
        S->beta[q] = xv >= 0.0 ? fmin(0.0, xv * rate) - (1.0 - ph) / ph * scale
                               : -xv * fabs(rate);
        if (!(rate < 0.0)) continue;
        const double *nh = S->nh + (size_t)q * n;
        double tt = fmin(fmax(rate * (-1.0 / S->band) / scale, 0.0), 1.0);
        double wt = w * (tt * tt * (3.0 - 2.0 * tt));
        double eta = 2.0 - fmax(xv, 0.0), cj = -(1.0 - xv) * rt;
        double qv[64];
        if (l) {
            double gl2 = 0.0;
            for (int j = 0; j < n; j++) gl2 += (nh[j] * S->low[j]) * (nh[j] * S->low[j]);
            double gL = sqrt(gl2);
            if (!(gL > S->indep)) continue; /* unreachable: no term (the bound stays) */
            double qf = 0.0;
            for (int j = 0; j < n; j++) {
                qv[j] = nh[j] * S->low[j] / gL;
                qf += qv[j] * (f[j] * S->low[j]);
            }
            double z = (xv * av + cj - (av - gL * qf)) / gL;
            double cf = wt * (eta - 1.0), cq = w * (z - qf) - wt * (eta - 1.0) * qf;
            for (int j = 0; j < n; j++) y[j] += cf * (f[j] * S->low[j]) + cq * qv[j];
        } else {
            double cf = wt * (eta - 1.0), cq = w * (xv * av + cj - av) - wt * (eta - 1.0) * av;
            for (int j = 0; j < n; j++) {
                qv[j] = nh[j];
                y[j] += cf * f[j] + cq * nh[j];
            }
        }
        if (S->rates) { /* the free rows keep the obstacle's velocity, scaled */
            double co[64], qc = 0.0;
            const double *V = S->P + (size_t)i * ps + n;
            for (int j = 0; j < n; j++) {
                double cv = S->kind[i] == 0 ? V[j] : (S->kind[i] == 1 ? -rt * nh[j] : 0.0);
                co[j] = l ? cv * S->low[j] : cv;
                qc += qv[j] * co[j];
            }
            double cw = wt * (1.0 - eta);
            for (int j = 0; j < n; j++) y[j] += cw * (co[j] - qc * qv[j]);
        }
    }
    /* 5. the relaxed bounds of expanded balls with unequal gains (safe.relax) */
    if (S->brake) {
        int bd = S->bd;
        const int *bp = S->bix, *bs = S->bix + bd;
        double ys[64], sig = 0.0;
        for (int j = 0; j < n; j++) ys[j] = 0.0;
        for (int j = 0; j < bd; j++) {
            double fu = f[bp[j]], e = fu - S->cdot[j];
            ys[bp[j]] = fu;
            ys[bs[j]] = -S->mu * e;
            sig += e * e;
        }
        sig = sqrt(sig);
        for (int q = 0; q < p; q++) {
            int i = S->id[q];
            double hp = S->h[i];
            if (!S->group[i] || !(hp > 0.0)) continue;
            const double *nh = S->nh + (size_t)q * n;
            double rs = S->rt[q], dd = 0.0;
            for (int j = 0; j < n; j++) rs += nh[j] * ys[j];
            for (int j = 0; j < bd; j++) dd += nh[bs[j]] * S->c[q] * (x[bs[j]] - S->cdot[j]);
            double nk = fmax(dd - hp, 0.0);
            double extra = nk > 0.0 ? nk * sig / hp : 0.0;
            S->beta[q] = fmin(S->beta[q], rs + extra);
        }
    }
    /* 6. the bound check; the completion only where the blend breaks a bound */
    int viol = 0;
    for (int q = 0; q < p; q++) {
        const double *nh = S->nh + (size_t)q * n;
        double ry = S->rt[q];
        for (int j = 0; j < n; j++) ry += nh[j] * y[j];
        double scale = S->sc[S->id[q]];
        S->c[q] = S->beta[q] - ry;
        if (ry < S->beta[q] - S->brtol * scale) viol = 1;
    }
    if (viol) { /* safe.complete: unit rows, bounds over the largest shortfall */
        double sigma = 0.0;
        for (int q = 0; q < p; q++) {
            const double *nh = S->nh + (size_t)q * n;
            double *r = S->rows + (size_t)q * n;
            double g2 = 0.0;
            for (int j = 0; j < n; j++) {
                r[j] = l ? nh[j] * S->low[j] : nh[j];
                g2 += r[j] * r[j];
            }
            double gr = sqrt(g2);
            if (!(gr > S->row_eps)) return 0; /* a dead row: the Python path */
            for (int j = 0; j < n; j++) r[j] /= gr;
            S->c[q] /= gr;
            if (S->c[q] > sigma) sigma = S->c[q];
        }
        if (!(sigma > 0.0) || !isfinite(sigma)) return 0;
        for (int q = 0; q < p; q++) S->c[q] /= sigma;
        double *delta = S->bestD;
        if (Safe_enumerate(S, S->rows, S->c, p, n - l, delta) != 1) return 0;
        for (int j = 0; j < n; j++) y[j] += l ? delta[j] * sigma * S->low[j] : delta[j] * sigma;
    }
    for (int j = 0; j < n; j++)
        if (!isfinite(y[j])) return 0;
    memcpy(yout, y, (size_t)n * sizeof(double));
    return 1;
}

/* one(x, f, t, out) -> bool: True with the answer in out, False to defer */
static PyObject *Safe_one(Safe *S, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "one(x, f, t, out)");
        return NULL;
    }
    Py_ssize_t nb = S->n * (Py_ssize_t)sizeof(double);
    Py_buffer bx, bf, bo;
    double t = PyFloat_AsDouble(args[2]);
    if (t == -1.0 && PyErr_Occurred()) return NULL;
    /* x, f not C-contiguous float64 of length n (a strided view, another dtype): defer */
    if (get_buf(args[0], &bx, nb, 0, "x") < 0) {
        PyErr_Clear();
        Py_RETURN_FALSE;
    }
    if (get_buf(args[1], &bf, nb, 0, "f") < 0) {
        PyErr_Clear();
        PyBuffer_Release(&bx);
        Py_RETURN_FALSE;
    }
    if (get_buf(args[3], &bo, nb, 1, "out") < 0) {
        PyBuffer_Release(&bx);
        PyBuffer_Release(&bf);
        return NULL;
    }
    int r = Safe_run(S, bx.buf, bf.buf, t, bo.buf);
    PyBuffer_Release(&bx);
    PyBuffer_Release(&bf);
    PyBuffer_Release(&bo);
    return PyBool_FromLong(r);
}

static PyMethodDef Safe_methods[] = {
    {"one", (PyCFunction)(void (*)(void))Safe_one, METH_FASTCALL,
     "one(x, f, t, out) -> bool: the safe rule at one state (False: not covered, defer)"},
    {NULL, NULL, 0, NULL},
};

NATIVE_TYPE(SafeType, Safe, "edsm_qp._native.SafeKernel",
            "The compiled single-state safe rule of one EDSM (edsm_qp/modulation/safe.py).");

static struct PyModuleDef moduledef = {
    PyModuleDef_HEAD_INIT, "_native",
    "Compiled exact path of edsm_qp's SafetyFilter (rows, normalisation, active-set QP).", -1,
    NULL, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__native(void)
{
    if (PyType_Ready(&WorkType) < 0 || PyType_Ready(&SafeType) < 0) return NULL;
    PyObject *m = PyModule_Create(&moduledef);
    if (!m) return NULL;
    Py_INCREF(&WorkType);
    if (PyModule_AddObject(m, "Workspace", (PyObject *)&WorkType) < 0) {
        Py_DECREF(&WorkType);
        Py_DECREF(m);
        return NULL;
    }
    Py_INCREF(&SafeType);
    if (PyModule_AddObject(m, "SafeKernel", (PyObject *)&SafeType) < 0) {
        Py_DECREF(&SafeType);
        Py_DECREF(m);
        return NULL;
    }
    PyModule_AddIntConstant(m, "SOLVED", CODE_SOLVED);
    PyModule_AddIntConstant(m, "SLACK", CODE_SLACK);
    PyModule_AddIntConstant(m, "SHORTCUT", CODE_SHORTCUT);
    PyModule_AddIntConstant(m, "DEFER", CODE_DEFER);
    PyModule_AddIntConstant(m, "NONFINITE", CODE_NONFINITE);
    PyModule_AddIntConstant(m, "SOLVE", CODE_SOLVE);
    /* the shared tolerances as compiled (tests/test_constants.py compares them) */
    const char *names[] = {"GRAD_EPS", "ROUNDOFF", "INACTIVE", "SOLVER_INF", "TINY", "KKT_TOL",
                           "REG"};
    const double values[] = {GRAD_EPS, ROUNDOFF, INACTIVE, SOLVER_INF, TINY, KKT_TOL, REG};
    for (int i = 0; i < 7; i++) {
        PyObject *v = PyFloat_FromDouble(values[i]);
        if (!v || PyModule_AddObject(m, names[i], v) < 0) {
            Py_XDECREF(v);
            Py_DECREF(m);
            return NULL;
        }
    }
    return m;
}
