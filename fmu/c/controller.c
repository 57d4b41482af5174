/* ---- The sampled controller (SampledController): at each communication point it reads the
 * inputs, computes u_c, clamps it to |u_c| <= xi and outputs it (direct feedthrough); a
 * step then advances its own state over the sample period: the estimates of an adaptive law
 * (theta_hat += Ts theta_hat', held after a clamped sample, projected onto the scenario's
 * box), and the filter's actuator (one backward-Euler step). ---- */

typedef struct {
    /* Every variable's value, indexed by value reference. */
    double v[BS_VAR_COUNT];
    /* The samples taken since the start: the time is t_k = start + k Ts, formed afresh. */
    unsigned long k;
    double start;
    /* The filter's actuator state, which the plant holds over the sample. */
    double u;
    double theta_hat[BS_ESTIMATE_SLOTS];
    /* The outputs of the current inputs: computed once per communication point. */
    int computed;
    int clamped;
    double theta_hat_dot[BS_ESTIMATE_SLOTS];
} bs_core;

static double bs_core_time(const bs_core *c) {
    return c->start + (double)c->k * BS_PERIOD;
}

static bs_actuator bs_core_actuator(const bs_core *c) {
    return bs_actuator_of(c->v);
}

/* The state a run starts from, the parameters' and inputs' values aside. */
static void bs_core_restart(bs_core *c, double start) {
    int i;
    c->k = 0;
    c->start = start;
    c->computed = 0;
    c->clamped = 0;
    c->u = BS_FILTER ? c->v[VR_U_START] : 0.0;
    for (i = 0; i < BS_ESTIMATES; ++i) {
        c->theta_hat[i] = BS_ADAPTIVE ? c->v[VR_THETA_START + i] : 0.0;
        c->theta_hat_dot[i] = 0.0;
    }
}

/* The checks that span parameters, made when initialization ends: the filter's start inside
 * Theorem 1's interval, the estimates' inside the projection's box. */
static int bs_core_check_start(const bs_core *c, char *why, size_t size) {
    int i;
    if (BS_FILTER) {
        bs_actuator a = bs_core_actuator(c);
        double lo, hi, u0 = c->v[VR_U_START];
        bs_theorem1_interval(&a, c->v[VR_XI], &lo, &hi);
        if (!(u0 >= lo && u0 <= hi)) {
            snprintf(why, size, "%s = %.17g is outside Theorem 1's interval [%.17g, %.17g] for xi = %.17g; give a start inside it",
                     bs_variables[VR_U_START].name, u0, lo, hi, c->v[VR_XI]);
            return 0;
        }
    }
    for (i = 0; BS_HAS_PROJECTION && i < BS_ESTIMATES; ++i) {
        double start = c->v[VR_THETA_START + i];
        if (!(start >= bs_projection_lo[i] && start <= bs_projection_hi[i])) {
            snprintf(why, size, "%s = %.17g is outside the projection's box [%.17g, %.17g]; give a start inside it",
                     bs_variables[VR_THETA_START + i].name, start, bs_projection_lo[i], bs_projection_hi[i]);
            return 0;
        }
    }
    return 1;
}

/* What a law's status code means, for the logger. */
static void bs_law_refusal(const bs_core *c, int status, double t, char *why, size_t size) {
    switch (status) {
    case BS_LAW_U_OUTSIDE_BOUNDS:
        snprintf(why, size, "at t = %.17g: the actuator's u = %.17g is not strictly inside (u_min, u_max) = (%.17g, %.17g), where the law is defined",
                 t, BS_FILTER ? c->u : c->v[VR_U_MEASURED], c->v[VR_U_MIN], c->v[VR_U_MAX]);
        break;
    case BS_LAW_SINGULAR_INPUT_GAIN:
        snprintf(why, size, "at t = %.17g: the law is undefined at this state: an input gain g_i(x) is 0 or not finite, and the law divides by it", t);
        break;
    case BS_LAW_NON_FINITE:
        snprintf(why, size, "at t = %.17g: the state, the reference or a signal of the law is NaN or infinite", t);
        break;
    case BS_LAW_OUTPUT_OUTSIDE_BOUNDS:
        snprintf(why, size, "at t = %.17g: the output y = %.17g or the reference is not strictly inside the bounds (%.17g, %.17g), outside which the barrier law is undefined",
                 t, c->v[VR_X], BS_BARRIER ? c->v[VR_Y_LO] : 0.0, BS_BARRIER ? c->v[VR_Y_HI] : 0.0);
        break;
    default:
        snprintf(why, size, "at t = %.17g: a parameter is outside the law's domain (a gain, p1 or p2 <= 0, u_min >= 0, u_max <= 0 or delta <= 0)", t);
        break;
    }
}

