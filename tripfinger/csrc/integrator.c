/* Error-controlled Dormand–Prince 5(4) integration of the closed loop, inside compiled code.
 *
 * Compiled together with a generated model (generated/<model>/model.c) into one library.
 * Steps, dense output at a fixed output grid, validity events (g(x) > 0, located by
 * bisection on the dense output) and non-finite checks all run here; Python only calls
 * tf_integrate() once per chunk of output samples.
 *
 * Hairer, Nørsett & Wanner, Solving ODEs I, §II.5 (coefficients, dense output "contd5").
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"

#define TF_OK 0           /* reached t_stop */
#define TF_EVENT 1        /* a validity function crossed zero; *t is its located time */
#define TF_NONFINITE 2    /* the state or its derivative became non-finite */
#define TF_STEP_FAILED 3  /* step size underflow or too many steps */
#define TF_EVAL_FAILED 4  /* a generated function returned an error */
#define TF_OUT_FULL 5     /* output buffer full before t_stop (caller passes a larger one) */

typedef int (*casadi_fn)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int);
typedef int (*casadi_work)(casadi_int *, casadi_int *, casadi_int *, casadi_int *);

typedef struct {
  casadi_fn fn;
  const casadi_real *arg[8];
  casadi_real *res[8];
  casadi_int *iw;
  casadi_real *w;
} call_t;

static int call_init(call_t *c, casadi_fn fn, casadi_work work) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  c->fn = fn;
  c->iw = (casadi_int *)malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  c->w = (casadi_real *)malloc(sizeof(casadi_real) * (sz_w > 0 ? sz_w : 1));
  return (c->iw && c->w) ? 0 : -1;
}

static void call_free(call_t *c) {
  free(c->iw);
  free(c->w);
}

static int call2(call_t *c, const double *x, const double *p, double *out) {
  c->arg[0] = x;
  c->arg[1] = p;
  c->res[0] = out;
  return c->fn(c->arg, c->res, c->iw, c->w, 0);
}

static int all_finite(const double *v, int n) {
  for (int i = 0; i < n; i++)
    if (!isfinite(v[i])) return 0;
  return 1;
}

/* Sizes of the model's vectors, for the caller. */
int tf_sizes(int *nx, int *np, int *ny, int *ng) {
  *nx = (int)rhs_sparsity_in(0)[0];
  *np = (int)rhs_sparsity_in(1)[0];
  *ny = (int)outputs_sparsity_out(0)[0];
  *ng = (int)validity_sparsity_out(0)[0];
  return 0;
}

/* Evaluate the right-hand side once (for tests and benchmarks). */
int tf_rhs(const double *x, const double *p, double *xdot) {
  call_t c;
  if (call_init(&c, rhs, rhs_work)) return TF_EVAL_FAILED;
  int rc = call2(&c, x, p, xdot);
  call_free(&c);
  return rc ? TF_EVAL_FAILED : TF_OK;
}

/* n evaluations of the right-hand side in a C loop, for `make bench`. */
double tf_rhs_loop(const double *x, const double *p, double *xdot, long n) {
  call_t c;
  double acc = 0.0;
  if (call_init(&c, rhs, rhs_work)) return NAN;
  for (long i = 0; i < n; i++) {
    call2(&c, x, p, xdot);
    acc += xdot[0];
  }
  call_free(&c);
  return acc;
}

/* Dormand–Prince 5(4) tableau. */
static const double C2 = 1.0 / 5, C3 = 3.0 / 10, C4 = 4.0 / 5, C5 = 8.0 / 9;
static const double A21 = 1.0 / 5;
static const double A31 = 3.0 / 40, A32 = 9.0 / 40;
static const double A41 = 44.0 / 45, A42 = -56.0 / 15, A43 = 32.0 / 9;
static const double A51 = 19372.0 / 6561, A52 = -25360.0 / 2187, A53 = 64448.0 / 6561,
                    A54 = -212.0 / 729;
static const double A61 = 9017.0 / 3168, A62 = -355.0 / 33, A63 = 46732.0 / 5247,
                    A64 = 49.0 / 176, A65 = -5103.0 / 18656;
static const double A71 = 35.0 / 384, A73 = 500.0 / 1113, A74 = 125.0 / 192,
                    A75 = -2187.0 / 6784, A76 = 11.0 / 84;
static const double E1 = 71.0 / 57600, E3 = -71.0 / 16695, E4 = 71.0 / 1920,
                    E5 = -17253.0 / 339200, E6 = 22.0 / 525, E7 = -1.0 / 40;
static const double D1 = -12715105075.0 / 11282082432.0, D3 = 87487479700.0 / 32700410799.0,
                    D4 = -10690763975.0 / 1880347072.0, D5 = 701980252875.0 / 199316789632.0,
                    D6 = -1453857185.0 / 822651844.0, D7 = 69997945.0 / 29380423.0;

