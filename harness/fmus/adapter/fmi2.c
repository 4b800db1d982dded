/* The Linux binary of an mrise FMU: an adapter in front of pythonfmu's library.
 *
 * harness/fmus/adapter/__init__.py compiles this file once per FMU, with the Python
 * headers of the build Python (for the PyConfig types only: libpython is never
 * linked, it is opened at run time) and
 *   MRISE_GUID         the guid of the FMU's modelDescription.xml
 *   MRISE_MODEL        the model identifier (names the FMU in messages)
 *   MRISE_INNER        the file name of pythonfmu's library, next to this one
 *   MRISE_RUNTIME      the Python the FMU starts outside a Python process: lines
 *                      "home PATH", "libpython PATH", "path PATH" (module search
 *                      path, in order) and "preload PATH" (libraries opened
 *                      before libpython); a relative PATH is relative to the
 *                      FMU's folder (the parent of binaries/), so an FMU that
 *                      carries its runtime under resources/runtime runs wherever
 *                      it is unpacked.
 *   MRISE_VARIABLES    the FMU's variables by value reference, from the contract
 *   MRISE_VARIABLE_NAMES  (type, kind, name: see core.c)
 *
 * What the adapter adds to pythonfmu's library:
 *
 * - Its own Python, isolated. In a process that already runs Python (fmpy, our
 *   master, libcosimpy) the running interpreter is used. In any other process
 *   the adapter's load (an ELF constructor, so the dynamic loader's lock
 *   serialises it against every other FMU loading on another thread) opens the
 *   runtime's libraries with RTLD_GLOBAL, so that pythonfmu and Python's
 *   extension modules resolve them, and starts the interpreter from a PyConfig:
 *   isolated mode, UTF-8 mode, the home and module search path above, no site,
 *   no user site, no PYTHON* variables, no signal handlers, no bytecode
 *   written. Nothing of the host's PATH, Pythons or environment is read. It is
 *   never finalised: pythonfmu's library is finalised before its static
 *   destructors run (they release its state twice otherwise), and the
 *   interpreter goes with the process. A libpython of another Python already
 *   loaded and not started (LD_PRELOAD) is refused with the reason at
 *   instantiation: two libpythons in one process crash it.
 * - The whole FMI surface, through one table (RULES below, one row per function):
 *   every FMI 2.0 function is exported, and every call on an instance passes the
 *   core's gate before pythonfmu sees it: the handle (a number the adapter can
 *   check, unique in the process across FMUs and copies, never reused), the
 *   state machine of FMI 2.0.4 sec. 4.2.4 (the states a call is allowed in and
 *   the one it leads to; an fmi2Error leads to the error state, from which only
 *   fmi2Reset, fmi2FreeInstance, the FMU-state calls and the gets lead on, as
 *   sec. 2.1.3 says), its arguments (NULL, counts, finite times, the time the
 *   FMU is at, a declared stopTime), and the value references, their types and
 *   what a set may write in the state (compiled in from the contract). A refused
 *   call answers fmi2Error with the reason logged and never reaches pythonfmu.
 *   Functions these FMUs do not provide (Model Exchange, derivatives,
 *   asynchronous steps) answer fmi2Error with the reason. The status functions
 *   are answered by the adapter (fmi2Terminated after a discarded step).
 * - In step mode the Float64 gets and sets and the doSteps that passed the gate go to the
 *   Python slave directly (direct.c), without pythonfmu's per-call wrapper: the same values,
 *   calls and messages, about half the FMI layer's cost per call.
 * - FMU states are the adapter's: see core.c (no pointer of pythonfmu's ever
 *   reaches the importer; serialised states carry a header and a checksum).
 * - A call the Python slave refuses (it logs the category MRISE_REFUSED and
 *   changes nothing: a value its rules refuse) returns fmi2Error; pythonfmu
 *   alone can only report fmi2OK, fmi2Discard or, when Python raises, fmi2Fatal
 *   with the instance gone. After fmi2Fatal every call returns fmi2Error
 *   without touching pythonfmu.
 * - The GUID is checked (pythonfmu never passes it on) and the resource URI is
 *   decoded completely (pythonfmu decodes only "%20").
 * - fmi2FreeInstance resets pythonfmu's instance and keeps it (up to POOL_SIZE)
 *   for the next fmi2Instantiate of the same resources: each of pythonfmu's
 *   instantiations re-runs the slave script and leaks about 1 KiB of Python
 *   objects; a reset leaks nothing. For the pool to outlive an importer's
 *   dlclose (fmpy closes the library at every fmi2FreeInstance), this library
 *   marks itself RTLD_NODELETE.
 *
 * The FMI types are declared here (FMI 2.0, fmi2TypesPlatform.h "default").
 *
 * This file is the FMI 2.0 layer: FMI 2.0's table and entry points on the version-neutral
 * core (core.c), with which it is compiled; fmi3.c is the FMI 3.0 layer in front of
 * pythonfmu3's library on the same core.
 */
