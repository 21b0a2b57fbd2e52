/* The compiled integrator's call interface as data: the structs tf_integrate and
 * tf_integrate_batch take, declared once here and mirrored field by field by the ctypes
 * Structures of tripfinger/compiled/integrator_abi.py (tests/test_integrator_abi.py reads this file
 * and checks the two agree: names, types, order).
 *
 * Conventions: every field is a double, a long or an int (no padding surprises beyond the
 * platform's C ABI, which ctypes follows). The return codes below are mirrored by
 * integrator_abi.C_STATUSES, each with the run status it stands for (the same test checks them).
 */
#ifndef TF_INTEGRATOR_H
#define TF_INTEGRATOR_H

/* Return codes of tf_integrate (and of each run of tf_integrate_batch). */
#define TF_OK          0  /* reached t_stop */
#define TF_EVENT       1  /* a validity function crossed zero; *t is its located time */
#define TF_NONFINITE   2  /* the state or its derivative became non-finite */
#define TF_STEP_FAILED 3  /* step size underflow or too many steps */
#define TF_EVAL_FAILED 4  /* a generated function returned an error (work memory could not be allocated) */
#define TF_OUT_FULL    5  /* output buffer full before t_stop (caller passes a larger one) */
/* A batch run stopped by the caller (tf_integrate_batch's cancel flag). */
#define TF_CANCELLED (-1)

/* How to integrate: the method and its tolerances, the output grid, the step limits. */
typedef struct tf_options {
  int method;          /* 0: Dormand–Prince 5(4), 1: DOP853 */
  double rtol;         /* relative tolerance of the error norm */
  double atol;         /* absolute tolerance of the error norm */
  double dt_out;       /* output samples at k·dt_out */
  double h_max;        /* largest step */
  long max_steps;      /* accepted steps allowed in one call */
} tf_options;

/* Where an integration stands; read and advanced by each call. */
typedef struct tf_cursor {
  double t;            /* time of the state x */
  double h;            /* the next step size to try */
  long k_next;         /* grid index of the next output sample */
  int event_index;     /* on TF_EVENT: the first validity function to cross zero, else -1 */
} tf_cursor;

/* Counters, added to by each call. */
typedef struct tf_stats {
  long steps;                 /* accepted steps */
  long rejected;              /* rejected trial steps */
  long rhs_evaluations;       /* right-hand-side evaluations */
  long validity_evaluations;  /* validity-function evaluations */
} tf_stats;

/* Where output samples go: sample j is t[j], x[j·nx ..], y[j·ny ..], j < capacity. */
typedef struct tf_samples {
  double *t;
  double *x;
  double *y;
  int capacity;        /* rows the buffers hold */
  int n;               /* rows written by the last call (set by the call) */
} tf_samples;

/* One run of a batch: integrated from t = 0 to t_end in chunks of n_chunk output samples,
 * each chunk one tf_integrate call exactly as tripfinger.run.simulate makes them, so that a batch
 * run is bit-identical to the same run made alone. The run stops at the first chunk whose
 * code is not TF_OK, or at t_end. */
typedef struct tf_run {
  tf_options options;
  const double *p;     /* parameters */
  double *x;           /* initial state in, final state out */
  double t_end;        /* the run's end */
  long k_last;         /* grid index of the last sample at or before t_end */
  int n_chunk;         /* output samples per chunk */
  long max_steps;      /* accepted steps of the whole run */
  tf_samples samples;  /* every sample of the run; capacity ≥ all samples + n_chunk + 2 */
  int *chunk_n;        /* per chunk: samples it wrote */
  int *chunk_code;     /* per chunk: its return code */
  tf_cursor *chunk_cursor;  /* per chunk: the cursor after it */
  tf_stats *chunk_stats;    /* per chunk: the counters after it (cumulative) */
  int max_chunks;      /* rows of the chunk_* arrays */
  int n_chunks;        /* chunks made (set by the call) */
  int code;            /* the last chunk's code (set by the call) */
  tf_cursor cursor;    /* the final cursor (set by the call) */
  tf_stats stats;      /* the run's counters (set by the call) */
  double seconds;      /* the run's wall time in the call, s (set by the call) */
} tf_run;

int tf_integrate(const tf_options *opt, const double *p, double *x, double t_stop,
                 tf_cursor *cur, tf_samples *out, tf_stats *stats);
int tf_integrate_batch(tf_run *runs, int n_runs, int threads, volatile const int *cancel,
                       volatile int *done);

#endif
