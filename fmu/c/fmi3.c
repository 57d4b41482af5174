/* ---- FMI 3.0 co-simulation: every function of the standard's API, the ones of the other
 * interface types and of the types this FMU has no variable of refusing with a message. Each
 * instance holds all its state; the library has no global state. A refused call logs why
 * and returns fmi3Error, and changes nothing. ---- */

typedef struct {
    bs_core core;
    bs_phase phase;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log;
    int logging;
    double start;
    char why[1024];
} bs_instance;

static void bs_log(bs_instance *in, fmi3Status status, const char *category, const char *message) {
    if (in->log != NULL && (status >= fmi3Error || in->logging)) {
        in->log(in->environment, status, category, message);
    }
}

static fmi3Status bs_refuse(bs_instance *in, const char *function) {
    char message[1200];
    snprintf(message, sizeof message, "%s: %s", function, in->why);
    bs_log(in, fmi3Error, "logStatusError", message);
    return fmi3Error;
}

static fmi3Status bs_refuse_with(bs_instance *in, const char *function, const char *why) {
    snprintf(in->why, sizeof in->why, "%s", why);
    return bs_refuse(in, function);
}

static int bs_in_phase(bs_instance *in, const char *function, int allowed) {
    if (allowed) {
        return 1;
    }
    bs_refuse_with(in, function, "not allowed in the instance's current state (see the FMI 3.0 state machine)");
    return 0;
}

/* A function of an interface type or a variable type this FMU does not have. */
static fmi3Status bs_unsupported(fmi3Instance instance, const char *function, const char *why) {
    return instance == NULL ? fmi3Error : bs_refuse_with((bs_instance *)instance, function, why);
}

FMI3_Export const char *fmi3GetVersion(void) {
    return fmi3Version;
}

FMI3_Export fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories, const fmi3String categories[]) {
    bs_instance *in = (bs_instance *)instance;
    (void)nCategories;
    (void)categories;
    if (in == NULL) {
        return fmi3Error;
    }
    in->logging = loggingOn != fmi3False;
    return fmi3OK;
}

FMI3_Export fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                                      fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                                      fmi3LogMessageCallback logMessage) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    if (logMessage != NULL) {
        logMessage(instanceEnvironment, fmi3Error, "logStatusError", "fmi3InstantiateModelExchange: this FMU is for co-simulation only; instantiate it with fmi3InstantiateCoSimulation");
    }
    return NULL;
}

FMI3_Export fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                                           fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                                           fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                                           fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    if (logMessage != NULL) {
        logMessage(instanceEnvironment, fmi3Error, "logStatusError", "fmi3InstantiateScheduledExecution: this FMU is for co-simulation only; instantiate it with fmi3InstantiateCoSimulation");
    }
    return NULL;
}

FMI3_Export fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                                     fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                                     fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
                                                     size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
                                                     fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    bs_instance *in;
    (void)instanceName;
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    if (instantiationToken == NULL || strcmp(instantiationToken, BS_GUID) != 0) {
        if (logMessage != NULL) {
            logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                       "fmi3InstantiateCoSimulation: the instantiation token is not this FMU's: the model description and the binary disagree; unpack the FMU afresh");
        }
        return NULL;
    }
    if (eventModeUsed || nRequiredIntermediateVariables > 0) {
        if (logMessage != NULL) {
            logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                       "fmi3InstantiateCoSimulation: this FMU has no event mode and no intermediate variables (hasEventMode is false); instantiate it without them");
        }
        return NULL;
    }
    in = (bs_instance *)calloc(1, sizeof(bs_instance));
    if (in == NULL) {
        return NULL;
    }
    bs_values_to_start(&in->core);
    in->phase = BS_INSTANTIATED;
    in->environment = instanceEnvironment;
    in->log = logMessage;
    in->logging = loggingOn != fmi3False;
    return in;
}

FMI3_Export void fmi3FreeInstance(fmi3Instance instance) {
    free(instance);
}