#include <dlfcn.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core.h"

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime,
               fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;
typedef struct {
    fmi2Boolean newDiscreteStatesNeeded, terminateSimulation, nominalsOfContinuousStatesChanged,
        valuesOfContinuousStatesChanged, nextEventTimeDefined;
    fmi2Real nextEventTime;
} fmi2EventInfo;

/* ---------------------------------------------------------------------------------------
 * The table: FMI 2.0.4, sec. 4.2.4 (the Co-Simulation state machine and its table of the
 * calls allowed per state), sec. 2.1 (arguments) and this FMU's capabilities
 * (modelDescription.xml: no directional derivatives, no input interpolation, no output
 * derivatives, no asynchronous steps, Co-Simulation only).
 */

enum {
    SetDebugLogging, SetupExperiment, EnterInitializationMode, ExitInitializationMode,
    Terminate, Reset, GetReal, GetInteger, GetBoolean, GetString, SetReal, SetInteger,
    SetBoolean, SetString, GetFMUstate, SetFMUstate, FreeFMUstate, SerializedFMUstateSize,
    SerializeFMUstate, DeSerializeFMUstate, GetDirectionalDerivative, SetRealInputDerivatives,
    GetRealOutputDerivatives, DoStep, CancelStep, GetStatus, GetRealStatus, GetIntegerStatus,
    GetBooleanStatus, GetStringStatus, EnterEventMode, NewDiscreteStates,
    EnterContinuousTimeMode, CompletedIntegratorStep, SetTime, SetContinuousStates,
    GetDerivatives, GetEventIndicators, GetContinuousStates, GetNominalsOfContinuousStates,
    N_FUNCTIONS
};

/* The states, by the standard's names: instantiated, initializationMode, stepComplete,
   stepFailed, terminated, error (fatal: no call at all). */
#define S_INST IN(M_INSTANTIATED)
#define S_INIT IN(M_INITIALIZATION)
#define S_STEP IN(M_STEP)
#define S_FAILED IN(M_STEP_FAILED)
#define S_TERM IN(M_TERMINATED)
#define S_ERR IN(M_ERROR)
/* fmi2Set*: footnotes 1 (instantiated), 2 (initializationMode), 3 (stepComplete). */
#define SETTABLE (S_INST | S_INIT | S_STEP)
/* fmi2Get*: in stepFailed, terminated and error for debugging (footnotes 7, 8). */
#define GETTABLE (S_INIT | S_STEP | S_FAILED | S_TERM | S_ERR)
/* Every state with an instance, fatal aside. */
#define ANY_BUT_START (S_INST | S_INIT | S_STEP | S_FAILED | S_TERM | S_ERR)
/* fmi2Get*Status: stepComplete, stepInProgress (never entered), stepFailed, terminated. */
#define STATUS_STATES (S_STEP | S_FAILED | S_TERM)
#define ME "a Model Exchange function; this FMU is for Co-Simulation only"

