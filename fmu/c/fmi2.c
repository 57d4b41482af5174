/* ---- FMI 2.0 co-simulation: the common and co-simulation functions, and nothing else.
 * Each instance holds all its state; the library has no global state. A refused call logs
 * why through the importer's logger and returns fmi2Error, and changes nothing: the instance
 * stays usable (or may be reset or freed). ---- */

typedef struct {
    bs_core core;
    bs_phase phase;
    fmi2CallbackFunctions functions;
    fmi2String name;
    int logging;
    double start;
    char why[1024];
} bs_instance;

static void bs_log(bs_instance *in, fmi2Status status, const char *category, const char *message) {
    if (in->functions.logger != NULL && (status >= fmi2Error || in->logging)) {
        in->functions.logger(in->functions.componentEnvironment, in->name, status, category, "%s", message);
    }
}

/* The refusal of the call: its message logged, fmi2Error returned. */
static fmi2Status bs_refuse(bs_instance *in, const char *function) {
    char message[1200];
    snprintf(message, sizeof message, "%s: %s", function, in->why);
    bs_log(in, fmi2Error, "logStatusError", message);
    return fmi2Error;
}

static fmi2Status bs_refuse_with(bs_instance *in, const char *function, const char *why) {
    snprintf(in->why, sizeof in->why, "%s", why);
    return bs_refuse(in, function);
}

/* A call the instance's phase does not allow. */
static int bs_in_phase(bs_instance *in, const char *function, int allowed) {
    if (allowed) {
        return 1;
    }
    bs_refuse_with(in, function, "not allowed in the instance's current state (see the FMI 2.0 state machine)");
    return 0;
}

FMI2_Export const char *fmi2GetTypesPlatform(void) {
    return fmi2TypesPlatform;
}

