/* The Linux binary of an mrise FMI 3.0 FMU: the FMI 3.0 layer of the adapter, in front of
 * pythonfmu3's library, on the same version-neutral core as the FMI 2.0 layer (core.c;
 * fmi2.c describes what the adapter adds: the FMU's own isolated Python, one table every
 * call passes before pythonfmu does, handles unique in the process and never reused, FMU
 * states of its own, fmi3Error for a call the slave refused, fmi3Error after fmi3Fatal, the
 * pool, a clean exit).
 *
 * Compiled with the FMI 3.0 headers pythonfmu3 ships (fmi3Functions.h: the types and every
 * function's prototype, which the compiler checks these definitions against) and the same
 * -D values as the FMI 2.0 layer (MRISE_GUID is the instantiationToken).
 *
 * What is FMI 3.0-specific here:
 * - the table (RULES) is FMI 3.0's Co-Simulation state machine (sec. 2.3 and 4.2:
 *   Instantiated, Initialization Mode, Step Mode, Terminated; an fmi3Error leads to
 *   Terminated, sec. 2.3.1); every FMI 3.0 function is exported (importers resolve them
 *   all at load); the ones these Co-Simulation FMUs do not provide (Model Exchange,
 *   Scheduled Execution, event mode, clocks, configuration mode, derivatives, variable
 *   dependencies) answer fmi3Error with the reason of their row and never reach
 *   pythonfmu3; the value calls of types these FMUs have no variable of (Float32, the 8,
 *   16 and 64-bit integers, UInt32, Boolean, Binary) pass the gate like any other (no
 *   value reference is of their type) and never reach pythonfmu3 either;
 * - the resource location is a folder path, not a URI; an instantiation that asks for event
 *   mode or intermediate variables is refused (the FMUs declare hasEventMode false and no
 *   intermediateUpdate variable);
 * - the importer's logger takes no instance name; the adapter's messages keep the
 *   instance's name in front of the message.
 */
#include <dlfcn.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "core.h"

/* ---------------------------------------------------------------------------------------
 * The table: FMI 3.0, sec. 2.3 (the common states) and 4.2 (Co-Simulation), sec. 2.2
 * (arguments), and this FMU's capabilities (modelDescription.xml: no event mode, clocks,
 * structural parameters or derivatives; Co-Simulation only).
 */

enum {
    SetDebugLogging, EnterInitializationMode, ExitInitializationMode, EnterEventMode,
    Terminate, Reset, GetFloat32, GetFloat64, GetInt8, GetUInt8, GetInt16, GetUInt16, GetInt32,
    GetUInt32, GetInt64, GetUInt64, GetBoolean, GetString, GetBinary, GetClock, SetFloat32,
    SetFloat64, SetInt8, SetUInt8, SetInt16, SetUInt16, SetInt32, SetUInt32, SetInt64,
    SetUInt64, SetBoolean, SetString, SetBinary, SetClock, GetNumberOfVariableDependencies,
    GetVariableDependencies, GetFMUState, SetFMUState, FreeFMUState, SerializedFMUStateSize,
    SerializeFMUState, DeserializeFMUState, GetDirectionalDerivative, GetAdjointDerivative,
    EnterConfigurationMode, ExitConfigurationMode, GetIntervalDecimal, GetIntervalFraction,
    GetShiftDecimal, GetShiftFraction, SetIntervalDecimal, SetIntervalFraction,
    SetShiftDecimal, SetShiftFraction, EvaluateDiscreteStates, UpdateDiscreteStates,
    EnterContinuousTimeMode, CompletedIntegratorStep, SetTime, SetContinuousStates,
    GetContinuousStateDerivatives, GetEventIndicators, GetContinuousStates,
    GetNominalsOfContinuousStates, GetNumberOfEventIndicators, GetNumberOfContinuousStates,
    EnterStepMode, GetOutputDerivatives, DoStep, ActivateModelPartition, N_FUNCTIONS
};

