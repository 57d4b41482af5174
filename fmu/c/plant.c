/* ---- The plant at the scenario's [truth] with its actuator, moved over each communication
 * step as the runtime's sampled loop moves it (sim.rs, PhysicalInput::advance): the
 * command u_c held on the physical actuator, against the actuator's exact flow for gamma = 2
 * or in its bounded coordinate with the plant for other gamma; or, under the filter
 * semantics, the input u held. ---- */

typedef struct {
    double v[BS_VAR_COUNT];
    double x[BS_ORDER];
    /* The physical actuator: u, or its bounded coordinate w (gamma other than 2). */
    double u, w;
} bs_core;

static bs_actuator bs_core_actuator(const bs_core *c) {
    return bs_actuator_of(c->v);
}

/* Theorem 1's interval for the command bound xi, where the physical actuator stays. */
static bs_bounded bs_core_bounded(const bs_core *c) {
    bs_actuator a = bs_core_actuator(c);
    double lo, hi;
    bs_theorem1_interval(&a, c->v[VR_XI], &lo, &hi);
    return bs_bounded_new(lo, hi);
}

static void bs_core_write_state(bs_core *c) {
    int i;
    for (i = 0; i < BS_ORDER; ++i) {
        c->v[VR_X + i] = c->x[i];
    }
    if (BS_PHYSICAL) {
        bs_bounded b = bs_core_bounded(c);
        c->v[VR_U_ACTUATOR] = BS_GAMMA == 2.0 ? c->u : bs_bounded_input(&b, c->w);
    }
}

static void bs_core_restart(bs_core *c, double start) {
    int i;
    for (i = 0; i < BS_ORDER; ++i) {
        c->x[i] = c->v[VR_X_START + i];
    }
    c->v[VR_TIME] = start;
    c->u = BS_PHYSICAL ? c->v[VR_U_START] : 0.0;
    c->w = 0.0;
}

/* The start's checks, when initialization ends: u_0 inside Theorem 1's interval (strictly,
 * for the bounded coordinate), the states finite. */
static int bs_core_check_start(bs_core *c, char *why, size_t size) {
    if (BS_PHYSICAL) {
        bs_bounded b = bs_core_bounded(c);
        double u0 = c->v[VR_U_START];
        int inside = BS_GAMMA == 2.0 ? (u0 >= b.lo && u0 <= b.hi) : (u0 > b.lo && u0 < b.hi);
        if (!inside) {
            snprintf(why, size, "%s = %.17g is outside Theorem 1's interval [%.17g, %.17g] for xi = %.17g, where the actuator stays; give a start inside it",
                     bs_variables[VR_U_START].name, u0, b.lo, b.hi, c->v[VR_XI]);
            return 0;
        }
        if (BS_GAMMA != 2.0) {
            c->w = atanh((u0 - b.center) / b.radius);
        }
    }
    bs_core_write_state(c);
    return 1;
}

/* The plant's vector field at input u: x_i' = f_i(x) + g_i(x) x_{i+1}, x_{n+1} = u. */
static void bs_plant_field(const double *params, const double *x, double u, double *dx) {
    double f[BS_ORDER], g[BS_ORDER];
    int i;
    bs_drift(x, params, f);
    bs_input_gain(x, params, g);
    for (i = 0; i < BS_ORDER; ++i) {
        dx[i] = f[i] + g[i] * (i + 1 < BS_ORDER ? x[i + 1] : u);
    }
}

/* The field against the held command's flow: the stages' inputs precomputed at the landing
 * step's times, the flow itself elsewhere. */
typedef struct {
    const double *params;
    const bs_held *flow;
    double t, times[7], inputs[7];
} bs_flow_context;

static void bs_flow_field(void *context, double s, const double *z, double *dz) {
    const bs_flow_context *f = (const bs_flow_context *)context;
    double u = 0.0;
    int stage, found = 0;
    for (stage = 0; stage < 7 && !found; ++stage) {
        if (f->times[stage] == s) {
            u = f->inputs[stage];
            found = 1;
        }
    }
    if (!found) {
        u = bs_held_at(f->flow, s - f->t);
    }
    bs_plant_field(f->params, z, u, dz);
}

/* The plant with the actuator's coordinate w as its last state. */
typedef struct {
    const double *params;
    const bs_bounded *bounded;
    const bs_actuator *actuator;
    double u_c;
} bs_coupled_context;

static void bs_coupled_field(void *context, double s, const double *z, double *dz) {
    const bs_coupled_context *f = (const bs_coupled_context *)context;
    double u, w_rate;
    (void)s;
    bs_bounded_input_and_rate(f->bounded, f->actuator, z[BS_ORDER], f->u_c, &u, &w_rate);
    bs_plant_field(f->params, z, u, dz);
    dz[BS_ORDER] = w_rate;
}