static const Rule RULES[N_FUNCTIONS] = {
    [SetDebugLogging] = {"fmi2SetDebugLogging", ANY_BUT_START, KEEP, KEEP, NO_VALUES, T_NONE,
                         A_CATEGORIES, NULL},
    [SetupExperiment] = {"fmi2SetupExperiment", S_INST, KEEP, KEEP, NO_VALUES, T_NONE,
                         A_EXPERIMENT, NULL},
    [EnterInitializationMode] = {"fmi2EnterInitializationMode", S_INST, M_INITIALIZATION, KEEP,
                                 NO_VALUES, T_NONE, 0, NULL},
    [ExitInitializationMode] = {"fmi2ExitInitializationMode", S_INIT, M_STEP, KEEP, NO_VALUES,
                                T_NONE, 0, NULL},
    [Terminate] = {"fmi2Terminate", S_STEP | S_FAILED, M_TERMINATED, KEEP, NO_VALUES, T_NONE,
                   0, NULL},
    [Reset] = {"fmi2Reset", ANY_BUT_START, M_INSTANTIATED, KEEP, NO_VALUES, T_NONE, 0, NULL},
    [GetReal] = {"fmi2GetReal", GETTABLE, KEEP, KEEP, GETS, T_FLOAT64, A_VALUES, NULL},
    [GetInteger] = {"fmi2GetInteger", GETTABLE, KEEP, KEEP, GETS, T_INT32, A_VALUES, NULL},
    [GetBoolean] = {"fmi2GetBoolean", GETTABLE, KEEP, KEEP, GETS, T_BOOLEAN, A_VALUES, NULL},
    [GetString] = {"fmi2GetString", GETTABLE, KEEP, KEEP, GETS, T_STRING, A_VALUES, NULL},
    [SetReal] = {"fmi2SetReal", SETTABLE, KEEP, KEEP, SETS, T_FLOAT64, A_VALUES, NULL},
    [SetInteger] = {"fmi2SetInteger", SETTABLE, KEEP, KEEP, SETS, T_INT32, A_VALUES, NULL},
    [SetBoolean] = {"fmi2SetBoolean", SETTABLE, KEEP, KEEP, SETS, T_BOOLEAN, A_VALUES, NULL},
    [SetString] = {"fmi2SetString", SETTABLE, KEEP, KEEP, SETS, T_STRING,
                   A_VALUES | A_STRINGS, NULL},
    [GetFMUstate] = {"fmi2GetFMUstate", ANY_BUT_START, KEEP, KEEP, NO_VALUES, T_NONE, A_OUT,
                     NULL},
    [SetFMUstate] = {"fmi2SetFMUstate", ANY_BUT_START, KEEP, KEEP, NO_VALUES, T_NONE, 0, NULL},
    [FreeFMUstate] = {"fmi2FreeFMUstate", ANY_BUT_START, KEEP, KEEP, NO_VALUES, T_NONE, 0,
                      NULL},
    [SerializedFMUstateSize] = {"fmi2SerializedFMUstateSize", ANY_BUT_START, KEEP, KEEP,
                                NO_VALUES, T_NONE, A_OUT, NULL},
    [SerializeFMUstate] = {"fmi2SerializeFMUstate", ANY_BUT_START, KEEP, KEEP, NO_VALUES,
                           T_NONE, A_OUT, NULL},
    [DeSerializeFMUstate] = {"fmi2DeSerializeFMUstate", ANY_BUT_START, KEEP, KEEP, NO_VALUES,
                             T_NONE, A_OUT, NULL},
    [GetDirectionalDerivative] = {"fmi2GetDirectionalDerivative", GETTABLE, KEEP, KEEP,
                                  NO_VALUES, T_NONE, 0,
                                  "providesDirectionalDerivative is false"},
    [SetRealInputDerivatives] = {"fmi2SetRealInputDerivatives", S_INST | S_INIT | S_STEP,
                                 KEEP, KEEP, NO_VALUES, T_NONE, 0,
                                 "canInterpolateInputs is false"},
    [GetRealOutputDerivatives] = {"fmi2GetRealOutputDerivatives",
                                  S_STEP | S_FAILED | S_TERM | S_ERR, KEEP, KEEP, NO_VALUES,
                                  T_NONE, 0, "maxOutputDerivativeOrder is 0"},
    [DoStep] = {"fmi2DoStep", S_STEP, KEEP, M_STEP_FAILED, NO_VALUES, T_NONE, A_STEP, NULL},
    [CancelStep] = {"fmi2CancelStep", 0, KEEP, KEEP, NO_VALUES, T_NONE, 0,
                    "every fmi2DoStep completes before it returns (never fmi2Pending): there "
                    "is no step in progress to cancel"},
    [GetStatus] = {"fmi2GetStatus", STATUS_STATES, KEEP, KEEP, NO_VALUES, T_NONE, A_OUT, NULL},
    [GetRealStatus] = {"fmi2GetRealStatus", STATUS_STATES, KEEP, KEEP, NO_VALUES, T_NONE, A_OUT,
                       NULL},
    [GetIntegerStatus] = {"fmi2GetIntegerStatus", STATUS_STATES, KEEP, KEEP, NO_VALUES, T_NONE,
                          A_OUT, NULL},
    [GetBooleanStatus] = {"fmi2GetBooleanStatus", STATUS_STATES, KEEP, KEEP, NO_VALUES, T_NONE,
                          A_OUT, NULL},
    [GetStringStatus] = {"fmi2GetStringStatus", STATUS_STATES, KEEP, KEEP, NO_VALUES, T_NONE,
                         A_OUT, NULL},
    [EnterEventMode] = {"fmi2EnterEventMode", 0, KEEP, KEEP, NO_VALUES, T_NONE, 0, ME},
    [NewDiscreteStates] = {"fmi2NewDiscreteStates", 0, KEEP, KEEP, NO_VALUES, T_NONE, 0, ME},
    [EnterContinuousTimeMode] = {"fmi2EnterContinuousTimeMode", 0, KEEP, KEEP, NO_VALUES,
                                 T_NONE, 0, ME},
    [CompletedIntegratorStep] = {"fmi2CompletedIntegratorStep", 0, KEEP, KEEP, NO_VALUES,
                                 T_NONE, 0, ME},
    [SetTime] = {"fmi2SetTime", 0, KEEP, KEEP, NO_VALUES, T_NONE, 0, ME},
    [SetContinuousStates] = {"fmi2SetContinuousStates", 0, KEEP, KEEP, NO_VALUES, T_NONE, 0,
                             ME},
    [GetDerivatives] = {"fmi2GetDerivatives", 0, KEEP, KEEP, NO_VALUES, T_NONE, 0, ME},
    [GetEventIndicators] = {"fmi2GetEventIndicators", 0, KEEP, KEEP, NO_VALUES, T_NONE, 0, ME},
    [GetContinuousStates] = {"fmi2GetContinuousStates", 0, KEEP, KEEP, NO_VALUES, T_NONE, 0,
                             ME},
    [GetNominalsOfContinuousStates] = {"fmi2GetNominalsOfContinuousStates", 0, KEEP, KEEP,
                                       NO_VALUES, T_NONE, 0, ME},
};