FMI2_Export const char *fmi2GetVersion(void) {
    return fmi2Version;
}

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[]) {
    bs_instance *in = (bs_instance *)c;
    (void)nCategories;
    (void)categories;
    if (in == NULL) {
        return fmi2Error;
    }
    in->logging = loggingOn != fmi2False;
    return fmi2OK;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean loggingOn) {
    bs_instance *in;
    char *name;
    size_t length;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL) {
        return NULL;
    }
    if (instanceName == NULL) {
        instanceName = "";
    }
    if (fmuType != fmi2CoSimulation || fmuGUID == NULL || strcmp(fmuGUID, BS_GUID) != 0) {
        if (functions->logger != NULL) {
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                              fmuType != fmi2CoSimulation ? "fmi2Instantiate: this FMU is for co-simulation only; instantiate it as fmi2CoSimulation"
                                                          : "fmi2Instantiate: the GUID is not this FMU's (%s): the model description and the binary disagree; unpack the FMU afresh",
                              BS_GUID);
        }
        return NULL;
    }
    in = (bs_instance *)functions->allocateMemory(1, sizeof(bs_instance));
    length = strlen(instanceName) + 1;
    name = (char *)functions->allocateMemory(length, 1);
    if (in == NULL || name == NULL) {
        if (in != NULL) {
            functions->freeMemory(in);
        }
        if (name != NULL) {
            functions->freeMemory(name);
        }
        return NULL;
    }
    memcpy(name, instanceName, length);
    bs_values_to_start(&in->core);
    in->phase = BS_INSTANTIATED;
    in->functions = *functions;
    in->name = name;
    in->logging = loggingOn != fmi2False;
    in->start = 0.0;
    in->why[0] = '\0';
    return in;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) {
    bs_instance *in = (bs_instance *)c;
    fmi2CallbackFreeMemory release;
    if (in == NULL) {
        return;
    }
    release = in->functions.freeMemory;
    release((void *)in->name);
    release(in);
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
                                           fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    bs_instance *in = (bs_instance *)c;
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (in == NULL || !bs_in_phase(in, "fmi2SetupExperiment", in->phase == BS_INSTANTIATED)) {
        return fmi2Error;
    }
    if (!isfinite(startTime)) {
        return bs_refuse_with(in, "fmi2SetupExperiment", "the start time must be finite");
    }
    in->start = startTime;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    bs_instance *in = (bs_instance *)c;
    if (in == NULL || !bs_in_phase(in, "fmi2EnterInitializationMode", in->phase == BS_INSTANTIATED)) {
        return fmi2Error;
    }
    in->phase = BS_INITIALIZING;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    bs_instance *in = (bs_instance *)c;
    if (in == NULL || !bs_in_phase(in, "fmi2ExitInitializationMode", in->phase == BS_INITIALIZING)) {
        return fmi2Error;
    }
    if (!bs_initialize(&in->core, in->start, in->why, sizeof in->why)) {
        return bs_refuse(in, "fmi2ExitInitializationMode");
    }
    in->phase = BS_STEPPING;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) {
    bs_instance *in = (bs_instance *)c;
    if (in == NULL || !bs_in_phase(in, "fmi2Terminate", in->phase == BS_STEPPING)) {
        return fmi2Error;
    }
    in->phase = BS_TERMINATED;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c) {
    bs_instance *in = (bs_instance *)c;
    if (in == NULL) {
        return fmi2Error;
    }
    bs_values_to_start(&in->core);
    in->phase = BS_INSTANTIATED;
    in->start = 0.0;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    bs_instance *in = (bs_instance *)c;
    size_t i;
    if (in == NULL || (nvr > 0 && (vr == NULL || value == NULL))) {
        return fmi2Error;
    }
    for (i = 0; i < nvr; ++i) {
        if (!bs_get_value(&in->core, in->phase, vr[i], &value[i], in->why, sizeof in->why)) {
            return bs_refuse(in, "fmi2GetReal");
        }
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    bs_instance *in = (bs_instance *)c;
    bs_core before;
    size_t i;
    if (in == NULL || (nvr > 0 && (vr == NULL || value == NULL))) {
        return fmi2Error;
    }
    if (!bs_in_phase(in, "fmi2SetReal", in->phase != BS_TERMINATED)) {
        return fmi2Error;
    }
    /* All or none: a refused value leaves the values set before it in this call unset too. */
    before = in->core;
    for (i = 0; i < nvr; ++i) {
        if (!bs_set_value(&in->core, in->phase, vr[i], value[i], in->why, sizeof in->why)) {
            in->core = before;
            return bs_refuse(in, "fmi2SetReal");
        }
    }
    return fmi2OK;
}

/* The variable kinds this FMU has none of. */
static fmi2Status bs_no_variables(fmi2Component c, size_t nvr, const char *function, const char *kind) {
    bs_instance *in = (bs_instance *)c;
    char why[200];
    if (nvr == 0) {
        return fmi2OK;
    }
    if (in == NULL) {
        return fmi2Error;
    }
    snprintf(why, sizeof why, "this FMU has no %s variables: every variable is Real", kind);
    return bs_refuse_with(in, function, why);
}

FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    (void)vr;
    (void)value;
    return bs_no_variables(c, nvr, "fmi2GetInteger", "Integer");
}

FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return bs_no_variables(c, nvr, "fmi2GetBoolean", "Boolean");
}

FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)vr;
    (void)value;
    return bs_no_variables(c, nvr, "fmi2GetString", "String");
}

FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    (void)vr;
    (void)value;
    return bs_no_variables(c, nvr, "fmi2SetInteger", "Integer");
}

FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return bs_no_variables(c, nvr, "fmi2SetBoolean", "Boolean");
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)vr;
    (void)value;
    return bs_no_variables(c, nvr, "fmi2SetString", "String");
}