/* The input held over a filter's interval. */
typedef struct {
    const double *params;
    double u;
} bs_held_input_context;

static void bs_held_input_field(void *context, double s, const double *z, double *dz) {
    const bs_held_input_context *f = (const bs_held_input_context *)context;
    (void)s;
    bs_plant_field(f->params, z, f->u, dz);
}

static int bs_core_outputs(bs_core *c, char *why, size_t size) {
    (void)c;
    (void)why;
    (void)size;
    return 1;
}

static void bs_core_changed(bs_core *c) {
    (void)c;
}

static int bs_core_needs_law(unsigned int vr) {
    (void)vr;
    return 0;
}

static bs_tolerances bs_core_tolerances(const bs_core *c) {
    bs_tolerances tol;
    tol.rtol = c->v[VR_RTOL];
    tol.atol = c->v[VR_ATOL];
    tol.max_step = c->v[VR_MAX_STEP];
    tol.min_step = 1e-13 < tol.max_step ? 1e-13 : tol.max_step;
    return tol;
}

/* Moves the plant over [t, t + h]; on a refusal the state is as it was. */
static int bs_core_advance(bs_core *c, double t, double h, char *why, size_t size) {
    double z[BS_MAX_DIM], t_next = t + h, t_fail = t;
    bs_tolerances tol = bs_core_tolerances(c);
    const double *params = &c->v[VR_PARAMS];
    bs_actuator a = bs_core_actuator(c);
    double u_after = c->u, w_after = c->w;
    int i, status;
    for (i = 0; i < BS_ORDER; ++i) {
        z[i] = c->x[i];
    }
    if (BS_PHYSICAL) {
        double u_c = c->v[VR_U_C_INPUT], xi = c->v[VR_XI];
        bs_bounded b = bs_core_bounded(c);
        if (!(isfinite(u_c) && fabs(u_c) <= xi)) {
            snprintf(why, size, "at t = %.17g: u_c = %.17g is outside [-xi, xi] = [%.17g, %.17g], where the actuator model keeps its bounds; clamp the command or raise the parameter xi",
                     t, u_c, -xi, xi);
            return 0;
        }
        if (BS_GAMMA == 2.0) {
            bs_held flow = bs_held_new(&a, b.lo, b.hi, c->u, u_c);
            bs_flow_context f;
            f.params = params;
            f.flow = &flow;
            f.t = t;
            for (i = 0; i < 7; ++i) {
                f.times[i] = bs_stage_time(i, t, t_next, t_next - t);
            }
            bs_held_at_stages(&flow, t_next - t, f.inputs);
            status = bs_dormand_prince(bs_flow_field, &f, t, t_next, z, BS_ORDER, &tol, &t_fail);
            u_after = f.inputs[6];
        } else {
            bs_coupled_context f;
            f.params = params;
            f.bounded = &b;
            f.actuator = &a;
            f.u_c = u_c;
            z[BS_ORDER] = c->w;
            status = bs_dormand_prince(bs_coupled_field, &f, t, t_next, z, BS_ORDER + 1, &tol, &t_fail);
            w_after = z[BS_ORDER];
        }
    } else {
        bs_held_input_context f;
        f.params = params;
        f.u = c->v[VR_U_HELD];
        if (!isfinite(f.u)) {
            snprintf(why, size, "at t = %.17g: the input %s is not finite", t, bs_variables[VR_U_HELD].name);
            return 0;
        }
        status = bs_dormand_prince(bs_held_input_field, &f, t, t_next, z, BS_ORDER, &tol, &t_fail);
    }
    if (status != BS_INTEGRATED) {
        snprintf(why, size, "at t = %.17g: the plant's integration %s (a singularity of the plant, or a state that escapes)",
                 t_fail, status == BS_NON_FINITE ? "met a non-finite state" : (status == BS_STALLED ? "stalled: its step fell below 1e-13" : "took more than 1e7 steps"));
        return 0;
    }
    for (i = 0; i < BS_ORDER; ++i) {
        c->x[i] = z[i];
    }
    c->u = u_after;
    c->w = w_after;
    c->v[VR_TIME] = t_next;
    bs_core_write_state(c);
    return 1;
}

/* A communication step of any length h > 0 from t. */
static int bs_core_do_step(bs_core *c, double t, double h, char *why, size_t size) {
    if (!(h > 0.0 && isfinite(h) && isfinite(t))) {
        snprintf(why, size, "the communication step %.17g from %.17g must be finite and > 0", h, t);
        return 0;
    }
    return bs_core_advance(c, t, h, why, size);
}

static void bs_core_time_outputs(bs_core *c) {
    (void)c;
}