FMI3_Export fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance, fmi3Float64 startTime,
                                                   fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    bs_instance *in = (bs_instance *)instance;
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (in == NULL || !bs_in_phase(in, "fmi3EnterInitializationMode", in->phase == BS_INSTANTIATED)) {
        return fmi3Error;
    }
    if (!isfinite(startTime)) {
        return bs_refuse_with(in, "fmi3EnterInitializationMode", "the start time must be finite");
    }
    in->start = startTime;
    in->phase = BS_INITIALIZING;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    bs_instance *in = (bs_instance *)instance;
    if (in == NULL || !bs_in_phase(in, "fmi3ExitInitializationMode", in->phase == BS_INITIALIZING)) {
        return fmi3Error;
    }
    if (!bs_initialize(&in->core, in->start, in->why, sizeof in->why)) {
        return bs_refuse(in, "fmi3ExitInitializationMode");
    }
    in->phase = BS_STEPPING;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    return bs_unsupported(instance, "fmi3EnterEventMode", "this FMU has no event mode (hasEventMode is false)");
}

FMI3_Export fmi3Status fmi3Terminate(fmi3Instance instance) {
    bs_instance *in = (bs_instance *)instance;
    if (in == NULL || !bs_in_phase(in, "fmi3Terminate", in->phase == BS_STEPPING)) {
        return fmi3Error;
    }
    in->phase = BS_TERMINATED;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3Reset(fmi3Instance instance) {
    bs_instance *in = (bs_instance *)instance;
    if (in == NULL) {
        return fmi3Error;
    }
    bs_values_to_start(&in->core);
    in->phase = BS_INSTANTIATED;
    in->start = 0.0;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Float64 values[],
                                      size_t nValues) {
    bs_instance *in = (bs_instance *)instance;
    size_t i;
    if (in == NULL || (nValueReferences > 0 && (valueReferences == NULL || values == NULL))) {
        return fmi3Error;
    }
    if (nValues != nValueReferences) {
        return bs_refuse_with(in, "fmi3GetFloat64", "nValues must equal nValueReferences: every variable is a scalar");
    }
    for (i = 0; i < nValueReferences; ++i) {
        if (!bs_get_value(&in->core, in->phase, valueReferences[i], &values[i], in->why, sizeof in->why)) {
            return bs_refuse(in, "fmi3GetFloat64");
        }
    }
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                                      const fmi3Float64 values[], size_t nValues) {
    bs_instance *in = (bs_instance *)instance;
    bs_core before;
    size_t i;
    if (in == NULL || (nValueReferences > 0 && (valueReferences == NULL || values == NULL))) {
        return fmi3Error;
    }
    if (!bs_in_phase(in, "fmi3SetFloat64", in->phase != BS_TERMINATED)) {
        return fmi3Error;
    }
    if (nValues != nValueReferences) {
        return bs_refuse_with(in, "fmi3SetFloat64", "nValues must equal nValueReferences: every variable is a scalar");
    }
    before = in->core;
    for (i = 0; i < nValueReferences; ++i) {
        if (!bs_set_value(&in->core, in->phase, valueReferences[i], values[i], in->why, sizeof in->why)) {
            in->core = before;
            return bs_refuse(in, "fmi3SetFloat64");
        }
    }
    return fmi3OK;
}

/* The getters and setters of the types this FMU has no variable of: every variable is Float64. */
#define BS_NO_GETTER(NAME, TYPE)                                                                                           \
    FMI3_Export fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                                TYPE values[], size_t nValues) {                                                           \
        (void)valueReferences;                                                                                             \
        (void)values;                                                                                                      \
        (void)nValues;                                                                                                     \
        if (nValueReferences == 0) {                                                                                       \
            return instance == NULL ? fmi3Error : fmi3OK;                                                                  \
        }                                                                                                                  \
        return bs_unsupported(instance, #NAME, "this FMU has no variable of this type: every variable is Float64");      \
    }
#define BS_NO_SETTER(NAME, TYPE)                                                                                           \
    FMI3_Export fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                                const TYPE values[], size_t nValues) {                                                     \
        (void)valueReferences;                                                                                             \
        (void)values;                                                                                                      \
        (void)nValues;                                                                                                     \
        if (nValueReferences == 0) {                                                                                       \
            return instance == NULL ? fmi3Error : fmi3OK;                                                                  \
        }                                                                                                                  \
        return bs_unsupported(instance, #NAME, "this FMU has no variable of this type: every variable is Float64");      \
    }

BS_NO_GETTER(fmi3GetFloat32, fmi3Float32)
BS_NO_GETTER(fmi3GetInt8, fmi3Int8)
BS_NO_GETTER(fmi3GetUInt8, fmi3UInt8)
BS_NO_GETTER(fmi3GetInt16, fmi3Int16)
BS_NO_GETTER(fmi3GetUInt16, fmi3UInt16)
BS_NO_GETTER(fmi3GetInt32, fmi3Int32)
BS_NO_GETTER(fmi3GetUInt32, fmi3UInt32)
BS_NO_GETTER(fmi3GetInt64, fmi3Int64)
BS_NO_GETTER(fmi3GetUInt64, fmi3UInt64)
BS_NO_GETTER(fmi3GetBoolean, fmi3Boolean)
BS_NO_GETTER(fmi3GetString, fmi3String)
BS_NO_SETTER(fmi3SetFloat32, fmi3Float32)
BS_NO_SETTER(fmi3SetInt8, fmi3Int8)
BS_NO_SETTER(fmi3SetUInt8, fmi3UInt8)
BS_NO_SETTER(fmi3SetInt16, fmi3Int16)
BS_NO_SETTER(fmi3SetUInt16, fmi3UInt16)
BS_NO_SETTER(fmi3SetInt32, fmi3Int32)
BS_NO_SETTER(fmi3SetUInt32, fmi3UInt32)
BS_NO_SETTER(fmi3SetInt64, fmi3Int64)
BS_NO_SETTER(fmi3SetUInt64, fmi3UInt64)
BS_NO_SETTER(fmi3SetBoolean, fmi3Boolean)
BS_NO_SETTER(fmi3SetString, fmi3String)

FMI3_Export fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, size_t valueSizes[],
                                     fmi3Binary values[], size_t nValues) {
    (void)valueReferences;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return nValueReferences == 0 && instance != NULL ? fmi3OK : bs_unsupported(instance, "fmi3GetBinary", "this FMU has no Binary variables");
}