#define S_INST IN(M_INSTANTIATED)
#define S_INIT IN(M_INITIALIZATION)
#define S_STEP IN(M_STEP)
#define S_TERM IN(M_TERMINATED)
#define SETTABLE (S_INST | S_INIT | S_STEP)
#define GETTABLE (S_INST | S_INIT | S_STEP | S_TERM)
#define SETTABLE_STATE (S_INST | S_INIT | S_STEP | S_TERM) /* the super state FMU State Setable */
#define GET(Name, type) [Get##Name] = {"fmi3Get" #Name, GETTABLE, KEEP, KEEP, GETS, type,  \
                                       A_VALUES | A_COUNT, NULL}
#define SET(Name, type, checks) [Set##Name] = {"fmi3Set" #Name, SETTABLE, KEEP, KEEP, SETS,  \
                                               type, A_VALUES | A_COUNT | (checks), NULL}
#define NONE(Name, why) [Name] = {"fmi3" #Name, 0, KEEP, KEEP, NO_VALUES, T_NONE, 0, why}
#define ME "a Model Exchange function; this FMU is for Co-Simulation only"
#define NO_CLOCKS "this FMU has no clocks"
#define NO_EVENTS "this FMU has no event mode (hasEventMode is false)"

static const Rule RULES[N_FUNCTIONS] = {
    [SetDebugLogging] = {"fmi3SetDebugLogging", SETTABLE_STATE, KEEP, KEEP, NO_VALUES, T_NONE,
                         A_CATEGORIES, NULL},
    [EnterInitializationMode] = {"fmi3EnterInitializationMode", S_INST, M_INITIALIZATION, KEEP,
                                 NO_VALUES, T_NONE, A_EXPERIMENT, NULL},
    /* Co-Simulation without event mode: Initialization Mode -> Step Mode. */
    [ExitInitializationMode] = {"fmi3ExitInitializationMode", S_INIT, M_STEP, KEEP, NO_VALUES,
                                T_NONE, 0, NULL},
    NONE(EnterEventMode, NO_EVENTS),
    /* The super state Initialized: Step Mode here. */
    [Terminate] = {"fmi3Terminate", S_STEP, M_TERMINATED, KEEP, NO_VALUES, T_NONE, 0, NULL},
    [Reset] = {"fmi3Reset", SETTABLE_STATE, M_INSTANTIATED, KEEP, NO_VALUES, T_NONE, 0, NULL},
    GET(Float32, T_FLOAT32), GET(Float64, T_FLOAT64), GET(Int8, T_INT8), GET(UInt8, T_UINT8),
    GET(Int16, T_INT16), GET(UInt16, T_UINT16), GET(Int32, T_INT32), GET(UInt32, T_UINT32),
    GET(Int64, T_INT64), GET(UInt64, T_UINT64), GET(Boolean, T_BOOLEAN),
    GET(String, T_STRING), GET(Binary, T_BINARY),
    SET(Float32, T_FLOAT32, 0), SET(Float64, T_FLOAT64, 0), SET(Int8, T_INT8, 0),
    SET(UInt8, T_UINT8, 0), SET(Int16, T_INT16, 0), SET(UInt16, T_UINT16, 0),
    SET(Int32, T_INT32, 0), SET(UInt32, T_UINT32, 0), SET(Int64, T_INT64, 0),
    SET(UInt64, T_UINT64, 0), SET(Boolean, T_BOOLEAN, 0), SET(String, T_STRING, A_STRINGS),
    SET(Binary, T_BINARY, 0),
    NONE(GetClock, NO_CLOCKS), NONE(SetClock, NO_CLOCKS),
    NONE(GetNumberOfVariableDependencies, "the dependencies are static: <ModelStructure> of "
         "modelDescription.xml declares them"),
    NONE(GetVariableDependencies, "the dependencies are static: <ModelStructure> of "
         "modelDescription.xml declares them"),
    [GetFMUState] = {"fmi3GetFMUState", SETTABLE_STATE, KEEP, KEEP, NO_VALUES, T_NONE, A_OUT,
                     NULL},
    [SetFMUState] = {"fmi3SetFMUState", SETTABLE_STATE, KEEP, KEEP, NO_VALUES, T_NONE, 0,
                     NULL},
    [FreeFMUState] = {"fmi3FreeFMUState", SETTABLE_STATE, KEEP, KEEP, NO_VALUES, T_NONE, 0,
                      NULL},
    [SerializedFMUStateSize] = {"fmi3SerializedFMUStateSize", SETTABLE_STATE, KEEP, KEEP,
                                NO_VALUES, T_NONE, A_OUT, NULL},
    [SerializeFMUState] = {"fmi3SerializeFMUState", SETTABLE_STATE, KEEP, KEEP, NO_VALUES,
                           T_NONE, A_OUT, NULL},
    [DeserializeFMUState] = {"fmi3DeserializeFMUState", SETTABLE_STATE, KEEP, KEEP,
                             NO_VALUES, T_NONE, A_OUT, NULL},
    NONE(GetDirectionalDerivative, "providesDirectionalDerivative is false"),
    NONE(GetAdjointDerivative, "providesAdjointDerivative is false"),
    NONE(EnterConfigurationMode, "this FMU has no structural parameters"),
    /* Only in Configuration or Reconfiguration Mode, never entered. */
    [ExitConfigurationMode] = {"fmi3ExitConfigurationMode", IN(M_CONFIGURATION), KEEP, KEEP,
                               NO_VALUES, T_NONE, 0, NULL},
    NONE(GetIntervalDecimal, NO_CLOCKS), NONE(GetIntervalFraction, NO_CLOCKS),
    NONE(GetShiftDecimal, NO_CLOCKS), NONE(GetShiftFraction, NO_CLOCKS),
    NONE(SetIntervalDecimal, NO_CLOCKS), NONE(SetIntervalFraction, NO_CLOCKS),
    NONE(SetShiftDecimal, NO_CLOCKS), NONE(SetShiftFraction, NO_CLOCKS),
    NONE(EvaluateDiscreteStates, NO_EVENTS), NONE(UpdateDiscreteStates, NO_EVENTS),
    NONE(EnterContinuousTimeMode, ME), NONE(CompletedIntegratorStep, ME), NONE(SetTime, ME),
    NONE(SetContinuousStates, ME), NONE(GetContinuousStateDerivatives, ME),
    NONE(GetEventIndicators, ME), NONE(GetContinuousStates, ME),
    NONE(GetNominalsOfContinuousStates, ME), NONE(GetNumberOfEventIndicators, ME),
    NONE(GetNumberOfContinuousStates, ME),
    /* Only in Event Mode, which these FMUs never enter: refused in every state. */
    [EnterStepMode] = {"fmi3EnterStepMode", IN(M_EVENT), KEEP, KEEP, NO_VALUES, T_NONE, 0,
                       NULL},
    NONE(GetOutputDerivatives, "maxOutputDerivativeOrder is 0"),
    /* A discarded step leaves the FMU as it was (fmi3Discard, sec. 2.2.4): in Step Mode. */
    [DoStep] = {"fmi3DoStep", S_STEP, KEEP, KEEP, NO_VALUES, T_NONE, A_STEP | A_OUT, NULL},
    NONE(ActivateModelPartition, "a Scheduled Execution function; this FMU is for "
         "Co-Simulation only"),
};