typedef struct {
  int n;
  double *r1, *r2, *r3, *r4, *r5; /* dense-output coefficients of the last step */
  double t_old, h;
} dense_t;

static void dense_eval(const dense_t *d, double t, double *y) {
  double th = (t - d->t_old) / d->h, th1 = 1.0 - th;
  for (int i = 0; i < d->n; i++)
    y[i] = d->r1[i] + th * (d->r2[i] + th1 * (d->r3[i] + th * (d->r4[i] + th1 * d->r5[i])));
}

/*
 * Integrate from (*t, x) towards t_stop.
 * Output samples are written at grid times k·dt_out for k = *k_next, *k_next + 1, ... while
 * k·dt_out <= t_stop (and before an event): out_t[j], out_x[j·nx..], out_y[j·ny..].
 * On return *t and x hold the final time and state (the event time on TF_EVENT, with
 * *event_index the first validity function to cross zero), *h the next step size.
 * stats[0..3]: accepted steps, rejected steps, rhs evaluations, validity evaluations (added).
 */
int tf_integrate(const double *p, double *x, double *t, double t_stop, double dt_out,
                 long *k_next, double rtol, double atol, double *h_io, double h_max,
                 long max_steps, double *out_t, double *out_x, double *out_y, int max_out,
                 int *n_out, int *event_index, long *stats) {
  int nx, np, ny, ng;
  tf_sizes(&nx, &np, &ny, &ng);
  (void)np;
  call_t f, fy, fg;
  if (call_init(&f, rhs, rhs_work) || call_init(&fy, outputs, outputs_work) ||
      call_init(&fg, validity, validity_work))
    return TF_EVAL_FAILED;
  double *buf = (double *)calloc((size_t)nx * 17 + 2 * (size_t)ng, sizeof(double));
  double *k1 = buf, *k2 = k1 + nx, *k3 = k2 + nx, *k4 = k3 + nx, *k5 = k4 + nx,
         *k6 = k5 + nx, *k7 = k6 + nx, *ytmp = k7 + nx, *ynew = ytmp + nx, *yerr = ynew + nx,
         *ysample = yerr + nx;
  dense_t d = {nx, ysample + nx, ysample + 2 * nx, ysample + 3 * nx, ysample + 4 * nx,
               ysample + 5 * nx, 0.0, 0.0};
  double *ybis = ysample + 6 * nx;
  double *g_old = buf + 17 * (size_t)nx, *g_new = g_old + ng;
  int status = TF_OK, nout = 0;
  double tt = *t, h = *h_io;
  long steps = 0;
  *event_index = -1;

  if (call2(&f, x, p, k1)) { status = TF_EVAL_FAILED; goto done; }
  stats[2]++;
  if (!all_finite(x, nx) || !all_finite(k1, nx)) { status = TF_NONFINITE; goto done; }
  if (call2(&fg, x, p, g_old)) { status = TF_EVAL_FAILED; goto done; }
  stats[3]++;

  while (tt < t_stop) {
    /* Samples that fall exactly on the current time (e.g. the very start of a chunk). */
    while ((double)(*k_next) * dt_out <= tt && (double)(*k_next) * dt_out <= t_stop) {
      if (nout >= max_out) { status = TF_OUT_FULL; goto done; }
      out_t[nout] = (double)(*k_next) * dt_out;
      memcpy(out_x + (size_t)nout * nx, x, sizeof(double) * nx);
      if (call2(&fy, x, p, out_y + (size_t)nout * ny)) { status = TF_EVAL_FAILED; goto done; }
      nout++;
      (*k_next)++;
    }
    if (tt >= t_stop) break;
    if (steps >= max_steps) { status = TF_STEP_FAILED; goto done; }
    if (h > h_max) h = h_max;
    if (h <= 1e-14 * fmax(1.0, fabs(tt))) { status = TF_STEP_FAILED; goto done; }
    double h_prop = h;  /* the controller's proposal, kept when the step is clipped */
    int last = 0;
    if (tt + h >= t_stop) { h = t_stop - tt; last = 1; }

    int i;
    for (i = 0; i < nx; i++) ytmp[i] = x[i] + h * A21 * k1[i];
    if (call2(&f, ytmp, p, k2)) { status = TF_EVAL_FAILED; goto done; }
    for (i = 0; i < nx; i++) ytmp[i] = x[i] + h * (A31 * k1[i] + A32 * k2[i]);
    if (call2(&f, ytmp, p, k3)) { status = TF_EVAL_FAILED; goto done; }
    for (i = 0; i < nx; i++) ytmp[i] = x[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
    if (call2(&f, ytmp, p, k4)) { status = TF_EVAL_FAILED; goto done; }
    for (i = 0; i < nx; i++)
      ytmp[i] = x[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
    if (call2(&f, ytmp, p, k5)) { status = TF_EVAL_FAILED; goto done; }
    for (i = 0; i < nx; i++)
      ytmp[i] = x[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
    if (call2(&f, ytmp, p, k6)) { status = TF_EVAL_FAILED; goto done; }
    for (i = 0; i < nx; i++)
      ynew[i] = x[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
    if (call2(&f, ynew, p, k7)) { status = TF_EVAL_FAILED; goto done; }
    stats[2] += 6;

    double err = 0.0;
    for (i = 0; i < nx; i++) {
      yerr[i] = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
      double sc = atol + rtol * fmax(fabs(x[i]), fabs(ynew[i]));
      double e = yerr[i] / sc;
      err += e * e;
    }
    err = sqrt(err / nx);
    if (!isfinite(err)) {
      /* A non-finite trial: retry smaller; if that cannot help, the state is lost. */
      stats[1]++;
      h = fmin(h, h_prop) * 0.1;
      if (h <= 1e-14 * fmax(1.0, fabs(tt))) { status = TF_NONFINITE; goto done; }
      continue;
    }
    if (err > 1.0) {
      stats[1]++;
      double fac = 0.9 * pow(err, -0.2);
      h *= fmax(0.2, fac);
      continue;
    }
    /* Accepted: dense output coefficients. */
    for (i = 0; i < nx; i++) {
      double ydiff = ynew[i] - x[i], bspl = h * k1[i] - ydiff;
      d.r1[i] = x[i];
      d.r2[i] = ydiff;
      d.r3[i] = bspl;
      d.r4[i] = ydiff - h * k7[i] - bspl;
      d.r5[i] = h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
    }
    d.t_old = tt;
    d.h = h;
    double t_new = last ? t_stop : tt + h;
    steps++;
    stats[0]++;

    /* Validity events on the new state. */
    if (call2(&fg, ynew, p, g_new)) { status = TF_EVAL_FAILED; goto done; }
    stats[3]++;
    double t_end_step = t_new;
    int ev = -1;
    for (i = 0; i < ng; i++) {
      if (!(g_new[i] > 0.0)) {
        /* Bisection for the first crossing of g_i on [tt, t_new]. */
        double lo = tt, hi = t_new;
        for (int it = 0; it < 200 && hi - lo > 1e-15 * fmax(1.0, fabs(hi)); it++) {
          double mid = 0.5 * (lo + hi);
          dense_eval(&d, mid, ybis);
          if (call2(&fg, ybis, p, ytmp)) { status = TF_EVAL_FAILED; goto done; }
          stats[3]++;
          if (ytmp[i] > 0.0) lo = mid; else hi = mid;
        }
        if (ev < 0 || hi < t_end_step) { ev = i; t_end_step = hi; }
      }
    }
    if (!all_finite(ynew, nx) && ev < 0) { status = TF_NONFINITE; }

    /* Output samples inside the step (strictly before an event). */
    while ((double)(*k_next) * dt_out <= t_end_step && (double)(*k_next) * dt_out <= t_stop &&
           !(ev >= 0 && (double)(*k_next) * dt_out >= t_end_step)) {
      double ts = (double)(*k_next) * dt_out;
      if (nout >= max_out) { status = TF_OUT_FULL; goto done; }
      if (ts >= t_new) memcpy(ysample, ynew, sizeof(double) * nx);
      else dense_eval(&d, ts, ysample);
      out_t[nout] = ts;
      memcpy(out_x + (size_t)nout * nx, ysample, sizeof(double) * nx);
      if (call2(&fy, ysample, p, out_y + (size_t)nout * ny)) { status = TF_EVAL_FAILED; goto done; }
      nout++;
      (*k_next)++;
    }
    if (status == TF_NONFINITE) goto done;
    if (ev >= 0) {
      dense_eval(&d, t_end_step, x);
      tt = t_end_step;
      *event_index = ev;
      status = TF_EVENT;
      goto done;
    }
    memcpy(x, ynew, sizeof(double) * nx);
    memcpy(k1, k7, sizeof(double) * nx);
    memcpy(g_old, g_new, sizeof(double) * ng);
    tt = t_new;
    double fac = 0.9 * pow(fmax(err, 1e-10), -0.2);
    h *= fmin(5.0, fmax(0.2, fac));
    if (last && h < h_prop) h = h_prop;
  }
  /* A final sample exactly at t_stop if the grid lands there. */
  while ((double)(*k_next) * dt_out <= tt + 1e-12 * dt_out && (double)(*k_next) * dt_out <= t_stop + 1e-12 * dt_out) {
    if (nout >= max_out) { status = TF_OUT_FULL; goto done; }
    out_t[nout] = (double)(*k_next) * dt_out;
    memcpy(out_x + (size_t)nout * nx, x, sizeof(double) * nx);
    if (call2(&fy, x, p, out_y + (size_t)nout * ny)) { status = TF_EVAL_FAILED; goto done; }
    nout++;
    (*k_next)++;
  }
done:
  *t = tt;
  *h_io = h;
  *n_out = nout;
  free(buf);
  call_free(&f);
  call_free(&fy);
  call_free(&fg);
  return status;
}
