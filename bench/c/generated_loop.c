/* backstep's generated C called from a loop in C, as a C caller calls it and as the bench
 * calls CasADi's C (harness.c): each point's arguments laid out before the loop, each law in
 * its own translation unit, so every call is a real call. A loop in Rust calling the C
 * through a function pointer added 2 to 6 ns a call, a fifth of the paper's barrier law. */

#include "chain8.h"
#include "paper.h"
#include "sixth_order.h"

/* One point's arguments, as bench/src/generated_c.rs's `CPoint` lays them out. */
typedef struct {
    const double *x;
    const double *y_d;
    const double *y_lo;
    const double *y_hi;
    const double *k;
    const double *params;
    const void *actuator;
    double u;
    double delta;
} bench_point;

/* For one prefix: u_c of n points into out[0..n), by the checked commands (the status codes
 * or-ed) and by the unchecked ones, of either law. */
#define BENCH_LOOPS(p)                                                                         \
    int bench_##p##_tracking(const bench_point *points, long n, double *out);                 \
    int bench_##p##_constrained(const bench_point *points, long n, double *out);              \
    void bench_##p##_tracking_unchecked(const bench_point *points, long n, double *out);      \
    void bench_##p##_constrained_unchecked(const bench_point *points, long n, double *out);   \
    int bench_##p##_tracking(const bench_point *points, long n, double *out) {                \
        int status = 0;                                                                        \
        for (long i = 0; i < n; i++) {                                                         \
            const bench_point *a = &points[i];                                                 \
            status |= p##_tracking_command(a->x, a->u, a->y_d, a->k, a->params,                \
                                           (const p##_actuator *)a->actuator, &out[i]);        \
        }                                                                                      \
        return status;                                                                         \
    }                                                                                          \
    int bench_##p##_constrained(const bench_point *points, long n, double *out) {             \
        int status = 0;                                                                        \
        for (long i = 0; i < n; i++) {                                                         \
            const bench_point *a = &points[i];                                                 \
            status |= p##_constrained_command(a->x, a->u, a->y_d, a->y_lo, a->y_hi, a->k,      \
                                              a->delta, a->params,                             \
                                              (const p##_actuator *)a->actuator, &out[i]);     \
        }                                                                                      \
        return status;                                                                         \
    }                                                                                          \
    void bench_##p##_tracking_unchecked(const bench_point *points, long n, double *out) {     \
        for (long i = 0; i < n; i++) {                                                         \
            const bench_point *a = &points[i];                                                 \
            p##_tracking_command_unchecked(a->x, a->u, a->y_d, a->k, a->params,                \
                                           (const p##_actuator *)a->actuator, &out[i]);        \
        }                                                                                      \
    }                                                                                          \
    void bench_##p##_constrained_unchecked(const bench_point *points, long n, double *out) {  \
        for (long i = 0; i < n; i++) {                                                         \
            const bench_point *a = &points[i];                                                 \
            p##_constrained_command_unchecked(a->x, a->u, a->y_d, a->y_lo, a->y_hi, a->k,      \
                                              a->delta, a->params,                             \
                                              (const p##_actuator *)a->actuator, &out[i]);     \
        }                                                                                      \
    }

BENCH_LOOPS(paper)
BENCH_LOOPS(sixth_order)
BENCH_LOOPS(chain8)