/* pythonfmu3's entry points, resolved once. */
static struct {
    fmi3InstantiateCoSimulationTYPE *InstantiateCoSimulation;
    fmi3FreeInstanceTYPE *FreeInstance;
    fmi3SetDebugLoggingTYPE *SetDebugLogging;
    fmi3EnterInitializationModeTYPE *EnterInitializationMode;
    fmi3ExitInitializationModeTYPE *ExitInitializationMode;
    fmi3TerminateTYPE *Terminate;
    fmi3ResetTYPE *Reset;
    fmi3GetFloat64TYPE *GetFloat64;
    fmi3GetInt32TYPE *GetInt32;
    fmi3GetStringTYPE *GetString;
    fmi3SetFloat64TYPE *SetFloat64;
    fmi3SetInt32TYPE *SetInt32;
    fmi3SetStringTYPE *SetString;
    fmi3GetFMUStateTYPE *GetFMUState;
    fmi3SetFMUStateTYPE *SetFMUState;
    fmi3FreeFMUStateTYPE *FreeFMUState;
    fmi3SerializedFMUStateSizeTYPE *SerializedFMUStateSize;
    fmi3SerializeFMUStateTYPE *SerializeFMUState;
    fmi3DeserializeFMUStateTYPE *DeserializeFMUState;
    fmi3DoStepTYPE *DoStep;
    fmi3SetTimeTYPE *SetTime;
} P;

