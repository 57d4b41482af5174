/* ---- The variables' values, shared by both FMI versions: every variable is a Float64 held
 * in the core's array at its value reference; setting one checks who may set it and when, and
 * the value against its rule, before anything changes. ---- */

/* Where an instance is in the standard's state machine. */
typedef enum {
    BS_INSTANTIATED,
    BS_INITIALIZING,
    BS_STEPPING,
    BS_TERMINATED
} bs_phase;

/* Every value back at its start, and the run at its start: instantiation and reset. */
static void bs_values_to_start(bs_core *c) {
    int i;
    memset(c, 0, sizeof *c);
    for (i = 0; i < BS_VAR_COUNT; ++i) {
        c->v[i] = bs_variables[i].start;
    }
}

/* The rule's requirement, for a refusal's message. */
static const char *bs_rule_text(int rule) {
    switch (rule) {
    case BS_RULE_POSITIVE:
        return "a finite number > 0";
    case BS_RULE_NEGATIVE:
        return "a finite number < 0";
    case BS_RULE_NON_NEGATIVE:
        return "a finite number >= 0";
    default:
        return "a finite number";
    }
}

static int bs_rule_holds(int rule, double value) {
    if (!isfinite(value)) {
        return 0;
    }
    switch (rule) {
    case BS_RULE_POSITIVE:
        return value > 0.0;
    case BS_RULE_NEGATIVE:
        return value < 0.0;
    case BS_RULE_NON_NEGATIVE:
        return value >= 0.0;
    default:
        return 1;
    }
}

/* Sets variable vr, or says why not; nothing changes on a refusal. */
static int bs_set_value(bs_core *c, bs_phase phase, unsigned int vr, double value, char *why, size_t size) {
    const bs_variable *var;
    if (vr >= BS_VAR_COUNT) {
        snprintf(why, size, "no variable has value reference %u (there are %d, from 0)", vr, BS_VAR_COUNT);
        return 0;
    }
    var = &bs_variables[vr];
    if (var->causality == BS_OUTPUT || var->causality == BS_INDEPENDENT) {
        snprintf(why, size, "%s is %s and cannot be set", var->name, var->causality == BS_OUTPUT ? "an output" : "the independent variable");
        return 0;
    }
    if (var->variability == BS_FIXED && phase >= BS_STEPPING) {
        snprintf(why, size, "%s is a fixed parameter: set it before initialization ends, or reset the instance", var->name);
        return 0;
    }
    if (var->causality == BS_PARAMETER && !bs_rule_holds(var->rule, value)) {
        snprintf(why, size, "%s = %.17g is outside the law's domain: it must be %s", var->name, value, bs_rule_text(var->rule));
        return 0;
    }
    c->v[vr] = value;
    bs_core_changed(c);
    return 1;
}

/* Reads variable vr: an output that needs the law is computed first, from the inputs as
 * they are set, and a point where the law is undefined is refused. */
static int bs_get_value(bs_core *c, bs_phase phase, unsigned int vr, double *value, char *why, size_t size) {
    if (vr >= BS_VAR_COUNT) {
        snprintf(why, size, "no variable has value reference %u (there are %d, from 0)", vr, BS_VAR_COUNT);
        return 0;
    }
    if (bs_core_needs_law(vr) && phase == BS_STEPPING && !bs_core_outputs(c, why, size)) {
        return 0;
    }
    *value = c->v[vr];
    return 1;
}

/* Initialization ends: the run at its start, then the start's checks (a refused start
 * leaves the instance initializing, its parameters to be set again). */
static int bs_initialize(bs_core *c, double start, char *why, size_t size) {
    bs_core_restart(c, start);
    if (!bs_core_check_start(c, why, size)) {
        return 0;
    }
    bs_core_time_outputs(c);
    return 1;
}