/* pythonfmu's entry points, resolved once. */
static struct {
    fmi2Component (*instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                 const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
    void (*freeInstance)(fmi2Component);
    fmi2Status (*setDebugLogging)(fmi2Component, fmi2Boolean, size_t, const fmi2String[]);
    fmi2Status (*setupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean,
                                  fmi2Real);
    fmi2Status (*enterInitializationMode)(fmi2Component);
    fmi2Status (*exitInitializationMode)(fmi2Component);
    fmi2Status (*terminate)(fmi2Component);
    fmi2Status (*reset)(fmi2Component);
    fmi2Status (*getReal)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);
    fmi2Status (*getInteger)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Integer[]);
    fmi2Status (*getBoolean)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Boolean[]);
    fmi2Status (*getString)(fmi2Component, const fmi2ValueReference[], size_t, fmi2String[]);
    fmi2Status (*setReal)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Real[]);
    fmi2Status (*setInteger)(fmi2Component, const fmi2ValueReference[], size_t,
                             const fmi2Integer[]);
    fmi2Status (*setBoolean)(fmi2Component, const fmi2ValueReference[], size_t,
                             const fmi2Boolean[]);
    fmi2Status (*setString)(fmi2Component, const fmi2ValueReference[], size_t,
                            const fmi2String[]);
    fmi2Status (*getFMUstate)(fmi2Component, fmi2FMUstate *);
    fmi2Status (*setFMUstate)(fmi2Component, fmi2FMUstate);
    fmi2Status (*freeFMUstate)(fmi2Component, fmi2FMUstate *);
    fmi2Status (*serializedFMUstateSize)(fmi2Component, fmi2FMUstate, size_t *);
    fmi2Status (*serializeFMUstate)(fmi2Component, fmi2FMUstate, fmi2Byte[], size_t);
    fmi2Status (*deSerializeFMUstate)(fmi2Component, const fmi2Byte[], size_t, fmi2FMUstate *);
    fmi2Status (*doStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
} F;

