/* ---- The runtime's numerics, ported from backstep-runtime line for line, so that an FMU's
 * loop computes what `backstep simulate` computes: the Dormand-Prince 5(4) integrator
 * (integrate.rs), the actuator's exact flow for gamma = 2 (actuator.rs, HeldCommand), its
 * bounded coordinate for other gamma (BoundedInput), the filter's backward-Euler step
 * (Actuator::step), and the reference kinds' jets (reference.rs). Every function is static:
 * the library exports the standard's functions and nothing else. ---- */

/* The actuator constants, as the law reads them, with the spec's exponent gamma. */
typedef struct {
    double u_min, u_max, p1, p2, gamma;
} bs_actuator;

/* The actuator's constants as the FMU's parameters hold them, with the spec's gamma. */
static bs_actuator bs_actuator_of(const double *v) {
    bs_actuator a;
    a.u_min = v[VR_U_MIN];
    a.u_max = v[VR_U_MAX];
    a.p1 = v[VR_P1];
    a.p2 = v[VR_P2];
    a.gamma = BS_GAMMA;
    return a;
}

/* x^gamma for h(u): by one multiplication for gamma = 2, as the runtime does. */
static double bs_power(double x, double gamma) {
    return gamma == 2.0 ? x * x : pow(x, gamma);
}

/* h(u) = 1 - (u / bound)^gamma, bound u_max above 0 and u_min at or below it. */
static double bs_h(const bs_actuator *a, double u) {
    double bound = u > 0.0 ? a->u_max : a->u_min;
    return 1.0 - bs_power(u / bound, a->gamma);
}

/* u' = p1 h(u) u_c - p1 p2 u. */
static double bs_rate(const bs_actuator *a, double u, double u_c) {
    return a->p1 * bs_h(a, u) * u_c - a->p1 * a->p2 * u;
}

/* Theorem 1's interval for |u_c| <= xi: b (xi / (xi + p2 |b|))^(1/gamma) at b = u_min, u_max. */
static void bs_theorem1_interval(const bs_actuator *a, double xi, double *lo, double *hi) {
    *lo = a->u_min * pow(xi / (xi + a->p2 * fabs(a->u_min)), 1.0 / a->gamma);
    *hi = a->u_max * pow(xi / (xi + a->p2 * fabs(a->u_max)), 1.0 / a->gamma);
}

/* The float next to v toward zero: what the runtime's `toward_zero` gives. */
static double bs_toward_zero(double v) {
    return nextafter(v, 0.0);
}

/* The filter's step: u advanced over dt with u_c held, by backward Euler, the root of
 * v - u - dt rate(v, u_c) found by bisection inside Theorem 1's bracket (Actuator::step). The
 * caller has checked u_min < u < u_max, u_c finite and dt > 0. */
