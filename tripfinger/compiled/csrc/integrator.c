/* Error-controlled explicit Runge–Kutta integration of the closed loop, inside compiled code.
 *
 * Compiled together with a generated model (generated/<model>/model.c) into one library.
 * Steps, dense output at a fixed output grid, validity events (g(x) > 0, located by
 * bisection on the dense output) and non-finite checks all run here; Python only calls
 * tf_integrate() once per chunk of output samples.
 *
 * Two methods share the driver: Dormand–Prince 5(4) (tf_integrate, Hairer, Nørsett &
 * Wanner, Solving ODEs I, §II.5, dense output "contd5") and Dormand–Prince 8(5,3)
 * (tf_integrate_dop853, ibid. §II.10, Hairer's DOP853 with its 7th-order dense output
 * "contd8"). Step sizes follow the PI controller of Gustafsson as in Hairer's codes
 * (ibid. §IV.2: h_new = h·safe·err^(−1/q + 0.75β)·err_old^β).
 *
 * Why DOP853 exists beside DOPRI5 (measured, docs/README-bench.md): Table I's adaptive law
 * acts as a stiff, lightly damped rotational spring (Jacobian eigenvalues ≈ −380 ± 8500i),
 * and both methods sit at their stability limit on it. Along that ray DOPRI5's stability
 * region reaches |hλ| ≈ 2.4 for 6 evaluations per step, DOP853's ≈ 6.2 for 12: about 30%
 * fewer evaluations per simulated second, and far fewer at rtol 1e-10.
 */
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "model.h"
/* outputs() lives in outputs.c (its own translation unit, compiled beside model.c): declared
 * here, as CasADi declares it. */
int outputs(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem);
const casadi_int *outputs_sparsity_out(casadi_int i);
int outputs_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw, casadi_int *sz_w);
/* TF_OK, TF_EVENT, ... (the return codes) and tf_options, tf_cursor, tf_stats, tf_samples,
 * tf_run: the call interface as data. */
#include "tf_integrator.h"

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

/* ---------------------------------------------------------------------------------------
 * Tableaus.
 */
/* Dormand–Prince 5(4): A (row s: coefficients of k_0..k_{s-1}), 5th-order weights in row 6
 * (FSAL), error weights E, dense-output weights D (Hairer's contd5). */
static const double P5_A[7][7] = {
  {0, 0, 0, 0, 0, 0, 0},
  {1.0 / 5, 0, 0, 0, 0, 0, 0},
  {3.0 / 40, 9.0 / 40, 0, 0, 0, 0, 0},
  {44.0 / 45, -56.0 / 15, 32.0 / 9, 0, 0, 0, 0},
  {19372.0 / 6561, -25360.0 / 2187, 64448.0 / 6561, -212.0 / 729, 0, 0, 0},
  {9017.0 / 3168, -355.0 / 33, 46732.0 / 5247, 49.0 / 176, -5103.0 / 18656, 0, 0},
  {35.0 / 384, 0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84, 0}};
static const double P5_E[7] = {71.0 / 57600, 0, -71.0 / 16695, 71.0 / 1920,
                               -17253.0 / 339200, 22.0 / 525, -1.0 / 40};
static const double P5_D[7] = {-12715105075.0 / 11282082432.0, 0,
                               87487479700.0 / 32700410799.0, -10690763975.0 / 1880347072.0,
                               701980252875.0 / 199316789632.0, -1453857185.0 / 822651844.0,
                               69997945.0 / 29380423.0};

/* Dormand–Prince 8(5,3) (Hairer's DOP853; the values of scipy.integrate's
 * dop853_coefficients.py): stages 0..11, row 12 the 8th-order weights (its stage is
 * f(y_new), reused as the next step's stage 0), rows 13..15 the extra dense-output stages;
 * E5, E3 the 5th- and 3rd-order error weights on stages 0..12, D the contd8 weights. */