static const char *resolve(void *lib) {
#define RESOLVE(field, symbol)                                                               \
    if ((*(void **)&F.field = dlsym(lib, symbol)) == NULL) return symbol;
    RESOLVE(instantiate, "fmi2Instantiate")
    RESOLVE(freeInstance, "fmi2FreeInstance")
    RESOLVE(setDebugLogging, "fmi2SetDebugLogging")
    RESOLVE(setupExperiment, "fmi2SetupExperiment")
    RESOLVE(enterInitializationMode, "fmi2EnterInitializationMode")
    RESOLVE(exitInitializationMode, "fmi2ExitInitializationMode")
    RESOLVE(terminate, "fmi2Terminate")
    RESOLVE(reset, "fmi2Reset")
    RESOLVE(getReal, "fmi2GetReal")
    RESOLVE(getInteger, "fmi2GetInteger")
    RESOLVE(getBoolean, "fmi2GetBoolean")
    RESOLVE(getString, "fmi2GetString")
    RESOLVE(setReal, "fmi2SetReal")
    RESOLVE(setInteger, "fmi2SetInteger")
    RESOLVE(setBoolean, "fmi2SetBoolean")
    RESOLVE(setString, "fmi2SetString")
    RESOLVE(getFMUstate, "fmi2GetFMUstate")
    RESOLVE(setFMUstate, "fmi2SetFMUstate")
    RESOLVE(freeFMUstate, "fmi2FreeFMUstate")
    RESOLVE(serializedFMUstateSize, "fmi2SerializedFMUstateSize")
    RESOLVE(serializeFMUstate, "fmi2SerializeFMUstate")
    RESOLVE(deSerializeFMUstate, "fmi2DeSerializeFMUstate")
    RESOLVE(doStep, "fmi2DoStep")
#undef RESOLVE
    return NULL;
}

static int reset_inner(void *inner) { return F.reset(inner); }
static void free_inner(void *inner) { F.freeInstance(inner); }
static int get_state(void *inner, void **s) { return F.getFMUstate(inner, s); }
static int set_state(void *inner, void *s) { return F.setFMUstate(inner, s); }
static int free_state(void *inner, void **s) { return F.freeFMUstate(inner, s); }
static int state_bytes(void *inner, void *s, size_t *n) {
    return F.serializedFMUstateSize(inner, s, n);
}
static int serialize(void *inner, void *s, char *b, size_t n) {
    return F.serializeFMUstate(inner, s, b, n);
}
static int deserialize(void *inner, const char *b, size_t n, void **s) {
    return F.deSerializeFMUstate(inner, b, n, s);
}

