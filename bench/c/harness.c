/* The harness guard of the benchmark: a function with the interface CasADi generates, which
 * does nothing but write its one result. The bench calls it through exactly the path it calls
 * CasADi's laws through, on the paper tracking law's inputs (its sizes are that law's), so its
 * time is the harness's own cost per call, which the bench reports and holds under 1 ns.
 * It lives in its own translation unit so gcc cannot see into it from the caller. */

typedef long long int casadi_int;

int paper_tracking_uc_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw,
                           casadi_int *sz_w);
const casadi_int *paper_tracking_uc_sparsity_in(casadi_int i);

int harness_empty_uc(const double **arg, double **res, casadi_int *iw, double *w, int mem);
int harness_empty_uc_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw,
                          casadi_int *sz_w);
const casadi_int *harness_empty_uc_sparsity_in(casadi_int i);

int harness_empty_uc(const double **arg, double **res, casadi_int *iw, double *w, int mem) {
  (void)arg;
  (void)iw;
  (void)w;
  (void)mem;
  if (res[0]) res[0][0] = 0.0;
  return 0;
}

int harness_empty_uc_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw,
                          casadi_int *sz_w) {
  return paper_tracking_uc_work(sz_arg, sz_res, sz_iw, sz_w);
}

const casadi_int *harness_empty_uc_sparsity_in(casadi_int i) {
  return paper_tracking_uc_sparsity_in(i);
}

/* The floor the guard measures against: the empty function called from a loop in C, through a
 * function pointer as a C caller of a CasADi function would, each point's arguments laid out
 * before (args[i] is point i's `arg`). What a caller in Rust adds on top of this is the
 * harness's own cost. */
typedef int (*casadi_function)(const double **arg, double **res, casadi_int *iw, double *w,
                               int mem);

int harness_loop(casadi_function f, const double **const *args, casadi_int n, double *out,
                 casadi_int *iw, double *w);

int harness_loop(casadi_function f, const double **const *args, casadi_int n, double *out,
                 casadi_int *iw, double *w) {
  int status = 0;
  for (casadi_int i = 0; i < n; i++) {
    double *res[1] = {out + i};
    status |= f((const double **)args[i], res, iw, w, 0);
  }
  return status;
}