FMI3_Export fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                                     const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)valueReferences;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return nValueReferences == 0 && instance != NULL ? fmi3OK : bs_unsupported(instance, "fmi3SetBinary", "this FMU has no Binary variables");
}

FMI3_Export fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Clock values[]) {
    (void)valueReferences;
    (void)values;
    return nValueReferences == 0 && instance != NULL ? fmi3OK : bs_unsupported(instance, "fmi3GetClock", "this FMU has no clocks");
}

FMI3_Export fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Clock values[]) {
    (void)valueReferences;
    (void)values;
    return nValueReferences == 0 && instance != NULL ? fmi3OK : bs_unsupported(instance, "fmi3SetClock", "this FMU has no clocks");
}

FMI3_Export fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference, size_t *nDependencies) {
    (void)valueReference;
    (void)nDependencies;
    return bs_unsupported(instance, "fmi3GetNumberOfVariableDependencies", "the dependencies are in the model description's ModelStructure");
}

FMI3_Export fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent, size_t elementIndicesOfDependent[],
                                                   fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
                                                   fmi3DependencyKind dependencyKinds[], size_t nDependencies) {
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    return bs_unsupported(instance, "fmi3GetVariableDependencies", "the dependencies are in the model description's ModelStructure");
}

typedef struct {
    bs_core core;
    bs_phase phase;
    double start;
} bs_saved;