const Layer LAYER = {
    .instantiate = "fmi2Instantiate",
    .free_instance = "fmi2FreeInstance",
    .rules = RULES,
    .error_state = M_ERROR,
    /* FMI 2.0.4, sec. 4.2.4, footnotes of fmi2Set*: instantiated, variables with initial =
       "exact" or "approx" (the parameters) and the inputs, whose start value the standard
       requires (sec. 2.2.7) and importers set there (fmpy's simulate_fmu does);
       initializationMode, those with initial = "exact" and the inputs; stepComplete, the
       inputs and the tunable parameters. */
    .settable = {[M_INSTANTIATED] = KIND(K_FIXED) | KIND(K_TUNABLE) | KIND(K_INPUT),
                 [M_INITIALIZATION] = KIND(K_FIXED) | KIND(K_TUNABLE) | KIND(K_INPUT),
                 [M_STEP] = KIND(K_INPUT) | KIND(K_TUNABLE)},
    .state_names = {[M_INSTANTIATED] = "instantiated",
                    [M_INITIALIZATION] = "initializationMode", [M_STEP] = "stepComplete",
                    [M_STEP_FAILED] = "stepFailed", [M_TERMINATED] = "terminated",
                    [M_ERROR] = "error", [M_FATAL] = "fatal"},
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

/* An FMI 2.0 importer's logger: its instance name, and the message as the format. */
static void emit(const Host *host, const char *name, int status, const char *category,
                 const char *message) {
    ((fmi2CallbackLogger)host->logger)(host->env, name, (fmi2Status)status, category, message);
}

static Host host_of(const fmi2CallbackFunctions *f) {
    Host host = {emit, f != NULL ? (void *)f->logger : NULL,
                 f != NULL ? f->componentEnvironment : NULL};
    return host;
}

/* pythonfmu's messages pass through here on their way to the importer. */
static void relay(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                  fmi2String category, fmi2String message, ...) {
    (void)name; /* a reused instance keeps pythonfmu's first name: use the importer's */
    relay_message((Slot *)env, status, category, message);
}

/* ---------------------------------------------------------------------------------------
 * FMI 2.0
 */

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

#define REFUSE(...)                                                                          \
    do {                                                                                     \
        host_log(functions != NULL ? &host : NULL, name, fmi2Error,                          \
                 "fmi2Instantiate: " __VA_ARGS__);                                           \
        return NULL;                                                                         \
    } while (0)

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                                     fmi2String resources, const fmi2CallbackFunctions *functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn) {
    const char *name = instanceName != NULL && instanceName[0] != '\0' ? instanceName
                                                                       : MRISE_MODEL;
    if (functions == NULL || functions->logger == NULL) {
        functions = NULL; /* the reason goes to stderr */
    }
    Host host = host_of(functions);
    if (functions == NULL) REFUSE("no callback functions or no logger");
    if (functions->allocateMemory == NULL || functions->freeMemory == NULL)
        REFUSE("the callback functions lack allocateMemory or freeMemory");
    if (instanceName == NULL || instanceName[0] == '\0') REFUSE("no instance name");
    if (fmuType != fmi2CoSimulation)
        REFUSE("this FMU is for Co-Simulation only (fmuType %d)", (int)fmuType);
    if (guid == NULL || strcmp(guid, MRISE_GUID) != 0)
        REFUSE("GUID %s is not this FMU's (%s): the modelDescription.xml does not belong to "
               "this binary", guid ? guid : "(null)", MRISE_GUID);
    if (resources == NULL || resources[0] == '\0') REFUSE("no resource location");
    const char *why = NULL;
    char *dir = uri_folder(resources, &why);
    if (dir == NULL) REFUSE("the resource location %s %s", resources, why);
    const char *load_error = load_inner();
    if (load_error != NULL) {
        free(dir);
        REFUSE("%s", load_error);
    }
    size_t n = strlen(dir);
    char *uri = malloc(n + 8);
    fmi2CallbackFunctions *callbacks = malloc(sizeof *callbacks);
    if (uri == NULL || callbacks == NULL) {
        free(dir), free(uri), free(callbacks);
        REFUSE("out of memory");
    }
    snprintf(uri, n + 8, "file://%s", dir);
    free(dir);
    Adapter *a = attach(instanceName, &host, loggingOn, uri, callbacks);
    if (a == NULL) REFUSE("out of memory");
    Slot *s = a->slot;
    if (s->inner == NULL) {
        fmi2CallbackFunctions *relayed = s->relay;
        relayed->logger = relay;
        relayed->componentEnvironment = s;
        relayed->allocateMemory = functions->allocateMemory;
        relayed->freeMemory = functions->freeMemory;
        relayed->stepFinished = NULL;
        s->inner = F.instantiate(instanceName, fmuType, guid, s->key, relayed, visible, 1);
        bind(s);
    }
    return publish(a);
}
#undef REFUSE

EXPORT void fmi2FreeInstance(fmi2Component c) { release(c); }