static const double P8_A[16][16] = {
  {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.05260015195876773, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.0197250569845379, 0.0591751709536137, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.02958758547680685, 0.0, 0.08876275643042054, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.2413651341592667, 0.0, -0.8845494793282861, 0.924834003261792, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.037037037037037035, 0.0, 0.0, 0.17082860872947386, 0.12546768756682242, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.037109375, 0.0, 0.0, 0.17025221101954405, 0.06021653898045596, -0.017578125, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.03709200011850479, 0.0, 0.0, 0.17038392571223998, 0.10726203044637328, -0.015319437748624402, 0.008273789163814023, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.6241109587160757, 0.0, 0.0, -3.3608926294469414, -0.868219346841726, 27.59209969944671, 20.154067550477894, -43.48988418106996, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.47766253643826434, 0.0, 0.0, -2.4881146199716677, -0.590290826836843, 21.230051448181193, 15.279233632882423, -33.28821096898486, -0.020331201708508627, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {-0.9371424300859873, 0.0, 0.0, 5.186372428844064, 1.0914373489967295, -8.149787010746927, -18.52006565999696, 22.739487099350505, 2.4936055526796523, -3.0467644718982196, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {2.273310147516538, 0.0, 0.0, -10.53449546673725, -2.0008720582248625, -17.9589318631188, 27.94888452941996, -2.8589982771350235, -8.87285693353063, 12.360567175794303, 0.6433927460157636, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.054293734116568765, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, 0.3111643669578199, -0.1521609496625161, 0.20136540080403034, 0.04471061572777259, 0.0, 0.0, 0.0, 0.0},
  {0.056167502283047954, 0.0, 0.0, 0.0, 0.0, 0.0, 0.25350021021662483, -0.2462390374708025, -0.12419142326381637, 0.15329179827876568, 0.00820105229563469, 0.007567897660545699, -0.008298, 0.0, 0.0, 0.0},
  {0.03183464816350214, 0.0, 0.0, 0.0, 0.0, 0.028300909672366776, 0.053541988307438566, -0.05492374857139099, 0.0, 0.0, -0.00010834732869724932, 0.0003825710908356584, -0.00034046500868740456, 0.1413124436746325, 0.0, 0.0},
  {-0.42889630158379194, 0.0, 0.0, 0.0, 0.0, -4.697621415361164, 7.683421196062599, 4.06898981839711, 0.3567271874552811, 0.0, 0.0, 0.0, -0.0013990241651590145, 2.9475147891527724, -9.15095847217987, 0.0}};
static const double P8_E3[13] = {-0.18980075407240762, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, -0.4226823213237919, -0.1521609496625161, 0.20136540080403034, 0.02265179219836082, 0.0};
static const double P8_E5[13] = {0.01312004499419488, 0.0, 0.0, 0.0, 0.0, -1.2251564463762044, -0.4957589496572502, 1.6643771824549864, -0.35032884874997366, 0.3341791187130175, 0.08192320648511571, -0.022355307863886294, 0.0};
static const double P8_D[4][16] = {
  {-8.428938276109013, 0.0, 0.0, 0.0, 0.0, 0.5667149535193777, -3.0689499459498917, 2.38466765651207, 2.117034582445028, -0.871391583777973, 2.2404374302607883, 0.6315787787694688, -0.08899033645133331, 18.148505520854727, -9.194632392478356, -4.436036387594894},
  {10.427508642579134, 0.0, 0.0, 0.0, 0.0, 242.28349177525817, 165.20045171727028, -374.5467547226902, -22.113666853125306, 7.733432668472264, -30.674084731089398, -9.332130526430229, 15.697238121770845, -31.139403219565178, -9.35292435884448, 35.81684148639408},
  {19.985053242002433, 0.0, 0.0, 0.0, 0.0, -387.0373087493518, -189.17813819516758, 527.8081592054236, -11.57390253995963, 6.8812326946963, -1.0006050966910838, 0.7777137798053443, -2.778205752353508, -60.19669523126412, 84.32040550667716, 11.99229113618279},
  {-25.69393346270375, 0.0, 0.0, 0.0, 0.0, -154.18974869023643, -231.5293791760455, 357.6391179106141, 93.40532418362432, -37.45832313645163, 104.0996495089623, 29.8402934266605, -43.53345659001114, 96.32455395918828, -39.17726167561544, -149.72683625798564}};

/* ---------------------------------------------------------------------------------------
 * One method: its steps, error norm and dense output over a work area.
 */
typedef struct {
  int nx, method;                 /* TF_DP5 or TF_DOP853 */
  double *k[16];                  /* stage derivatives */
  double *ytmp, *ynew, *yold, *r[7]; /* trial point, step result, step start, dense */
  double t_old, h;                /* the accepted step the dense output describes */
  int dense_ready;
  call_t *f;
  const double *p;
  tf_stats *stats;
} rk_t;

enum { TF_DP5 = 0, TF_DOP853 = 1 };

typedef struct {
  int stages;        /* stage evaluations per step, incl. f(y_new) */
  double expo;       /* 1/q: the error estimate is O(h^q) */
  double beta;       /* PI controller's memory (Gustafsson); 0 is the classical I controller */
  double beta_gain;  /* h_new = h·safe·err^(−expo + beta_gain·β)·err_old^β (Hairer's codes) */
  double fac_min, fac_max, safe;
} rk_method_t;

/* PI gains (measured on Table I, docs/README-bench.md). DOPRI5: Hairer's default β = 0.04
 * (α = 1/5 − 0.75β); it trims rejections from 16% to 8% of the trial steps at rtol 1e-8.
 * DOP853: Gustafsson's k_I = 0.3/8, k_P = 0.4/8, i.e. β = 0.05, α = 1/8 − 0.75β; Hairer's
 * DOP853 default β = 0 rejected 27%. At a constant error e the step changes by
 * safe·e^(−k_I) with k_I = 1/q − 1.75β: keep k_I well above 0 (β = 0.065 for DOP853 left
 * k_I = 0.011, the equilibrium error fell below err_old's floor 1e-4 and steps collapsed
 * tenfold). */
static const rk_method_t RK_METHODS[2] = {
  {7, 1.0 / 5, 0.04, 0.75, 0.2, 5.0, 0.9},
  {13, 1.0 / 8, 0.05, 0.75, 1.0 / 3, 6.0, 0.9},
};

/* ytmp = x + h Σ_j a_j k_j over the first n stages (zero coefficients skipped). */
static void rk_combine(rk_t *w, const double *x, const double *a, int n, double h,
                       double *out) {
  memcpy(out, x, sizeof(double) * w->nx);
  for (int j = 0; j < n; j++) {
    if (a[j] == 0.0) continue;
    double c = h * a[j];
    const double *kj = w->k[j];
    for (int i = 0; i < w->nx; i++) out[i] += c * kj[i];
  }
}

static int rk_eval(rk_t *w, const double *y, double *out) {
  w->stats->rhs_evaluations++;
  return call2(w->f, y, w->p, out);
}

/* One trial step of size h from x (k[0] = f(x) given): w->ynew, its derivative in the
 * last stage, and the scaled RMS error estimate in *err. Returns nonzero on an evaluation
 * failure. */
static int rk_step(rk_t *w, const double *x, double h, double rtol, double atol, double *err) {
  int nx = w->nx, last = RK_METHODS[w->method].stages - 1;
  for (int s = 1; s < last; s++) {
    const double *a = w->method == TF_DP5 ? P5_A[s] : P8_A[s];
    rk_combine(w, x, a, s, h, w->ytmp);
    if (rk_eval(w, w->ytmp, w->k[s])) return 1;
  }
  rk_combine(w, x, w->method == TF_DP5 ? P5_A[last] : P8_A[last], last, h, w->ynew);
  if (rk_eval(w, w->ynew, w->k[last])) return 1;
  w->dense_ready = 0;
  double e5 = 0.0, e3 = 0.0;
  for (int i = 0; i < nx; i++) {
    double sc = atol + rtol * fmax(fabs(x[i]), fabs(w->ynew[i]));
    double a5 = 0.0, a3 = 0.0;
    if (w->method == TF_DP5) {
      for (int j = 0; j <= last; j++) a5 += P5_E[j] * w->k[j][i];
      a5 *= h / sc;
      e5 += a5 * a5;
    } else {
      for (int j = 0; j <= last; j++) {
        a5 += P8_E5[j] * w->k[j][i];
        a3 += P8_E3[j] * w->k[j][i];
      }
      a5 /= sc;
      a3 /= sc;
      e5 += a5 * a5;
      e3 += a3 * a3;
    }
  }
  if (w->method == TF_DP5) {
    *err = sqrt(e5 / nx);
  } else {
    /* DOP853's blend of its 5th- and 3rd-order estimates (Hairer, dop853.f). */
    double den = e5 + 0.01 * e3;
    *err = den > 0.0 ? fabs(h) * e5 / sqrt(den * nx) : 0.0;
  }
  return 0;
}

/* Dense-output coefficients of the accepted step from (t, x) of size h; DOP853 spends
 * three more evaluations, so this runs only for a step that holds a sample or an event. */
static int rk_dense(rk_t *w, const double *x, double t, double h) {
  if (w->dense_ready) return 0;
  int nx = w->nx;
  w->t_old = t;
  w->h = h;
  if (w->method == TF_DP5) {
    for (int i = 0; i < nx; i++) {
      double ydiff = w->ynew[i] - x[i], bspl = h * w->k[0][i] - ydiff, d = 0.0;
      for (int j = 0; j < 7; j++) d += P5_D[j] * w->k[j][i];
      w->r[0][i] = x[i];
      w->r[1][i] = ydiff;
      w->r[2][i] = bspl;
      w->r[3][i] = ydiff - h * w->k[6][i] - bspl;
      w->r[4][i] = h * d;
    }
  } else {
    for (int s = 13; s < 16; s++) {
      rk_combine(w, x, P8_A[s], s, h, w->ytmp);
      if (rk_eval(w, w->ytmp, w->k[s])) return 1;
    }
    for (int i = 0; i < nx; i++) {
      double dy = w->ynew[i] - x[i];
      w->r[0][i] = dy;
      w->r[1][i] = h * w->k[0][i] - dy;
      w->r[2][i] = 2.0 * dy - h * (w->k[12][i] + w->k[0][i]);
      for (int row = 0; row < 4; row++) {
        double d = 0.0;
        for (int j = 0; j < 16; j++) d += P8_D[row][j] * w->k[j][i];
        w->r[3 + row][i] = h * d;
      }
    }
    memcpy(w->yold, x, sizeof(double) * nx);
  }
  w->dense_ready = 1;
  return 0;
}

static void rk_dense_eval(const rk_t *w, double t, double *y) {
  double th = (t - w->t_old) / w->h, th1 = 1.0 - th;
  int nx = w->nx;
  if (w->method == TF_DP5) {
    for (int i = 0; i < nx; i++)
      y[i] = w->r[0][i] + th * (w->r[1][i] + th1 * (w->r[2][i] + th * (w->r[3][i] +
             th1 * w->r[4][i])));
  } else {
    for (int i = 0; i < nx; i++) {
      double v = w->r[6][i] * th;
      v = (v + w->r[5][i]) * th1;
      v = (v + w->r[4][i]) * th;
      v = (v + w->r[3][i]) * th1;
      v = (v + w->r[2][i]) * th;
      v = (v + w->r[1][i]) * th1;
      v = (v + w->r[0][i]) * th;
      y[i] = w->yold[i] + v;
    }
  }
}

/* ---------------------------------------------------------------------------------------
 * The driver: steps, output samples on the grid, validity events.
 */
static int emit_sample(call_t *fy, const double *y, const double *p, double ts, int nx, int ny,
                       double *out_t, double *out_x, double *out_y, int max_out, int *nout,
                       long *k_next) {
  if (*nout >= max_out) return TF_OUT_FULL;
  out_t[*nout] = ts;
  memcpy(out_x + (size_t)(*nout) * nx, y, sizeof(double) * nx);
  if (call2(fy, y, p, out_y + (size_t)(*nout) * ny)) return TF_EVAL_FAILED;
  (*nout)++;
  (*k_next)++;
  return TF_OK;
}

static int integrate(const tf_options *o, const double *p, double *x, double t_stop,
                     tf_cursor *cur, tf_samples *out, tf_stats *stats) {
  int nx, np, ny, ng;
  tf_sizes(&nx, &np, &ny, &ng);
  (void)np;
  int method = o->method;
  if (method != TF_DP5 && method != TF_DOP853) return TF_EVAL_FAILED;
  const double rtol = o->rtol, atol = o->atol, dt_out = o->dt_out, h_max = o->h_max;
  const long max_steps = o->max_steps;
  double *t = &cur->t, *h_io = &cur->h;
  long *k_next = &cur->k_next;
  int *event_index = &cur->event_index, *n_out = &out->n, max_out = out->capacity;
  double *out_t = out->t, *out_x = out->x, *out_y = out->y;
  const rk_method_t *M = &RK_METHODS[method];
  call_t f, fy, fg;
  if (call_init(&f, rhs, rhs_work) || call_init(&fy, outputs, outputs_work) ||
      call_init(&fg, validity, validity_work))
    return TF_EVAL_FAILED;
  /* 16 stages, ytmp, ynew, yold, 7 dense rows, a sample, a bisection point; 3 × g */
  double *buf = (double *)calloc((size_t)nx * 28 + 3 * (size_t)ng, sizeof(double));
  if (!buf) { call_free(&f); call_free(&fy); call_free(&fg); return TF_EVAL_FAILED; }
  rk_t w;
  w.nx = nx;
  w.method = method;
  for (int s = 0; s < 16; s++) w.k[s] = buf + (size_t)s * nx;
  w.ytmp = buf + 16 * (size_t)nx;
  w.ynew = w.ytmp + nx;
  w.yold = w.ynew + nx;
  for (int r = 0; r < 7; r++) w.r[r] = w.yold + (size_t)(r + 1) * nx;
  double *ysample = w.r[6] + nx, *ybis = ysample + nx;
  double *g_old = ybis + nx, *g_new = g_old + ng, *g_bis = g_new + ng;
  w.dense_ready = 0;
  w.f = &f;
  w.p = p;
  w.stats = stats;
  int status = TF_OK, nout = 0, rejected = 0;
  double tt = *t, h = *h_io, err_old = 1e-4;
  long steps = 0;
  *event_index = -1;
  (void)g_old;

  if (rk_eval(&w, x, w.k[0])) { status = TF_EVAL_FAILED; goto done; }
  if (!all_finite(x, nx) || !all_finite(w.k[0], nx)) { status = TF_NONFINITE; goto done; }
  if (call2(&fg, x, p, g_old)) { status = TF_EVAL_FAILED; goto done; }
  stats->validity_evaluations++;

  while (tt < t_stop) {
    /* Samples that fall exactly on the current time (e.g. the very start of a chunk). */
    while ((double)(*k_next) * dt_out <= tt && (double)(*k_next) * dt_out <= t_stop) {
      status = emit_sample(&fy, x, p, (double)(*k_next) * dt_out, nx, ny, out_t, out_x, out_y,
                           max_out, &nout, k_next);
      if (status) goto done;
    }
    if (tt >= t_stop) break;
    if (steps >= max_steps) { status = TF_STEP_FAILED; goto done; }
    if (h > h_max) h = h_max;
    if (h <= 1e-14 * fmax(1.0, fabs(tt))) { status = TF_STEP_FAILED; goto done; }
    double h_prop = h;  /* the controller's proposal, kept when the step is clipped */
    int last = 0;
    if (tt + h >= t_stop) { h = t_stop - tt; last = 1; }

    double err;
    if (rk_step(&w, x, h, rtol, atol, &err)) { status = TF_EVAL_FAILED; goto done; }
    if (!isfinite(err)) {
      /* A non-finite trial: retry smaller; if that cannot help, the state is lost. */
      stats->rejected++;
      h = fmin(h, h_prop) * 0.1;
      rejected = 1;
      if (h <= 1e-14 * fmax(1.0, fabs(tt))) { status = TF_NONFINITE; goto done; }
      continue;
    }
    if (err > 1.0) {
      stats->rejected++;
      h *= fmax(M->fac_min, M->safe * pow(err, -M->expo));
      rejected = 1;
      continue;
    }
    double t_new = last ? t_stop : tt + h;
    steps++;
    stats->steps++;

    /* Validity events on the new state. */
    if (call2(&fg, w.ynew, p, g_new)) { status = TF_EVAL_FAILED; goto done; }
    stats->validity_evaluations++;
    double t_end_step = t_new;
    int ev = -1;
    for (int i = 0; i < ng; i++) {
      if (!(g_new[i] > 0.0)) {
        /* Bisection for the first crossing of g_i on [tt, t_new]. */
        if (rk_dense(&w, x, tt, h)) { status = TF_EVAL_FAILED; goto done; }
        double lo = tt, hi = t_new;
        for (int it = 0; it < 200 && hi - lo > 1e-15 * fmax(1.0, fabs(hi)); it++) {
          double mid = 0.5 * (lo + hi);
          rk_dense_eval(&w, mid, ybis);
          if (call2(&fg, ybis, p, g_bis)) { status = TF_EVAL_FAILED; goto done; }
          stats->validity_evaluations++;
          if (g_bis[i] > 0.0) lo = mid; else hi = mid;
        }
        if (ev < 0 || hi < t_end_step) { ev = i; t_end_step = hi; }
      }
    }
    if (!all_finite(w.ynew, nx) && ev < 0) { status = TF_NONFINITE; }

    /* Output samples inside the step (strictly before an event). */
    while ((double)(*k_next) * dt_out <= t_end_step && (double)(*k_next) * dt_out <= t_stop &&
           !(ev >= 0 && (double)(*k_next) * dt_out >= t_end_step)) {
      double ts = (double)(*k_next) * dt_out;
      if (ts >= t_new) {
        memcpy(ysample, w.ynew, sizeof(double) * nx);
      } else {
        if (rk_dense(&w, x, tt, h)) { status = TF_EVAL_FAILED; goto done; }
        rk_dense_eval(&w, ts, ysample);
      }
      int rc = emit_sample(&fy, ysample, p, ts, nx, ny, out_t, out_x, out_y, max_out, &nout,
                           k_next);
      if (rc) { status = rc; goto done; }
    }
    if (status == TF_NONFINITE) goto done;
    if (ev >= 0) {
      if (rk_dense(&w, x, tt, h)) { status = TF_EVAL_FAILED; goto done; }
      rk_dense_eval(&w, t_end_step, x);
      tt = t_end_step;
      *event_index = ev;
      status = TF_EVENT;
      goto done;
    }
    memcpy(x, w.ynew, sizeof(double) * nx);
    { /* FSAL: the last stage is f(y_new), the next step's first. */
      double *k0 = w.k[0];
      w.k[0] = w.k[M->stages - 1];
      w.k[M->stages - 1] = k0;
    }
    w.dense_ready = 0;
    memcpy(g_old, g_new, sizeof(double) * ng);
    tt = t_new;
    /* PI step-size control (Gustafsson; Hairer, Solving ODEs I, §IV.2). */
    double e = fmax(err, 1e-10);
    double fac = M->safe * pow(e, -(M->expo - M->beta_gain * M->beta)) * pow(err_old, M->beta);
    fac = fmin(M->fac_max, fmax(M->fac_min, fac));
    if (rejected && fac > 1.0) fac = 1.0;
    h *= fac;
    err_old = fmax(err, 1e-4);
    rejected = 0;
    if (last && h < h_prop) h = h_prop;
  }
  /* A final sample exactly at t_stop if the grid lands there. */
  while ((double)(*k_next) * dt_out <= tt + 1e-12 * dt_out &&
         (double)(*k_next) * dt_out <= t_stop + 1e-12 * dt_out) {
    status = emit_sample(&fy, x, p, (double)(*k_next) * dt_out, nx, ny, out_t, out_x, out_y,
                         max_out, &nout, k_next);
    if (status) goto done;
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

/*
 * Integrate from (cur->t, x) towards t_stop with opt->method (0: Dormand–Prince 5(4),
 * 1: DOP853). Output samples are written at grid times k·dt_out for k = cur->k_next,
 * cur->k_next + 1, ... while k·dt_out <= t_stop (and before an event) into out (out->n rows).
 * On return cur->t and x hold the final time and state (the event time on TF_EVENT, with
 * cur->event_index the first validity function to cross zero), cur->h the next step size;
 * stats is added to.
 */
int tf_integrate(const tf_options *opt, const double *p, double *x, double t_stop,
                 tf_cursor *cur, tf_samples *out, tf_stats *stats) {
  return integrate(opt, p, x, t_stop, cur, out, stats);
}

/* ---------------------------------------------------------------------------------------
 * Batches: many runs, each a sequence of chunks as tripfinger.simulate makes them, on
 * `threads` POSIX threads (the runs are independent; each thread takes the next run).
 */
typedef struct {
  tf_run *runs;
  int n_runs;
  int next;                    /* the next run to take (atomic) */
  volatile const int *cancel;  /* nonzero: stop (between chunks) and skip what is left */
  volatile int *done;          /* runs finished (atomic), for the caller's progress */
} batch_t;

static int cancelled(const batch_t *b) { return b->cancel && *b->cancel; }

/* One run: the chunk loop of tripfinger.simulate.simulate (rolling contact: no transitions):
 * t_stop = min((k_next + n_chunk − 1)·dt_out, k_last·dt_out), or t_end once the grid is past
 * k_last; stop at the first code other than TF_OK or at t_end. */
static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void run_one(tf_run *r, const batch_t *b) {
  double t0 = now();
  const tf_options *o = &r->options;
  tf_cursor *cur = &r->cursor;
  tf_stats *st = &r->stats;
  int nx, np, ny, ng;
  tf_sizes(&nx, &np, &ny, &ng);
  r->n_chunks = 0;
  r->code = TF_OK;
  int total = 0;
  while (1) {
    if (cancelled(b)) { r->code = TF_CANCELLED; break; }
    if (r->n_chunks >= r->max_chunks) { r->code = TF_OUT_FULL; break; }
    double t_stop = fmin((double)(cur->k_next + r->n_chunk - 1) * o->dt_out,
                         (double)r->k_last * o->dt_out);
    if (cur->k_next > r->k_last) t_stop = r->t_end;
    tf_options oc = *o;
    long left = r->max_steps - st->steps;
    oc.max_steps = left > 1 ? left : 1;
    tf_samples chunk = {r->samples.t + total, r->samples.x + (size_t)total * nx,
                        r->samples.y + (size_t)total * ny, r->n_chunk + 2, 0};
    if (total + chunk.capacity > r->samples.capacity) { r->code = TF_OUT_FULL; break; }
    int rc = integrate(&oc, r->p, r->x, t_stop, cur, &chunk, st);
    total += chunk.n;
    int j = r->n_chunks++;
    r->chunk_n[j] = chunk.n;
    r->chunk_code[j] = rc;
    r->chunk_cursor[j] = *cur;
    r->chunk_stats[j] = *st;
    r->code = rc;
    if (rc != TF_OK || cur->t >= r->t_end) break;
  }
  r->samples.n = total;
  r->seconds = now() - t0;
}

static void *batch_worker(void *arg) {
  batch_t *b = (batch_t *)arg;
  while (1) {
    int i = __atomic_fetch_add(&b->next, 1, __ATOMIC_RELAXED);
    if (i >= b->n_runs) break;
    tf_run *r = &b->runs[i];
    if (cancelled(b)) {
      r->n_chunks = 0;
      r->samples.n = 0;
      r->code = TF_CANCELLED;
      r->seconds = 0.0;
    } else {
      run_one(r, b);
    }
    if (b->done) __atomic_add_fetch(b->done, 1, __ATOMIC_RELAXED);
  }
  return NULL;
}

/* Integrate runs[0 .. n_runs) on `threads` threads (at least 1; more than n_runs is clipped).
 * Each run's results are in its own tf_run (code, cursor, stats, samples, chunk records).
 * Returns 0, or TF_EVAL_FAILED when no thread could be started (then nothing ran). */
int tf_integrate_batch(tf_run *runs, int n_runs, int threads, volatile const int *cancel,
                       volatile int *done) {
  batch_t b = {runs, n_runs, 0, cancel, done};
  if (threads > n_runs) threads = n_runs;
  if (threads <= 1) {
    batch_worker(&b);
    return 0;
  }
  pthread_t *tid = (pthread_t *)malloc(sizeof(pthread_t) * (size_t)threads);
  if (!tid) return TF_EVAL_FAILED;
  int started = 0;
  for (int i = 0; i < threads; i++)
    if (pthread_create(&tid[started], NULL, batch_worker, &b) == 0) started++;
  if (started == 0) batch_worker(&b);  /* no thread: the caller's thread does the work */
  for (int i = 0; i < started; i++) pthread_join(tid[i], NULL);
  free(tid);
  return 0;
}
