/* Return codes of tf_integrate (derive/statuses.py). */
#ifndef TF_STATUS_H
#define TF_STATUS_H
#define TF_OK          0  /* reached t_stop */
#define TF_EVENT       1  /* a validity function crossed zero; *t is its located time */
#define TF_NONFINITE   2  /* the state or its derivative became non-finite */
#define TF_STEP_FAILED 3  /* step size underflow or too many steps */
#define TF_EVAL_FAILED 4  /* a generated function returned an error (work memory could not be allocated) */
#define TF_OUT_FULL    5  /* output buffer full before t_stop (caller passes a larger one) */
#endif