/* A call on an instance, through the gate: `a`, or fmi2Error. */
#define GATE(fn, args)                                                                       \
    Adapter *a = gate(c, fn, args);                                                          \
    if (a == NULL) return fmi2Error;
#define INNER (a->slot->inner)
/* A call pythonfmu answers: through the gate, then to pythonfmu, then the state it leads to. */
#define FORWARD(fn, args, call)                                                              \
    GATE(fn, args)                                                                           \
    return finish(a, fn, call);
/* A function these FMUs do not provide: the gate answers (fmi2Error, logged). */
#define NOT_PROVIDED(fn)                                                                     \
    gate(c, fn, NULL);                                                                       \
    return fmi2Error;

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n,
                                      const fmi2String categories[]) {
    Args args = {.categories = categories, .ncategories = n};
    GATE(SetDebugLogging, &args)
    a->logging_on = loggingOn;
    /* pythonfmu always logs, so that refusals are seen (relay_message filters). */
    return finish(a, SetDebugLogging, F.setDebugLogging(INNER, 1, 0, NULL));
}
EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol,
                                      fmi2Real start, fmi2Boolean stopDef, fmi2Real stop) {
    Args args = {.tolerance_defined = tolDef, .tolerance = tol, .start = start,
                 .stop_defined = stopDef, .stop = stop};
    FORWARD(SetupExperiment, &args,
            F.setupExperiment(INNER, tolDef, tol, start, stopDef, stop))
}
EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    FORWARD(EnterInitializationMode, NULL, F.enterInitializationMode(INNER))
}
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    FORWARD(ExitInitializationMode, NULL, F.exitInitializationMode(INNER))
}
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { FORWARD(Terminate, NULL, F.terminate(INNER)) }
EXPORT fmi2Status fmi2Reset(fmi2Component c) { FORWARD(Reset, NULL, reset_slot(a->slot)) }

/* The value calls; one with no values does nothing, and pythonfmu never sees it. `direct`:
   the Real calls' direct path (direct.c), which serves what it can without pythonfmu. */
#define VALUES(Name, field, T, constness, direct)                                            \
    EXPORT fmi2Status fmi2##Name(fmi2Component c, const fmi2ValueReference vr[], size_t n,   \
                                 constness T v[]) {                                          \
        Args args = {.vr = vr, .nvr = n, .values = v};                                       \
        FORWARD(Name, &args, n == 0 || direct ? fmi2OK : F.field(INNER, vr, n, v))           \
    }
VALUES(GetReal, getReal, fmi2Real, , direct_get(a, vr, n, v))
VALUES(GetInteger, getInteger, fmi2Integer, , 0)
VALUES(GetBoolean, getBoolean, fmi2Boolean, , 0)
VALUES(GetString, getString, fmi2String, , 0)
VALUES(SetReal, setReal, fmi2Real, const, direct_set(a, vr, n, v))
VALUES(SetInteger, setInteger, fmi2Integer, const, 0)
VALUES(SetBoolean, setBoolean, fmi2Boolean, const, 0)
VALUES(SetString, setString, fmi2String, const, 0)

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    return state_get(c, GetFMUstate, s);
}
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    return state_set(c, SetFMUstate, s);
}
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    return state_free(c, FreeFMUstate, s);
}
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    return state_size(c, SerializedFMUstateSize, s, size);
}
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[],
                                        size_t size) {
    return state_serialize(c, SerializeFMUstate, s, b, size);
}
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size,
                                          fmi2FMUstate *s) {
    return state_deserialize(c, DeSerializeFMUstate, b, size, s);
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Args args = {.time = t, .step = h};
    GATE(DoStep, &args)
    int status = direct_step(a, t, h); /* direct.c; -1: pythonfmu's path */
    if (status < 0) status = F.doStep(INNER, t, h, noSetPrior);
    return finish(a, DoStep, status);
}

/* The status functions, answered here (sec. 4.2.3): fmi2DoStepStatus (fmi2GetStatus) and
   fmi2PendingStatus (fmi2GetStringStatus) exist only while an asynchronous step is pending,
   which these FMUs never have: fmi2Discard, "not able to return the required status
   information" (sec. 2.1.3); fmi2LastSuccessfulTime (fmi2GetRealStatus) is the end of the
   last step that completed; fmi2Terminated (fmi2GetBooleanStatus) is fmi2True once a step
   was discarded (stepFailed: the slave can only terminate) or the slave terminated. Any
   other kind is not defined for the function: an illegal argument. */