static const char *resolve(void *lib) {
#define RESOLVE(field)                                                                       \
    if ((*(void **)&P.field = dlsym(lib, "fmi3" #field)) == NULL) return "fmi3" #field;
    RESOLVE(InstantiateCoSimulation)
    RESOLVE(FreeInstance)
    RESOLVE(SetDebugLogging)
    RESOLVE(EnterInitializationMode)
    RESOLVE(ExitInitializationMode)
    RESOLVE(Terminate)
    RESOLVE(Reset)
    RESOLVE(GetFloat64)
    RESOLVE(GetInt32)
    RESOLVE(GetString)
    RESOLVE(SetFloat64)
    RESOLVE(SetInt32)
    RESOLVE(SetString)
    RESOLVE(GetFMUState)
    RESOLVE(SetFMUState)
    RESOLVE(FreeFMUState)
    RESOLVE(SerializedFMUStateSize)
    RESOLVE(SerializeFMUState)
    RESOLVE(DeserializeFMUState)
    RESOLVE(DoStep)
    RESOLVE(SetTime)
#undef RESOLVE
    return NULL;
}

static int reset_inner(void *inner) { return P.Reset(inner); }
static void free_inner(void *inner) { P.FreeInstance(inner); }
static int get_state(void *inner, void **s) { return P.GetFMUState(inner, s); }
static int set_state(void *inner, void *s) { return P.SetFMUState(inner, s); }
static int free_state(void *inner, void **s) { return P.FreeFMUState(inner, s); }
static int state_bytes(void *inner, void *s, size_t *n) {
    return P.SerializedFMUStateSize(inner, s, n);
}
static int serialize(void *inner, void *s, char *b, size_t n) {
    return P.SerializeFMUState(inner, s, (fmi3Byte *)b, n);
}
static int deserialize(void *inner, const char *b, size_t n, void **s) {
    return P.DeserializeFMUState(inner, (const fmi3Byte *)b, n, s);
}

const Layer LAYER = {
    .instantiate = "fmi3InstantiateCoSimulation",
    .free_instance = "fmi3FreeInstance",
    .rules = RULES,
    .error_state = M_TERMINATED,
    /* sec. 2.3.2 Instantiated: variables with initial = "exact" or "approx" (the
       parameters) and the inputs, whose start values importers set there (fmpy does);
       2.3.4 Initialization Mode: initial = "exact" and the inputs; 4.2.1 Step Mode: the
       inputs and the tunable parameters. The independent variable: never. */
    .settable = {[M_INSTANTIATED] = KIND(K_FIXED) | KIND(K_TUNABLE) | KIND(K_INPUT),
                 [M_INITIALIZATION] = KIND(K_FIXED) | KIND(K_TUNABLE) | KIND(K_INPUT),
                 [M_STEP] = KIND(K_INPUT) | KIND(K_TUNABLE)},
    .state_names = {[M_INSTANTIATED] = "Instantiated",
                    [M_CONFIGURATION] = "Configuration Mode",
                    [M_INITIALIZATION] = "Initialization Mode", [M_STEP] = "Step Mode",
                    [M_EVENT] = "Event Mode", [M_TERMINATED] = "Terminated",
                    [M_FATAL] = "the end after fmi3Fatal"},
    .resolve = resolve,
    .reset = reset_inner,
    .free_inner = free_inner,
    .get_state = get_state,
    .set_state = set_state,
    .free_state = free_state,
    .state_size = state_bytes,
    .serialize = serialize,
    .deserialize = deserialize,
};

/* An FMI 3.0 importer's logger has no instance name: it leads the message. */
static void emit(const Host *host, const char *name, int status, const char *category,
                 const char *message) {
    char text[4096 + 256];
    snprintf(text, sizeof text, "%s: %s", name != NULL ? name : MRISE_MODEL, message);
    ((fmi3LogMessageCallback)host->logger)(host->env, (fmi3Status)status, category, text);
}

/* pythonfmu3's messages pass through here on their way to the importer. */
static void relay(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                  fmi3String message) {
    relay_message((Slot *)env, status, category, message);
}

/* ---------------------------------------------------------------------------------------
 * FMI 3.0
 */

EXPORT const char *fmi3GetVersion(void) { return "3.0"; }

#define REFUSE(...)                                                                          \
    do {                                                                                     \
        host_log(logMessage != NULL ? &host : NULL, name, fmi3Error,                         \
                 "fmi3InstantiateCoSimulation: " __VA_ARGS__);                               \
        return NULL;                                                                         \
    } while (0)

EXPORT fmi3Instance fmi3InstantiateCoSimulation(
        fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
        fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
        fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
        size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
        fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    const char *name = instanceName != NULL && instanceName[0] != '\0' ? instanceName
                                                                       : MRISE_MODEL;
    Host host = {emit, (void *)logMessage, instanceEnvironment};
    if (logMessage == NULL) REFUSE("no logMessage callback");
    if (instanceName == NULL || instanceName[0] == '\0') REFUSE("no instance name");
    if (instantiationToken == NULL || strcmp(instantiationToken, MRISE_GUID) != 0)
        REFUSE("instantiationToken %s is not this FMU's (%s): the modelDescription.xml does "
               "not belong to this binary", instantiationToken ? instantiationToken : "(null)",
               MRISE_GUID);
    if (eventModeUsed) REFUSE("event mode was asked for; this FMU has none (hasEventMode)");
    if (nRequiredIntermediateVariables > 0)
        REFUSE("%zu intermediate variables were asked for; this FMU has none (no variable "
               "has intermediateUpdate = true)", nRequiredIntermediateVariables);
    if (resourcePath == NULL || resourcePath[0] == '\0') REFUSE("no resource path");
    const char *why = NULL;
    char *dir = existing_folder(resourcePath, &why);
    if (dir == NULL) REFUSE("the resource path %s %s", resourcePath, why);
    const char *load_error = load_inner();
    if (load_error != NULL) {
        free(dir);
        REFUSE("%s", load_error);
    }
    Adapter *a = attach(instanceName, &host, loggingOn, dir, NULL);
    if (a == NULL) REFUSE("out of memory");
    Slot *s = a->slot;
    if (s->inner == NULL) {
        /* pythonfmu3 always logs, so that refusals are seen (relay_message filters). */
        s->inner = P.InstantiateCoSimulation(instanceName, instantiationToken, s->key, visible,
                                              1, fmi3False, fmi3False, NULL, 0, s, relay,
                                              NULL);
        bind(s);
    }
    return publish(a);
}
#undef REFUSE

#define NOT_CO_SIMULATION(kind)                                                              \
    host_log(logMessage != NULL ? &host : NULL,                                              \
             instanceName != NULL && instanceName[0] != '\0' ? instanceName : MRISE_MODEL,   \
             fmi3Error, "fmi3Instantiate" kind ": this FMU is for Co-Simulation only");     \
    return NULL;

EXPORT fmi3Instance fmi3InstantiateModelExchange(
        fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
        fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
        fmi3LogMessageCallback logMessage) {
    Host host = {emit, (void *)logMessage, instanceEnvironment};
    NOT_CO_SIMULATION("ModelExchange")
}

EXPORT fmi3Instance fmi3InstantiateScheduledExecution(
        fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
        fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
        fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
        fmi3LockPreemptionCallback lockPreemption,
        fmi3UnlockPreemptionCallback unlockPreemption) {
    Host host = {emit, (void *)logMessage, instanceEnvironment};
    NOT_CO_SIMULATION("ScheduledExecution")
}

EXPORT void fmi3FreeInstance(fmi3Instance instance) { release(instance); }

/* A call on an instance, through the gate: `a`, or fmi3Error. */
#define GATE(fn, args)                                                                       \
    Adapter *a = gate(instance, fn, args);                                                   \
    if (a == NULL) return fmi3Error;
#define INNER (a->slot->inner)
#define FORWARD(fn, args, call)                                                              \
    GATE(fn, args)                                                                           \
    return finish(a, fn, call);
/* A function these FMUs do not provide: the gate answers (fmi3Error, logged). */
#define NOT_PROVIDED(fn)                                                                     \
    gate(instance, fn, NULL);                                                                \
    return fmi3Error;

/* The value calls of one FMI 3.0 type: pythonfmu3's (Forwarded; one with no values does
   nothing, and pythonfmu3 never sees it), or the gate's alone (Gated: no variable has the
   type, so only a call with no values passes). */
#define VALUE_ARGS                                                                           \
    Args args = {.vr = valueReferences, .nvr = nValueReferences, .values = values,          \
                 .nvalues = nValues};
#define FORWARDED(Type)                                                                      \
    EXPORT fmi3Status fmi3Get##Type(fmi3Instance instance,                                  \
                                    const fmi3ValueReference valueReferences[],             \
                                    size_t nValueReferences, fmi3##Type values[],           \
                                    size_t nValues) {                                       \
        VALUE_ARGS                                                                           \
        FORWARD(Get##Type, &args, nValueReferences == 0 || DIRECT_GET_##Type ? fmi3OK      \
                : P.Get##Type(INNER, valueReferences, nValueReferences, values, nValues))  \
    }                                                                                        \
    EXPORT fmi3Status fmi3Set##Type(fmi3Instance instance,                                  \
                                    const fmi3ValueReference valueReferences[],             \
                                    size_t nValueReferences, const fmi3##Type values[],     \
                                    size_t nValues) {                                       \
        VALUE_ARGS                                                                           \
        FORWARD(Set##Type, &args, nValueReferences == 0 || DIRECT_SET_##Type ? fmi3OK      \
                : P.Set##Type(INNER, valueReferences, nValueReferences, values, nValues))  \
    }
/* The direct path (direct.c) of the Float64 calls, which serves what it can without
   pythonfmu3; the other forwarded types always go to pythonfmu3. */
#define DIRECT_GET_Float64 direct_get(a, valueReferences, nValueReferences, values)
#define DIRECT_SET_Float64 direct_set(a, valueReferences, nValueReferences, values)
#define DIRECT_GET_Int32 0
#define DIRECT_SET_Int32 0
#define DIRECT_GET_String 0
#define DIRECT_SET_String 0
#define GATED(Type)                                                                          \
    EXPORT fmi3Status fmi3Get##Type(fmi3Instance instance,                                  \
                                    const fmi3ValueReference valueReferences[],             \
                                    size_t nValueReferences, fmi3##Type values[],           \
                                    size_t nValues) {                                       \
        VALUE_ARGS                                                                           \
        FORWARD(Get##Type, &args, fmi3OK)                                                    \
    }                                                                                        \
    EXPORT fmi3Status fmi3Set##Type(fmi3Instance instance,                                  \
                                    const fmi3ValueReference valueReferences[],             \
                                    size_t nValueReferences, const fmi3##Type values[],     \
                                    size_t nValues) {                                       \
        VALUE_ARGS                                                                           \
        FORWARD(Set##Type, &args, fmi3OK)                                                    \
    }

FORWARDED(Float64)
FORWARDED(Int32)
FORWARDED(String)
GATED(Float32)
GATED(Int8)
GATED(UInt8)
GATED(Int16)
GATED(UInt16)
GATED(UInt32)
GATED(Int64)
GATED(UInt64)
GATED(Boolean)

EXPORT fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                                size_t nValues) {
    VALUE_ARGS
    FORWARD(GetBinary, &args, fmi3OK)
}

EXPORT fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const size_t valueSizes[], const fmi3Binary
                                values[], size_t nValues) {
    VALUE_ARGS
    FORWARD(SetBinary, &args, fmi3OK)
}

EXPORT fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn,
                                      size_t nCategories, const fmi3String categories[]) {
    Args args = {.categories = categories, .ncategories = nCategories};
    GATE(SetDebugLogging, &args)
    a->logging_on = loggingOn;
    return finish(a, SetDebugLogging, P.SetDebugLogging(INNER, 1, 0, NULL));
}