/* The outputs at the current communication point, from the inputs as they are set. */
static int bs_core_outputs(bs_core *c, char *why, size_t size) {
    double t = bs_core_time(c), requested = 0.0, lyapunov = 0.0, xi = c->v[VR_XI];
    double u = BS_FILTER ? c->u : c->v[VR_U_MEASURED];
    int status;
    if (c->computed) {
        return 1;
    }
    status = bs_law(c->v, u, c->theta_hat, t, &requested, &lyapunov, c->theta_hat_dot);
    if (status != BS_LAW_OK) {
        bs_law_refusal(c, status, t, why, size);
        return 0;
    }
    if (!isfinite(requested)) {
        snprintf(why, size, "at t = %.17g: the law's command is not finite", t);
        return 0;
    }
    c->v[VR_U_C_REQUESTED] = requested;
    c->v[VR_U_C] = bs_clamp(requested, -xi, xi);
    c->clamped = c->v[VR_U_C] != requested;
    c->v[VR_V] = lyapunov;
    /* The filter's u and the estimates are bs_core_time_outputs', written with the time. */
    c->computed = 1;
    return 1;
}

/* The outputs that depend on time and state alone (y_d, the bounds, the estimates, the
 * filter's u), written whenever the time or the state moves, so that they are read even where
 * the law is undefined. */
static void bs_core_time_outputs(bs_core *c) {
    bs_write_time_outputs(c->v, bs_core_time(c));
    if (BS_FILTER) {
        c->v[VR_U_FILTER] = c->u;
    }
    {
        int i;
        for (i = 0; i < BS_ESTIMATES && BS_ADAPTIVE; ++i) {
            c->v[VR_THETA_HAT + i] = c->theta_hat[i];
        }
    }
}

/* One sample period from t: the sample's outputs computed if they were not, then the
 * controller's own state advanced to t + Ts. Nothing changes on a refusal. */
static int bs_core_step(bs_core *c, char *why, size_t size) {
    /* The interval as the runtime's loop forms it: t_{k+1} - t_k, at most Ts. */
    double t = bs_core_time(c), t_next = c->start + (double)(c->k + 1) * BS_PERIOD;
    double h = t_next - t < BS_PERIOD ? t_next - t : BS_PERIOD;
    int i;
    if (!bs_core_outputs(c, why, size)) {
        return 0;
    }
    if (BS_FILTER) {
        bs_actuator a = bs_core_actuator(c);
        if (!(c->u > a.u_min && c->u < a.u_max)) {
            snprintf(why, size, "the filter's u = %.17g is not strictly inside (u_min, u_max) = (%.17g, %.17g)", c->u, a.u_min, a.u_max);
            return 0;
        }
        c->u = bs_actuator_step(&a, c->u, c->v[VR_U_C], h);
    }
    if (BS_ADAPTIVE && !c->clamped) {
        for (i = 0; i < BS_ESTIMATES; ++i) {
            c->theta_hat[i] += h * c->theta_hat_dot[i];
            if (BS_HAS_PROJECTION) {
                c->theta_hat[i] = bs_clamp(c->theta_hat[i], bs_projection_lo[i], bs_projection_hi[i]);
            }
        }
    }
    c->k += 1;
    c->computed = 0;
    bs_core_time_outputs(c);
    return 1;
}

/* An input or a tunable parameter changed: the outputs are computed afresh. */
static void bs_core_changed(bs_core *c) {
    c->computed = 0;
}

/* Whether an output variable needs the law (u_c, V): the rest are written with the time. */
static int bs_core_needs_law(unsigned int vr) {
    return vr == VR_U_C || vr == VR_U_C_REQUESTED || vr == VR_V;
}

/* A communication step: one sample period from the sample the controller is at. The step
 * is the period (an importer's h is accepted within 1e-9 of it), and the communication point
 * the controller's own t_k (within 1e-6 of the period, for an importer that sums its steps). */
static int bs_core_do_step(bs_core *c, double t, double h, char *why, size_t size) {
    double t_k = bs_core_time(c);
    if (!(fabs(h - BS_PERIOD) <= 1e-9 * BS_PERIOD)) {
        snprintf(why, size, "the communication step %.17g is not the controller's sample period Ts = %.17g; step the controller at its period (the FMU's default step size)", h, BS_PERIOD);
        return 0;
    }
    if (!(fabs(t - t_k) <= 1e-6 * BS_PERIOD)) {
        snprintf(why, size, "the communication point %.17g is not the controller's next sample t = %.17g; step it without gaps, from where the last step ended", t, t_k);
        return 0;
    }
    return bs_core_step(c, why, size);
}