static int status_of(void *c, int fn, fmi2StatusKind kind, fmi2StatusKind defined, void *value,
                     fmi2Status (*answer)(Adapter *, void *)) {
    Args args = {.out = {value}, .nout = 1};
    GATE(fn, &args)
    if ((int)kind != (int)defined || answer == NULL)
        return refuse(a, fn, "status kind %d is not one this function answers%s", (int)kind,
                      answer == NULL ? " (FMI 2.0 defines none for it)" : "");
    return finish(a, fn, answer(a, value));
}
static fmi2Status no_pending_step(Adapter *a, void *value) {
    host_log(&a->host, a->name, fmi2Discard, "no asynchronous step is pending (these FMUs "
             "finish every step before fmi2DoStep returns): no status to report");
    (void)value;
    return fmi2Discard;
}
static fmi2Status no_pending_text(Adapter *a, void *value) {
    *(fmi2String *)value = "";
    return no_pending_step(a, value);
}
static fmi2Status last_successful_time(Adapter *a, void *value) {
    *(fmi2Real *)value = a->time;
    return fmi2OK;
}
static fmi2Status terminated(Adapter *a, void *value) {
    *(fmi2Boolean *)value = a->machine == M_STEP_FAILED || a->machine == M_TERMINATED;
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetStatus(fmi2Component c, fmi2StatusKind s, fmi2Status *v) {
    return status_of(c, GetStatus, s, fmi2DoStepStatus, v, no_pending_step);
}
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, fmi2StatusKind s, fmi2Real *v) {
    return status_of(c, GetRealStatus, s, fmi2LastSuccessfulTime, v, last_successful_time);
}
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, fmi2StatusKind s, fmi2Integer *v) {
    return status_of(c, GetIntegerStatus, s, fmi2DoStepStatus, v, NULL);
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, fmi2StatusKind s, fmi2Boolean *v) {
    return status_of(c, GetBooleanStatus, s, fmi2Terminated, v, terminated);
}
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, fmi2StatusKind s, fmi2String *v) {
    return status_of(c, GetStringStatus, s, fmi2PendingStatus, v, no_pending_text);
}

/* The functions these FMUs do not provide: fmi2Error with the reason of their row. */
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                               size_t nu, const fmi2ValueReference z[],
                                               size_t nz, const fmi2Real dv[], fmi2Real df[]) {
    NOT_PROVIDED(GetDirectionalDerivative)
}
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                              size_t n, const fmi2Integer order[],
                                              const fmi2Real v[]) {
    NOT_PROVIDED(SetRealInputDerivatives)
}
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                               size_t n, const fmi2Integer order[],
                                               fmi2Real v[]) {
    NOT_PROVIDED(GetRealOutputDerivatives)
}
EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { NOT_PROVIDED(CancelStep) }
EXPORT fmi2Status fmi2EnterEventMode(fmi2Component c) { NOT_PROVIDED(EnterEventMode) }
EXPORT fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    NOT_PROVIDED(NewDiscreteStates)
}
EXPORT fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    NOT_PROVIDED(EnterContinuousTimeMode)
}
EXPORT fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetPrior,
                                              fmi2Boolean *enterEventMode,
                                              fmi2Boolean *terminateSimulation) {
    NOT_PROVIDED(CompletedIntegratorStep)
}
EXPORT fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) { NOT_PROVIDED(SetTime) }
EXPORT fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    NOT_PROVIDED(SetContinuousStates)
}
EXPORT fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    NOT_PROVIDED(GetDerivatives)
}
EXPORT fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real indicators[], size_t ni) {
    NOT_PROVIDED(GetEventIndicators)
}
EXPORT fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    NOT_PROVIDED(GetContinuousStates)
}
EXPORT fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[],
                                                    size_t nx) {
    NOT_PROVIDED(GetNominalsOfContinuousStates)
}