EXPORT fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                             fmi3Float64 communicationStepSize,
                             fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                             fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                             fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    Args args = {.time = currentCommunicationPoint, .step = communicationStepSize,
                 .out = {eventHandlingNeeded, terminateSimulation, earlyReturn,
                         lastSuccessfulTime}, .nout = 4};
    GATE(DoStep, &args)
    *eventHandlingNeeded = *terminateSimulation = *earlyReturn = fmi3False;
    int status = direct_step(a, currentCommunicationPoint, communicationStepSize); /* direct.c */
    if (status < 0)
        status = P.DoStep(INNER, currentCommunicationPoint, communicationStepSize,
                          noSetFMUStatePriorToCurrentPoint, eventHandlingNeeded,
                          terminateSimulation, earlyReturn, lastSuccessfulTime);
    status = finish(a, DoStep, status);
    /* pythonfmu3 does not say how far it got: all of the step, or (refused or failed) none. */
    *lastSuccessfulTime = a->time;
    *eventHandlingNeeded = *earlyReturn = fmi3False;
    return status;
}

EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                              fmi3Float64 tolerance, fmi3Float64 startTime,
                                              fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    Args args = {.tolerance_defined = toleranceDefined, .tolerance = tolerance,
                 .start = startTime, .stop_defined = stopTimeDefined, .stop = stopTime};
    GATE(EnterInitializationMode, &args)
    int status = P.EnterInitializationMode(INNER, toleranceDefined, tolerance, startTime,
                                           stopTimeDefined, stopTime);
    /* pythonfmu3 drops the start time: it reaches the slave through pythonfmu3's fmi3SetTime
       (the slave's set_time, mrise_binding3), which no importer can call (it is a Model
       Exchange function, refused above). */
    if (status <= fmi3Warning && !a->refused) {
        int set = P.SetTime(INNER, startTime);
        if (set > status) status = set;
    }
    return finish(a, EnterInitializationMode, status);
}