FMI3_Export fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    bs_instance *in = (bs_instance *)instance;
    bs_saved *saved;
    if (in == NULL || FMUState == NULL) {
        return fmi3Error;
    }
    saved = (bs_saved *)(*FMUState != NULL ? *FMUState : malloc(sizeof(bs_saved)));
    if (saved == NULL) {
        return bs_refuse_with(in, "fmi3GetFMUState", "the state could not be allocated");
    }
    saved->core = in->core;
    saved->phase = in->phase;
    saved->start = in->start;
    *FMUState = saved;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    bs_instance *in = (bs_instance *)instance;
    const bs_saved *saved = (const bs_saved *)FMUState;
    if (in == NULL) {
        return fmi3Error;
    }
    if (saved == NULL) {
        return bs_refuse_with(in, "fmi3SetFMUState", "the state is NULL: get one with fmi3GetFMUState first");
    }
    in->core = saved->core;
    in->phase = saved->phase;
    in->start = saved->start;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    if (instance == NULL || FMUState == NULL) {
        return fmi3Error;
    }
    free(*FMUState);
    *FMUState = NULL;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    (void)FMUState;
    (void)size;
    return bs_unsupported(instance, "fmi3SerializedFMUStateSize", "this FMU does not serialize its state (canSerializeFMUState is false)");
}

FMI3_Export fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size) {
    (void)FMUState;
    (void)serializedState;
    (void)size;
    return bs_unsupported(instance, "fmi3SerializeFMUState", "this FMU does not serialize its state (canSerializeFMUState is false)");
}

FMI3_Export fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size, fmi3FMUState *FMUState) {
    (void)serializedState;
    (void)size;
    (void)FMUState;
    return bs_unsupported(instance, "fmi3DeserializeFMUState", "this FMU does not serialize its state (canSerializeFMUState is false)");
}

FMI3_Export fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                                    fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return bs_unsupported(instance, "fmi3GetDirectionalDerivative", "this FMU provides no directional derivatives");
}

FMI3_Export fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                                const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                                fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return bs_unsupported(instance, "fmi3GetAdjointDerivative", "this FMU provides no adjoint derivatives");
}

FMI3_Export fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return bs_unsupported(instance, "fmi3EnterConfigurationMode", "this FMU has no structural parameters");
}

FMI3_Export fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return bs_unsupported(instance, "fmi3ExitConfigurationMode", "this FMU has no structural parameters");
}

FMI3_Export fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                                              fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    (void)qualifiers;
    return bs_unsupported(instance, "fmi3GetIntervalDecimal", "this FMU has no clocks");
}

FMI3_Export fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                                               fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    return bs_unsupported(instance, "fmi3GetIntervalFraction", "this FMU has no clocks");
}

FMI3_Export fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                                           fmi3Float64 shifts[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return bs_unsupported(instance, "fmi3GetShiftDecimal", "this FMU has no clocks");
}

FMI3_Export fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                                            fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return bs_unsupported(instance, "fmi3GetShiftFraction", "this FMU has no clocks");
}

FMI3_Export fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                                              const fmi3Float64 intervals[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    return bs_unsupported(instance, "fmi3SetIntervalDecimal", "this FMU has no clocks");
}

FMI3_Export fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                                               const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return bs_unsupported(instance, "fmi3SetIntervalFraction", "this FMU has no clocks");
}

FMI3_Export fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                                           const fmi3Float64 shifts[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return bs_unsupported(instance, "fmi3SetShiftDecimal", "this FMU has no clocks");
}

FMI3_Export fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                                            const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return bs_unsupported(instance, "fmi3SetShiftFraction", "this FMU has no clocks");
}

FMI3_Export fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return bs_unsupported(instance, "fmi3EvaluateDiscreteStates", "this FMU has no event mode (hasEventMode is false)");
}

FMI3_Export fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate, fmi3Boolean *terminateSimulation,
                                                fmi3Boolean *nominalsOfContinuousStatesChanged, fmi3Boolean *valuesOfContinuousStatesChanged,
                                                fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate;
    (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined;
    (void)nextEventTime;
    return bs_unsupported(instance, "fmi3UpdateDiscreteStates", "this FMU has no event mode (hasEventMode is false)");
}

