/* `make bench` helper: time any generated CasADi function of a model library in a C loop.
 *
 * bench.py compiles this file into a small library and passes it the addresses of a
 * function and its work-size query (e.g. `outputs` and `outputs_work` of the tripfinger
 * model library), so that rhs, outputs and validity are timed the same way, without any
 * Python in the loop. It is the bench's own library: the model library a user compiles
 * carries no timing loop.
 */
#include <stdlib.h>

typedef long long int casadi_int;
typedef int (*casadi_fn)(const double **, double **, casadi_int *, double *, int);
typedef int (*casadi_work)(casadi_int *, casadi_int *, casadi_int *, casadi_int *);

/* n evaluations of fn(x, p) -> out (first output only); returns out[0] summed (so the loop
 * cannot be optimised away), or -1 when the work arrays cannot be allocated. */
double tf_bench_loop(casadi_fn fn, casadi_work work, const double *x, const double *p,
                     double *out, long n) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  const double **arg = calloc((size_t)(sz_arg > 2 ? sz_arg : 2), sizeof(double *));
  double **res = calloc((size_t)(sz_res > 1 ? sz_res : 1), sizeof(double *));
  casadi_int *iw = malloc(sizeof(casadi_int) * (size_t)(sz_iw > 0 ? sz_iw : 1));
  double *w = malloc(sizeof(double) * (size_t)(sz_w > 0 ? sz_w : 1));
  double acc = -1.0;
  if (arg && res && iw && w) {
    acc = 0.0;
    for (long i = 0; i < n; i++) {
      arg[0] = x;
      arg[1] = p;
      res[0] = out;
      fn(arg, res, iw, w, 0);
      acc += out[0];
    }
  }
  free(arg);
  free(res);
  free(iw);
  free(w);
  return acc;
}