EXPORT fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    FORWARD(ExitInitializationMode, NULL, P.ExitInitializationMode(INNER))
}

EXPORT fmi3Status fmi3Terminate(fmi3Instance instance) {
    FORWARD(Terminate, NULL, P.Terminate(INNER))
}

EXPORT fmi3Status fmi3Reset(fmi3Instance instance) { FORWARD(Reset, NULL, reset_slot(a->slot)) }

EXPORT fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState* FMUState) {
    return state_get(instance, GetFMUState, FMUState);
}

EXPORT fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    return state_set(instance, SetFMUState, FMUState);
}

EXPORT fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState* FMUState) {
    return state_free(instance, FreeFMUState, FMUState);
}

EXPORT fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t*
                                             size) {
    return state_size(instance, SerializedFMUStateSize, FMUState, size);
}

EXPORT fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte
                                        serializedState[], size_t size) {
    return state_serialize(instance, SerializeFMUState, FMUState, (char *)serializedState, size);
}

EXPORT fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                          size_t size, fmi3FMUState* FMUState) {
    return state_deserialize(instance, DeserializeFMUState, (const char *)serializedState, size,
                             FMUState);
}

/* The functions these FMUs do not provide, or that are allowed in no state they enter:
   fmi3Error with the reason of their row. */