static double bs_actuator_step(const bs_actuator *a, double u, double u_c, double dt) {
    double inner_lo, inner_hi, lo, hi, v;
    int i;
    bs_theorem1_interval(a, fabs(u_c), &inner_lo, &inner_hi);
    lo = u < inner_lo ? u : inner_lo;
    hi = u > inner_hi ? u : inner_hi;
    if (lo - u - dt * bs_rate(a, lo, u_c) >= 0.0) {
        v = lo;
    } else if (hi - u - dt * bs_rate(a, hi, u_c) <= 0.0) {
        v = hi;
    } else {
        for (i = 0; i < 2200; ++i) {
            double mid = lo + 0.5 * (hi - lo);
            if (mid <= lo || mid >= hi) {
                break;
            }
            if (mid - u - dt * bs_rate(a, mid, u_c) < 0.0) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        v = lo + 0.5 * (hi - lo);
    }
    if (v >= a->u_max) {
        return bs_toward_zero(a->u_max);
    }
    if (v <= a->u_min) {
        return bs_toward_zero(a->u_min);
    }
    return v;
}

/* ---- Dormand-Prince 5(4), the adaptive integrator of the runtime's sampled loop ---- */

typedef struct {
    double rtol, atol, max_step, min_step;
} bs_tolerances;

/* What an integration ended with. */
#define BS_INTEGRATED 0
#define BS_NON_FINITE 1
#define BS_STALLED 2
#define BS_TOO_MANY_STEPS 3

/* The most steps, accepted and rejected, one interval may take (integrate.rs's MAX_STEPS). */
#define BS_MAX_STEPS 10000000UL
/* The largest state an FMU integrates: the plant with its actuator's coordinate. */
#define BS_MAX_DIM (BS_ORDER + 1)

static const double bs_nodes[7] = {0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0};
static const double bs_a[7][6] = {
    {0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0},
    {44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0},
    {19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0},
    {9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0},
    {35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0},
};
static const double bs_b4[7] = {
    5179.0 / 57600.0, 0.0, 7571.0 / 16695.0, 393.0 / 640.0, -92097.0 / 339200.0, 187.0 / 2100.0, 1.0 / 40.0,
};

/* The vector field of an integration: dz = f(t, z), with the caller's context. */
typedef void (*bs_field)(void *context, double t, const double *z, double *dz);

/* Stage s's time: the step's end itself at c = 1, so that a step landing on t1 reads t1. */
static double bs_stage_time(int s, double t, double end, double h) {
    return bs_nodes[s] == 1.0 ? end : t + bs_nodes[s] * h;
}

/* The next step after one with error estimate err. */
static int bs_next_step(double h, double err, const bs_tolerances *tol, double *next) {
    double factor;
    if (err == 0.0) {
        factor = 5.0;
    } else {
        factor = 0.9 * pow(err, -0.2);
        factor = factor < 0.2 ? 0.2 : (factor > 5.0 ? 5.0 : factor);
    }
    *next = h * factor;
    return *next < tol->min_step ? BS_STALLED : BS_INTEGRATED;
}

/* z moved from t0 to t1 (integrate.rs's `integrate`, the first stage evaluated afresh):
 * BS_INTEGRATED, or why not, with *t_fail where it stopped. */
static int bs_dormand_prince(bs_field f, void *context, double t0, double t1, double *y, int n,
                             const bs_tolerances *tol, double *t_fail) {
    double k[7][BS_MAX_DIM], stage[BS_MAX_DIM], y5[BS_MAX_DIM];
    double t = t0, h, swap;
    unsigned long attempts = 0;
    int i, j, s;
    h = fabs(t1 - t0) < tol->max_step ? fabs(t1 - t0) : tol->max_step;
    h = h > tol->min_step ? h : tol->min_step;
    f(context, t, y, k[0]);
    while (t < t1) {
        double end, err = 0.0;
        int lands, finite = 1;
        if (++attempts > BS_MAX_STEPS) {
            *t_fail = t;
            return BS_TOO_MANY_STEPS;
        }
        h = h < tol->max_step ? h : tol->max_step;
        lands = t1 - t - h <= 8.0 * DBL_EPSILON * fabs(t1);
        if (lands) {
            h = t1 - t;
        }
        end = lands ? t1 : t + h;
        for (s = 1; s < 7; ++s) {
            double newest = h * bs_a[s][s - 1];
            for (i = 0; i < n; ++i) {
                double older = 0.0;
                for (j = 0; j < s - 1; ++j) {
                    older += bs_a[s][j] * k[j][i];
                }
                stage[i] = (y[i] + h * older) + newest * k[s - 1][i];
            }
            f(context, bs_stage_time(s, t, end, h), stage, k[s]);
        }
        for (i = 0; i < n; ++i) {
            double y4 = 0.0, scale, fifth = stage[i];
            for (j = 0; j < 7; ++j) {
                y4 += bs_b4[j] * k[j][i];
            }
            y4 = y[i] + h * y4;
            y5[i] = fifth;
            scale = tol->atol + tol->rtol * fmax(fabs(y[i]), fabs(fifth));
            err = fmax(err, fabs((fifth - y4) / scale));
            finite = finite && isfinite(fifth);
        }
        if (!isfinite(err) || !finite) {
            if (h <= tol->min_step) {
                *t_fail = t;
                return BS_NON_FINITE;
            }
            h = h * 0.1 > tol->min_step ? h * 0.1 : tol->min_step;
            continue;
        }
        if (err <= 1.0) {
            t = end;
            for (i = 0; i < n; ++i) {
                y[i] = y5[i];
                swap = k[0][i];
                k[0][i] = k[6][i];
                k[6][i] = swap;
            }
        }
        if (t < t1 && bs_next_step(h, err, tol, &h) != BS_INTEGRATED) {
            *t_fail = t;
            return BS_STALLED;
        }
    }
    return BS_INTEGRATED;
}

/* ---- The physical actuator's exact flow with u_c held, for gamma = 2 (HeldCommand) ---- */

/* One side's closed form: u(s) = u0 + gain m / (1 - scale m), m = e^(lambda s) - 1. */
typedef struct {
    double equilibrium, u0, w0, a, lambda, scale, gain;
} bs_segment;

static bs_segment bs_segment_new(double p1, double p2, double bound, double u_c, double u0) {
    bs_segment g;
    double a = -p1 * u_c / (bound * bound), b = -p1 * p2, c = p1 * u_c;
    double root = sqrt(b * b - 4.0 * a * c);
    double reciprocal = 1.0 / (root * (root - b));
    g.equilibrium = 2.0 * c * root * reciprocal;
    g.u0 = u0;
    g.w0 = u0 - g.equilibrium;
    g.a = a;
    g.lambda = -root;
    g.scale = -a * g.w0 * (root - b) * reciprocal;
    g.gain = g.w0 * (1.0 + g.scale);
    return g;
}

static double bs_segment_at_exponential(const bs_segment *g, double m) {
    return g->u0 + g->gain * m / (1.0 - g->scale * m);
}

static double bs_segment_at(const bs_segment *g, double s) {
    return bs_segment_at_exponential(g, expm1(g->lambda * s));
}

/* When u reaches 0, if it does; infinite when it does not. */
static double bs_segment_crossing(const bs_segment *g) {
    double m;
    int crosses = (g->u0 > 0.0 && g->equilibrium < 0.0) || (g->u0 < 0.0 && g->equilibrium > 0.0);
    if (!crosses) {
        return HUGE_VAL;
    }
    m = -g->u0 / (g->w0 * (1.0 - g->a * g->equilibrium / g->lambda));
    return (m > -1.0 && m < 0.0) ? log1p(m) / g->lambda : 0.0;
}

typedef struct {
    bs_segment first, second;
    double crossing, lo, hi;
} bs_held;

/* The flow from u0 with u_c held; [lo, hi] is Theorem 1's interval for the command bound. */
static bs_held bs_held_new(const bs_actuator *act, double lo, double hi, double u0, double u_c) {
    bs_held f;
    int above = u0 > 0.0 || (u0 == 0.0 && u_c > 0.0);
    double here = above ? act->u_max : act->u_min, other = above ? act->u_min : act->u_max;
    f.first = bs_segment_new(act->p1, act->p2, here, u_c, u0);
    f.crossing = bs_segment_crossing(&f.first);
    f.second = isfinite(f.crossing) ? bs_segment_new(act->p1, act->p2, other, u_c, 0.0) : f.first;
    f.lo = lo;
    f.hi = hi;
    return f;
}

static double bs_clamp(double v, double lo, double hi) {
    return v < lo ? lo : (v > hi ? hi : v);
}

static double bs_held_start(const bs_held *f) {
    return bs_clamp(0.0 < f->crossing ? f->first.u0 : f->second.u0, f->lo, f->hi);
}

static double bs_held_at(const bs_held *f, double s) {
    double u = s < f->crossing ? bs_segment_at(&f->first, s) : bs_segment_at(&f->second, s - f->crossing);
    return bs_clamp(u, f->lo, f->hi);
}

static double bs_compose(double a, double b) {
    return a + b + a * b;
}

/* u at one Dormand-Prince step's stage times from the sample, from two exponentials. */
static void bs_held_at_stages(const bs_held *f, double h, double u[7]) {
    double tenth, fifth, three_tenths, two_fifths, four_fifths, whole, eight_ninths;
    int s;
    if (!(h < f->crossing)) {
        for (s = 0; s < 7; ++s) {
            u[s] = bs_held_at(f, bs_nodes[s] * h);
        }
        return;
    }
    tenth = expm1(f->first.lambda * (h / 10.0));
    fifth = bs_compose(tenth, tenth);
    three_tenths = bs_compose(fifth, tenth);
    two_fifths = bs_compose(fifth, fifth);
    four_fifths = bs_compose(two_fifths, two_fifths);
    whole = bs_compose(four_fifths, fifth);
    eight_ninths = expm1(f->first.lambda * (h * (8.0 / 9.0)));
    u[0] = bs_held_start(f);
    u[1] = bs_clamp(bs_segment_at_exponential(&f->first, fifth), f->lo, f->hi);
    u[2] = bs_clamp(bs_segment_at_exponential(&f->first, three_tenths), f->lo, f->hi);
    u[3] = bs_clamp(bs_segment_at_exponential(&f->first, four_fifths), f->lo, f->hi);
    u[4] = bs_clamp(bs_segment_at_exponential(&f->first, eight_ninths), f->lo, f->hi);
    u[5] = bs_clamp(bs_segment_at_exponential(&f->first, whole), f->lo, f->hi);
    u[6] = u[5];
}

/* ---- The bounded coordinate w of the physical actuator, for gamma other than 2 ---- */

typedef struct {
    double center, radius, lo, hi;
} bs_bounded;

static bs_bounded bs_bounded_new(double lo, double hi) {
    bs_bounded b;
    b.center = 0.5 * (lo + hi);
    b.radius = 0.5 * (hi - lo);
    b.lo = lo;
    b.hi = hi;
    return b;
}

static double bs_bounded_input_at(const bs_bounded *b, double w, double m) {
    double tanh_w = copysign(-m / (2.0 + m), w);
    return bs_clamp(b->center + b->radius * tanh_w, b->lo, b->hi);
}

static double bs_bounded_input(const bs_bounded *b, double w) {
    return bs_bounded_input_at(b, w, expm1(-2.0 * fabs(w)));
}

/* u and w' together, from one exponential. */
static void bs_bounded_input_and_rate(const bs_bounded *b, const bs_actuator *a, double w, double u_c,
                                      double *u, double *w_rate) {
    double m = expm1(-2.0 * fabs(w));
    double sech_squared = 4.0 * (1.0 + m) / ((2.0 + m) * (2.0 + m));
    *u = bs_bounded_input_at(b, w, m);
    *w_rate = bs_rate(a, *u, u_c) / (b->radius * sech_squared);
}

/* ---- The reference kinds' derivatives (reference.rs) ---- */

/* The k-th derivative of a sinusoid from sin and cos of its phase, scale = A w^k. */
static double bs_sinusoid_term(double offset, double sin_phase, double cos_phase, double scale, int k) {
    double wave;
    switch (k % 4) {
    case 0:
        wave = sin_phase;
        break;
    case 1:
        wave = cos_phase;
        break;
    case 2:
        wave = -sin_phase;
        break;
    default:
        wave = -cos_phase;
        break;
    }
    return k == 0 ? offset + scale * wave : scale * wave;
}

/* The jet of offset + A sin(w t + phase), added into jet[0..len). */
static void bs_sinusoid_jet(double offset, double amplitude, double frequency, double phase, double t,
                            double *jet, int len) {
    double argument = frequency * t + phase, scale = amplitude;
    double s = sin(argument), c = cos(argument);
    int k;
    for (k = 0; k < len; ++k) {
        jet[k] += bs_sinusoid_term(offset, s, c, scale, k);
        scale *= frequency;
    }
}

/* The k-th derivative of sum_j c_j t^j, by Horner's rule from the top. */
static double bs_polynomial_derivative(const double *coefficients, int count, double t, int k) {
    double sum = 0.0;
    int j, i;
    for (j = count - 1; j >= k; --j) {
        double falling = 1.0;
        for (i = j - k + 1; i <= j; ++i) {
            falling *= (double)i;
        }
        sum = sum * t + coefficients[j] * falling;
    }
    return sum;
}

static double bs_binomial(int n, int k) {
    double c = 1.0;
    int i;
    k = k < n - k ? k : n - k;
    for (i = 0; i < k; ++i) {
        c = c * (double)(n - i) / (double)(i + 1);
    }
    return c;
}

static double bs_falling(int from, int count) {
    double product = 1.0;
    int i;
    for (i = 0; i < count; ++i) {
        product *= (double)(from - i);
    }
    return product;
}

/* The k-th derivative of the smooth step from `from` to `to` over [start, start + duration],
 * of smoothness m (SmoothStep::derivative). */
static double bs_smooth_step_derivative(double from, double to, double start, double duration, int m,
                                        double t, int k) {
    double tau = (t - start) / duration, rise = to - from, sum = 0.0;
    int order, j;
    if (tau <= 0.0 || tau >= 1.0) {
        if (k != 0) {
            return 0.0;
        }
        return tau <= 0.0 ? from : to;
    }
    if (k == 0) {
        int degree = 2 * m + 1;
        for (j = m + 1; j <= degree; ++j) {
            sum += bs_binomial(degree, j) * pow(tau, (double)j) * pow(1.0 - tau, (double)(degree - j));
        }
        return from + rise * sum;
    }
    order = k - 1;
    if (order > 2 * m) {
        return 0.0;
    }
    for (j = order - m > 0 ? order - m : 0; j <= (order < m ? order : m); ++j) {
        int i = order - j;
        double left = bs_falling(m, j) * pow(tau, (double)(m - j));
        double sign = i % 2 == 0 ? 1.0 : -1.0;
        double right = sign * bs_falling(m, i) * pow(1.0 - tau, (double)(m - i));
        sum += bs_binomial(order, j) * left * right;
    }
    return rise * ((double)(2 * m + 1) * bs_binomial(2 * m, m)) * sum / pow(duration, (double)k);
}