/* The FMU state is a copy of the instance's core and phase. */
typedef struct {
    bs_core core;
    bs_phase phase;
    double start;
} bs_saved;

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    bs_instance *in = (bs_instance *)c;
    bs_saved *saved;
    if (in == NULL || state == NULL) {
        return fmi2Error;
    }
    saved = (bs_saved *)(*state != NULL ? *state : in->functions.allocateMemory(1, sizeof(bs_saved)));
    if (saved == NULL) {
        return bs_refuse_with(in, "fmi2GetFMUstate", "the state could not be allocated");
    }
    saved->core = in->core;
    saved->phase = in->phase;
    saved->start = in->start;
    *state = saved;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    bs_instance *in = (bs_instance *)c;
    const bs_saved *saved = (const bs_saved *)state;
    if (in == NULL) {
        return fmi2Error;
    }
    if (saved == NULL) {
        return bs_refuse_with(in, "fmi2SetFMUstate", "the state is NULL: get one with fmi2GetFMUstate first");
    }
    in->core = saved->core;
    in->phase = saved->phase;
    in->start = saved->start;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    bs_instance *in = (bs_instance *)c;
    if (in == NULL || state == NULL) {
        return fmi2Error;
    }
    if (*state != NULL) {
        in->functions.freeMemory(*state);
        *state = NULL;
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    (void)state;
    (void)size;
    return c == NULL ? fmi2Error : bs_refuse_with((bs_instance *)c, "fmi2SerializedFMUstateSize", "this FMU does not serialize its state (canSerializeFMUstate is false)");
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte serializedState[], size_t size) {
    (void)state;
    (void)serializedState;
    (void)size;
    return c == NULL ? fmi2Error : bs_refuse_with((bs_instance *)c, "fmi2SerializeFMUstate", "this FMU does not serialize its state (canSerializeFMUstate is false)");
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size, fmi2FMUstate *state) {
    (void)serializedState;
    (void)size;
    (void)state;
    return c == NULL ? fmi2Error : bs_refuse_with((bs_instance *)c, "fmi2DeSerializeFMUstate", "this FMU does not serialize its state (canSerializeFMUstate is false)");
}

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                                    const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[],
                                                    fmi2Real dvUnknown[]) {
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return c == NULL ? fmi2Error : bs_refuse_with((bs_instance *)c, "fmi2GetDirectionalDerivative", "this FMU provides no directional derivatives");
}

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[],
                                                   const fmi2Real value[]) {
    (void)vr;
    (void)order;
    (void)value;
    if (nvr == 0) {
        return c == NULL ? fmi2Error : fmi2OK;
    }
    return c == NULL ? fmi2Error : bs_refuse_with((bs_instance *)c, "fmi2SetRealInputDerivatives", "this FMU holds its inputs over a step and does not interpolate them (canInterpolateInputs is false)");
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[],
                                                    fmi2Real value[]) {
    (void)vr;
    (void)order;
    (void)value;
    if (nvr == 0) {
        return c == NULL ? fmi2Error : fmi2OK;
    }
    return c == NULL ? fmi2Error : bs_refuse_with((bs_instance *)c, "fmi2GetRealOutputDerivatives", "this FMU provides no output derivatives (maxOutputDerivativeOrder is 0)");
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                                  fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    bs_instance *in = (bs_instance *)c;
    bs_core before;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (in == NULL || !bs_in_phase(in, "fmi2DoStep", in->phase == BS_STEPPING)) {
        return fmi2Error;
    }
    before = in->core;
    if (!bs_core_do_step(&in->core, currentCommunicationPoint, communicationStepSize, in->why, sizeof in->why)) {
        in->core = before;
        return bs_refuse(in, "fmi2DoStep");
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) {
    return c == NULL ? fmi2Error : bs_refuse_with((bs_instance *)c, "fmi2CancelStep", "this FMU's steps are synchronous: there is no step to cancel");
}

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    (void)value;
    return c == NULL ? fmi2Error : bs_refuse_with((bs_instance *)c, "fmi2GetStatus", "this FMU's steps are synchronous: no status is pending");
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    (void)s;
    (void)value;
    return c == NULL ? fmi2Error : bs_refuse_with((bs_instance *)c, "fmi2GetRealStatus", "this FMU's steps are synchronous: no status is pending");
}

FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s;
    (void)value;
    return c == NULL ? fmi2Error : bs_refuse_with((bs_instance *)c, "fmi2GetIntegerStatus", "this FMU's steps are synchronous: no status is pending");
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)s;
    (void)value;
    return c == NULL ? fmi2Error : bs_refuse_with((bs_instance *)c, "fmi2GetBooleanStatus", "this FMU's steps are synchronous: no status is pending");
}

FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s;
    (void)value;
    return c == NULL ? fmi2Error : bs_refuse_with((bs_instance *)c, "fmi2GetStringStatus", "this FMU's steps are synchronous: no status is pending");
}