EXPORT fmi3Status fmi3EnterEventMode(fmi3Instance instance) { NOT_PROVIDED(EnterEventMode) }

EXPORT fmi3Status fmi3EnterStepMode(fmi3Instance instance) { NOT_PROVIDED(EnterStepMode) }

EXPORT fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Clock values[]) {
    NOT_PROVIDED(GetClock)
}

EXPORT fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Clock values[]) {
    NOT_PROVIDED(SetClock)
}

EXPORT fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference
                                                      valueReference, size_t* nDependencies) {
    NOT_PROVIDED(GetNumberOfVariableDependencies)
}

EXPORT fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                              size_t elementIndicesOfDependent[], fmi3ValueReference
                                              independents[], size_t elementIndicesOfIndependents[],
                                              fmi3DependencyKind dependencyKinds[], size_t
                                              nDependencies) {
    NOT_PROVIDED(GetVariableDependencies)
}

EXPORT fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference
                                               unknowns[], size_t nUnknowns, const
                                               fmi3ValueReference knowns[], size_t nKnowns, const
                                               fmi3Float64 seed[], size_t nSeed, fmi3Float64
                                               sensitivity[], size_t nSensitivity) {
    NOT_PROVIDED(GetDirectionalDerivative)
}

EXPORT fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference
                                           unknowns[], size_t nUnknowns, const fmi3ValueReference
                                           knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                           size_t nSeed, fmi3Float64 sensitivity[], size_t
                                           nSensitivity) {
    NOT_PROVIDED(GetAdjointDerivative)
}