#define BS_MODEL_EXCHANGE_ONLY "this FMU is for co-simulation only"

FMI3_Export fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    return bs_unsupported(instance, "fmi3EnterContinuousTimeMode", BS_MODEL_EXCHANGE_ONLY);
}

FMI3_Export fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *enterEventMode,
                                                   fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    (void)enterEventMode;
    (void)terminateSimulation;
    return bs_unsupported(instance, "fmi3CompletedIntegratorStep", BS_MODEL_EXCHANGE_ONLY);
}

FMI3_Export fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    return bs_unsupported(instance, "fmi3SetTime", BS_MODEL_EXCHANGE_ONLY);
}

FMI3_Export fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[], size_t nContinuousStates) {
    (void)continuousStates;
    (void)nContinuousStates;
    return bs_unsupported(instance, "fmi3SetContinuousStates", BS_MODEL_EXCHANGE_ONLY);
}

FMI3_Export fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[], size_t nContinuousStates) {
    (void)derivatives;
    (void)nContinuousStates;
    return bs_unsupported(instance, "fmi3GetContinuousStateDerivatives", BS_MODEL_EXCHANGE_ONLY);
}

FMI3_Export fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    (void)eventIndicators;
    (void)nEventIndicators;
    return bs_unsupported(instance, "fmi3GetEventIndicators", BS_MODEL_EXCHANGE_ONLY);
}

FMI3_Export fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    (void)continuousStates;
    (void)nContinuousStates;
    return bs_unsupported(instance, "fmi3GetContinuousStates", BS_MODEL_EXCHANGE_ONLY);
}

FMI3_Export fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates) {
    (void)nominals;
    (void)nContinuousStates;
    return bs_unsupported(instance, "fmi3GetNominalsOfContinuousStates", BS_MODEL_EXCHANGE_ONLY);
}

FMI3_Export fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    (void)nEventIndicators;
    return bs_unsupported(instance, "fmi3GetNumberOfEventIndicators", BS_MODEL_EXCHANGE_ONLY);
}

FMI3_Export fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    (void)nContinuousStates;
    return bs_unsupported(instance, "fmi3GetNumberOfContinuousStates", BS_MODEL_EXCHANGE_ONLY);
}

FMI3_Export fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    return bs_unsupported(instance, "fmi3EnterStepMode", "this FMU has no event mode: it is in step mode once initialization ends");
}

FMI3_Export fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                                                const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) {
    (void)valueReferences;
    (void)orders;
    (void)values;
    (void)nValues;
    return nValueReferences == 0 && instance != NULL ? fmi3OK : bs_unsupported(instance, "fmi3GetOutputDerivatives", "this FMU provides no output derivatives (maxOutputDerivativeOrder is 0)");
}

FMI3_Export fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                                  fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                                  fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    bs_instance *in = (bs_instance *)instance;
    bs_core before;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (in == NULL || !bs_in_phase(in, "fmi3DoStep", in->phase == BS_STEPPING)) {
        return fmi3Error;
    }
    if (eventHandlingNeeded != NULL) {
        *eventHandlingNeeded = fmi3False;
    }
    if (terminateSimulation != NULL) {
        *terminateSimulation = fmi3False;
    }
    if (earlyReturn != NULL) {
        *earlyReturn = fmi3False;
    }
    before = in->core;
    if (!bs_core_do_step(&in->core, currentCommunicationPoint, communicationStepSize, in->why, sizeof in->why)) {
        in->core = before;
        if (lastSuccessfulTime != NULL) {
            *lastSuccessfulTime = currentCommunicationPoint;
        }
        return bs_refuse(in, "fmi3DoStep");
    }
    if (lastSuccessfulTime != NULL) {
        *lastSuccessfulTime = currentCommunicationPoint + communicationStepSize;
    }
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference, fmi3Float64 activationTime) {
    (void)clockReference;
    (void)activationTime;
    return bs_unsupported(instance, "fmi3ActivateModelPartition", "this FMU is for co-simulation only");
}