EXPORT fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    NOT_PROVIDED(EnterConfigurationMode)
}

EXPORT fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    NOT_PROVIDED(ExitConfigurationMode)
}

EXPORT fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference
                                         valueReferences[], size_t nValueReferences, fmi3Float64
                                         intervals[], fmi3IntervalQualifier qualifiers[]) {
    NOT_PROVIDED(GetIntervalDecimal)
}

EXPORT fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference
                                          valueReferences[], size_t nValueReferences, fmi3UInt64
                                          counters[], fmi3UInt64 resolutions[],
                                          fmi3IntervalQualifier qualifiers[]) {
    NOT_PROVIDED(GetIntervalFraction)
}

EXPORT fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference
                                      valueReferences[], size_t nValueReferences, fmi3Float64
                                      shifts[]) {
    NOT_PROVIDED(GetShiftDecimal)
}

EXPORT fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference
                                       valueReferences[], size_t nValueReferences, fmi3UInt64
                                       counters[], fmi3UInt64 resolutions[]) {
    NOT_PROVIDED(GetShiftFraction)
}

EXPORT fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference
                                         valueReferences[], size_t nValueReferences, const
                                         fmi3Float64 intervals[]) {
    NOT_PROVIDED(SetIntervalDecimal)
}

EXPORT fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference
                                          valueReferences[], size_t nValueReferences, const
                                          fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    NOT_PROVIDED(SetIntervalFraction)
}

EXPORT fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference
                                      valueReferences[], size_t nValueReferences, const fmi3Float64
                                      shifts[]) {
    NOT_PROVIDED(SetShiftDecimal)
}

EXPORT fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference
                                       valueReferences[], size_t nValueReferences, const fmi3UInt64
                                       counters[], const fmi3UInt64 resolutions[]) {
    NOT_PROVIDED(SetShiftFraction)
}

EXPORT fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    NOT_PROVIDED(EvaluateDiscreteStates)
}

EXPORT fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean*
                                           discreteStatesNeedUpdate, fmi3Boolean*
                                           terminateSimulation, fmi3Boolean*
                                           nominalsOfContinuousStatesChanged, fmi3Boolean*
                                           valuesOfContinuousStatesChanged, fmi3Boolean*
                                           nextEventTimeDefined, fmi3Float64* nextEventTime) {
    NOT_PROVIDED(UpdateDiscreteStates)
}

EXPORT fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    NOT_PROVIDED(EnterContinuousTimeMode)
}

EXPORT fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean
                                              noSetFMUStatePriorToCurrentPoint, fmi3Boolean*
                                              enterEventMode, fmi3Boolean* terminateSimulation) {
    NOT_PROVIDED(CompletedIntegratorStep)
}

EXPORT fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) { NOT_PROVIDED(SetTime) }

EXPORT fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64
                                          continuousStates[], size_t nContinuousStates) {
    NOT_PROVIDED(SetContinuousStates)
}

EXPORT fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64
                                                    derivatives[], size_t nContinuousStates) {
    NOT_PROVIDED(GetContinuousStateDerivatives)
}

EXPORT fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                         size_t nEventIndicators) {
    NOT_PROVIDED(GetEventIndicators)
}

EXPORT fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                          size_t nContinuousStates) {
    NOT_PROVIDED(GetContinuousStates)
}

EXPORT fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                                    size_t nContinuousStates) {
    NOT_PROVIDED(GetNominalsOfContinuousStates)
}

EXPORT fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t* nEventIndicators) {
    NOT_PROVIDED(GetNumberOfEventIndicators)
}

EXPORT fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t* nContinuousStates)
                                                  {
    NOT_PROVIDED(GetNumberOfContinuousStates)
}

EXPORT fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference
                                           valueReferences[], size_t nValueReferences, const
                                           fmi3Int32 orders[], fmi3Float64 values[], size_t nValues)
                                           {
    NOT_PROVIDED(GetOutputDerivatives)
}

EXPORT fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference
                                             clockReference, fmi3Float64 activationTime) {
    NOT_PROVIDED(ActivateModelPartition)
}
