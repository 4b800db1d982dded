/* The call-sequence fuzzer: seeded random sequences of every FMI function of one version,
 * with valid and invalid arguments, against one FMU, each sequence in a child process.
 *
 *   fuzz FMI DIR MODEL TOKEN VARIABLES [options]
 *     --other DIR MODEL TOKEN   another FMU (its instances, states and bytes are foreign)
 *     --twin DIR                another unpacked copy of the same FMU (another binary)
 *     --seed S --sequences N --first K --length L --jobs J --timeout T
 *     --batch B                 B sequences per child (a failed batch runs again one by one)
 *     --exits E                 E of the sequences also in a fresh process that exits
 *     --trace                   print every call before it is made (to find a crash)
 *     --case NAME               one named regression case instead (CASES below)
 *
 * FMI is 2 or 3, DIR an unpacked FMU, MODEL its model identifier, TOKEN its GUID (FMI 2.0) or
 * instantiationToken (FMI 3.0), VARIABLES a file of its variables as its modelDescription.xml
 * declares them (one a line: vr, type R/I/B/S, kind p/t/i/o/x for a fixed or tunable
 * parameter, an input, an output or the independent variable, min, max, start, the allowed
 * values of a String; '-' for none; written by harness/fmus/fuzzer/__init__.py).
 *
 * The parent loads the FMUs once (a non-Python host: each starts its own Python), makes and
 * frees one instance of each, and forks a child per batch of B sequences, up to J at a time;
 * a batch that fails runs again one sequence per child, so that each failure is named by its
 * sequence. Sequence k draws from seed (S, k) alone: `--first k --sequences 1` replays it. A child makes up to
 * L calls: instantiations, every function of the version on live instances, on freed ones,
 * on another FMU's, another copy's, NULL and made-up handles, with value references of every
 * kind (valid, of another type, unknown), counts that do not match, NULL arrays, values that
 * break a parameter's declared range, NaN and inf (times, steps, inputs), buffers too small
 * and larger than a state, FMU states that are live, freed, another instance's, another
 * FMU's or made up, serialised bytes that are whole, changed, cut short or another FMU's,
 * and the calls after any of these. Arrays end at a page the FMU cannot touch, so a read or
 * a write past them is a crash.
 *
 * Two checks: (a) no sequence crashes, hangs (T seconds) or, in the E fresh processes that
 * leave through exit(), aborts at exit; (b) every return status is one the model below
 * expects, and every fmi2Error/fmi3Error comes with a logged message. The model is the
 * standard's state machine, written from its text, not from the adapter:
 *
 *   FMI 2.0.4 sec. 4.2.4 (Co-Simulation): the table of the calls allowed in instantiated,
 *   initializationMode, stepComplete, stepFailed, terminated, error; its footnotes for what
 *   fmi2Set* may set in each; the transitions of its figure (fmi2DoStep returning fmi2Discard
 *   leads to stepFailed); sec. 2.1.3: a function that returns fmi2Error leaves the instance
 *   in the error state (only a state got before the error restarts it), fmi2Fatal ends every
 *   instance of the FMU; sec. 4.2.3: fmi2LastSuccessfulTime, fmi2Terminated.
 *   FMI 3.0 sec. 2.3 and 4.2 (Co-Simulation): Instantiated, Initialization Mode, Step Mode,
 *   Terminated; what fmi3Set{VariableType} may set in each; fmi3Error leads to Terminated
 *   (sec. 2.3.1), fmi3Discard leaves the FMU as it was (sec. 2.2.4); fmi3EnterStepMode only
 *   in Event Mode; a DoStep past a declared stopTime is an error (sec. 2.3.2).
 *
 * Where the standard leaves a choice to the FMU, the model holds it to what this FMU
 * declares: its modelDescription.xml (no event mode, clocks, structural parameters,
 * derivatives or asynchronous steps: those functions answer Error; min/max of parameters),
 * and its documented rules: a non-finite parameter or one outside min/max is refused
 * (Error); a non-finite input is accepted by the set and refuses the step that would use it
 * (Discard); a step may be discarded when the plant leaves its domain, and then every later
 * one is; a currentCommunicationPoint within 1e-9 (relative) of the FMU's time, and a step
 * end within it of a declared stopTime, are round-off; a handle the FMU never gave out, or
 * gave out and took back, is refused with Error and changes nothing; an FMU state belongs to
 * the instance that got it; fmi2DoStepStatus / fmi2PendingStatus answer fmi2Discard (no step
 * is ever pending); fmi2Terminated is true in stepFailed and terminated; serialised bytes
 * followed by more bytes are read to their own length. FMI 3.0 forbids fmi3Get{VariableType}
 * after fmi3Set{VariableType} in Step Mode (so that an FMU may compute in place); these FMUs
 * do not, and the model expects them to answer it.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/time.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "fmi3FunctionTypes.h"

/* ---------------------------------------------------------------------------------------
 * FMI 2.0's types and functions (fmi2TypesPlatform.h "default", fmi2FunctionTypes.h)
 */

typedef void *fmi2Component;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef void (*fmi2CallbackLogger)(void *, fmi2String, int, fmi2String, fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, int);
    void *componentEnvironment;
} fmi2CallbackFunctions;

typedef struct Fmi2 {
    const char *(*GetTypesPlatform)(void);
    const char *(*GetVersion)(void);
    fmi2Component (*Instantiate)(fmi2String, int, fmi2String, fmi2String,
                                 const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
    void (*FreeInstance)(fmi2Component);
    int (*SetDebugLogging)(fmi2Component, fmi2Boolean, size_t, const fmi2String[]);
    int (*SetupExperiment)(fmi2Component, fmi2Boolean, double, double, fmi2Boolean, double);
    int (*EnterInitializationMode)(fmi2Component);
    int (*ExitInitializationMode)(fmi2Component);
    int (*Terminate)(fmi2Component);
    int (*Reset)(fmi2Component);
    int (*Get[4])(fmi2Component, const fmi2ValueReference[], size_t, void *);
    int (*Set[4])(fmi2Component, const fmi2ValueReference[], size_t, const void *);
    int (*GetFMUstate)(fmi2Component, fmi2FMUstate *);
    int (*SetFMUstate)(fmi2Component, fmi2FMUstate);
    int (*FreeFMUstate)(fmi2Component, fmi2FMUstate *);
    int (*SerializedFMUstateSize)(fmi2Component, fmi2FMUstate, size_t *);
    int (*SerializeFMUstate)(fmi2Component, fmi2FMUstate, char[], size_t);
    int (*DeSerializeFMUstate)(fmi2Component, const char[], size_t, fmi2FMUstate *);
    int (*DoStep)(fmi2Component, double, double, fmi2Boolean);
    int (*Status[5])(fmi2Component, int, void *);
    /* Not provided by these FMUs: called with made-up arguments they must not read. */
    int (*Other[12])(void *, void *, void *, void *, void *, void *, void *);
} Fmi2;

static const char *FMI2_GET[4] = {"fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean",
                                  "fmi2GetString"};
static const char *FMI2_SET[4] = {"fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean",
                                  "fmi2SetString"};
static const char *FMI2_STATUS[5] = {"fmi2GetStatus", "fmi2GetRealStatus",
                                     "fmi2GetIntegerStatus", "fmi2GetBooleanStatus",
                                     "fmi2GetStringStatus"};
static const char *FMI2_OTHER[12] = {
    "fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives", "fmi2CancelStep", "fmi2EnterEventMode",
    "fmi2NewDiscreteStates", "fmi2EnterContinuousTimeMode", "fmi2CompletedIntegratorStep",
    "fmi2SetContinuousStates", "fmi2GetDerivatives", "fmi2GetEventIndicators",
    "fmi2GetContinuousStates"};

/* ---------------------------------------------------------------------------------------
 * FMI 3.0's functions (fmi3FunctionTypes.h)
 */

enum { T32, T64, TI8, TU8, TI16, TU16, TI32, TU32, TI64, TU64, TBOOL, TSTR, TBIN, N_TYPES3 };
static const char *TYPES3[N_TYPES3] = {"Float32", "Float64", "Int8", "UInt8", "Int16",
                                       "UInt16", "Int32", "UInt32", "Int64", "UInt64",
                                       "Boolean", "String", "Binary"};
static const size_t SIZES3[N_TYPES3] = {4, 8, 1, 1, 2, 2, 4, 4, 8, 8, 1, sizeof(char *),
                                        sizeof(void *)};

typedef struct Fmi3 {
    fmi3GetVersionTYPE *GetVersion;
    fmi3InstantiateCoSimulationTYPE *InstantiateCoSimulation;
    fmi3InstantiateModelExchangeTYPE *InstantiateModelExchange;
    fmi3InstantiateScheduledExecutionTYPE *InstantiateScheduledExecution;
    fmi3FreeInstanceTYPE *FreeInstance;
    fmi3SetDebugLoggingTYPE *SetDebugLogging;
    fmi3EnterInitializationModeTYPE *EnterInitializationMode;
    fmi3ExitInitializationModeTYPE *ExitInitializationMode;
    fmi3TerminateTYPE *Terminate;
    fmi3ResetTYPE *Reset;
    int (*Get[N_TYPES3])(fmi3Instance, const fmi3ValueReference[], size_t, void *, size_t);
    int (*Set[N_TYPES3])(fmi3Instance, const fmi3ValueReference[], size_t, const void *,
                         size_t);
    fmi3GetFMUStateTYPE *GetFMUState;
    fmi3SetFMUStateTYPE *SetFMUState;
    fmi3FreeFMUStateTYPE *FreeFMUState;
    fmi3SerializedFMUStateSizeTYPE *SerializedFMUStateSize;
    fmi3SerializeFMUStateTYPE *SerializeFMUState;
    fmi3DeserializeFMUStateTYPE *DeserializeFMUState;
    fmi3DoStepTYPE *DoStep;
    fmi3EnterStepModeTYPE *EnterStepMode;
    int (*Other[32])(void *, void *, void *, void *, void *, void *, void *);
} Fmi3;

/* The FMI 3.0 functions these FMUs do not provide (the model: Error in every state). */
static const char *FMI3_OTHER[32] = {
    "fmi3EnterEventMode", "fmi3GetClock", "fmi3SetClock", "fmi3GetNumberOfVariableDependencies",
    "fmi3GetVariableDependencies", "fmi3GetDirectionalDerivative", "fmi3GetAdjointDerivative",
    "fmi3EnterConfigurationMode", "fmi3ExitConfigurationMode", "fmi3GetIntervalDecimal",
    "fmi3GetIntervalFraction", "fmi3GetShiftDecimal", "fmi3GetShiftFraction",
    "fmi3SetIntervalDecimal", "fmi3SetIntervalFraction", "fmi3SetShiftDecimal",
    "fmi3SetShiftFraction", "fmi3EvaluateDiscreteStates", "fmi3UpdateDiscreteStates",
    "fmi3EnterContinuousTimeMode", "fmi3CompletedIntegratorStep", "fmi3SetTime",
    "fmi3SetContinuousStates", "fmi3GetContinuousStateDerivatives", "fmi3GetEventIndicators",
    "fmi3GetContinuousStates", "fmi3GetNominalsOfContinuousStates",
    "fmi3GetNumberOfEventIndicators", "fmi3GetNumberOfContinuousStates",
    "fmi3GetOutputDerivatives", "fmi3ActivateModelPartition", "fmi3EnterStepMode"};

/* ---------------------------------------------------------------------------------------
 * The FMUs: this one, another, another copy of this one
 */

enum { OWN, OTHER, TWIN, N_FMUS };
static struct Fmu {
    int loaded;
    char dir[4096], model[256], token[256];
    void *lib;
    Fmi2 f2;
    Fmi3 f3;
} fmus[N_FMUS];
static int FMI = 2;

static void *need(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (f == NULL) {
        printf("missing %s: the FMU does not export it\n", name);
        fflush(stdout);
        _exit(3);
    }
    return f;
}

static void load(struct Fmu *u) {
    char path[4600];
    snprintf(path, sizeof path, "%s/binaries/%s/%s.so", u->dir,
             FMI == 3 ? "x86_64-linux" : "linux64", u->model);
    u->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (u->lib == NULL) {
        printf("cannot load %s: %s\n", path, dlerror());
        fflush(stdout);
        _exit(3);
    }
    void *L = u->lib;
#define N2(field, name) *(void **)&u->f2.field = need(L, name)
#define N3(field) *(void **)&u->f3.field = need(L, "fmi3" #field)
    if (FMI == 2) {
        N2(GetTypesPlatform, "fmi2GetTypesPlatform");
        N2(GetVersion, "fmi2GetVersion");
        N2(Instantiate, "fmi2Instantiate");
        N2(FreeInstance, "fmi2FreeInstance");
        N2(SetDebugLogging, "fmi2SetDebugLogging");
        N2(SetupExperiment, "fmi2SetupExperiment");
        N2(EnterInitializationMode, "fmi2EnterInitializationMode");
        N2(ExitInitializationMode, "fmi2ExitInitializationMode");
        N2(Terminate, "fmi2Terminate");
        N2(Reset, "fmi2Reset");
        for (int i = 0; i < 4; ++i) N2(Get[i], FMI2_GET[i]), N2(Set[i], FMI2_SET[i]);
        N2(GetFMUstate, "fmi2GetFMUstate");
        N2(SetFMUstate, "fmi2SetFMUstate");
        N2(FreeFMUstate, "fmi2FreeFMUstate");
        N2(SerializedFMUstateSize, "fmi2SerializedFMUstateSize");
        N2(SerializeFMUstate, "fmi2SerializeFMUstate");
        N2(DeSerializeFMUstate, "fmi2DeSerializeFMUstate");
        N2(DoStep, "fmi2DoStep");
        for (int i = 0; i < 5; ++i) N2(Status[i], FMI2_STATUS[i]);
        for (int i = 0; i < 12; ++i) N2(Other[i], FMI2_OTHER[i]);
        need(L, "fmi2SetTime"), need(L, "fmi2GetNominalsOfContinuousStates");
    } else {
        N3(GetVersion);
        N3(InstantiateCoSimulation);
        N3(InstantiateModelExchange);
        N3(InstantiateScheduledExecution);
        N3(FreeInstance);
        N3(SetDebugLogging);
        N3(EnterInitializationMode);
        N3(ExitInitializationMode);
        N3(Terminate);
        N3(Reset);
        for (int i = 0; i < N_TYPES3; ++i) {
            char name[64];
            snprintf(name, sizeof name, "fmi3Get%s", TYPES3[i]);
            *(void **)&u->f3.Get[i] = need(L, name);
            snprintf(name, sizeof name, "fmi3Set%s", TYPES3[i]);
            *(void **)&u->f3.Set[i] = need(L, name);
        }
        N3(GetFMUState);
        N3(SetFMUState);
        N3(FreeFMUState);
        N3(SerializedFMUStateSize);
        N3(SerializeFMUState);
        N3(DeserializeFMUState);
        N3(DoStep);
        N3(EnterStepMode);
        for (int i = 0; i < 32; ++i) *(void **)&u->f3.Other[i] = need(L, FMI3_OTHER[i]);
    }
    u->loaded = 1;
}

/* ---------------------------------------------------------------------------------------
 * The variables, as the modelDescription.xml declares them
 */

#define MAX_VARS 512
typedef struct Var {
    unsigned vr;
    char type; /* R I B S */
    char kind; /* p t i o x */
    int has_min, has_max;
    double min, max;
    char start[128];
    char allowed[16][64];
    int nallowed;
} Var;
static Var vars[MAX_VARS];
static int nvars;
static unsigned max_vr;

static void read_vars(const char *path) {
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        printf("cannot read %s\n", path);
        _exit(3);
    }
    char line[4096];
    while (fgets(line, sizeof line, f) && nvars < MAX_VARS) {
        Var *v = &vars[nvars];
        char type[8], kind[8], lo[64], hi[64], allowed[2048];
        if (sscanf(line, "%u %7s %7s %63s %63s %127s %2047s", &v->vr, type, kind, lo, hi,
                   v->start, allowed) != 7)
            continue;
        v->type = type[0], v->kind = kind[0];
        if ((v->has_min = strcmp(lo, "-") != 0)) v->min = strtod(lo, NULL);
        if ((v->has_max = strcmp(hi, "-") != 0)) v->max = strtod(hi, NULL);
        if (strcmp(allowed, "-") != 0) {
            for (char *tok = strtok(allowed, ","); tok && v->nallowed < 16;
                 tok = strtok(NULL, ","))
                snprintf(v->allowed[v->nallowed++], sizeof v->allowed[0], "%s", tok);
        }
        if (v->vr > max_vr) max_vr = v->vr;
        nvars++;
    }
    fclose(f);
}

static const Var *var_of(unsigned vr) {
    for (int i = 0; i < nvars; ++i)
        if (vars[i].vr == vr) return &vars[i];
    return NULL;
}

/* The type letter of a value call's type index (FMI 2.0: Real Integer Boolean String;
   FMI 3.0: its types; 0 where these FMUs have no such variables). */
static char type_letter(int t) {
    if (FMI == 2) return "RIBS"[t];
    return t == T64 ? 'R' : t == TI32 ? 'I' : t == TBOOL ? 'B' : t == TSTR ? 'S' : 0;
}

/* ---------------------------------------------------------------------------------------
 * Randomness and memory the FMU cannot read or write past
 */

static uint64_t rng;
static uint64_t next64(void) { /* splitmix64 */
    uint64_t z = (rng += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}
static int below(int n) { return n <= 1 ? 0 : (int)(next64() % (uint64_t)n); }
static int chance(int percent) { return below(100) < percent; }

/* n bytes that end where an inaccessible page starts (freed by release_all). */
#define MAX_GUARDED 64
static struct { void *base; size_t size; } guarded[MAX_GUARDED];
static int nguarded;
static long page;

static void *fenced(size_t n) {
    size_t body = (n + (size_t)page - 1) / (size_t)page * (size_t)page;
    if (body == 0) body = (size_t)page;
    char *base = mmap(NULL, body + (size_t)page, PROT_READ | PROT_WRITE,
                      MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (base == MAP_FAILED) {
        printf("out of memory\n");
        _exit(3);
    }
    mprotect(base + body, (size_t)page, PROT_NONE);
    if (nguarded < MAX_GUARDED) guarded[nguarded].base = base, guarded[nguarded++].size = body;
    char *p = base + body - n;
    memset(p, 0xA5, n);
    return p;
}
static void release_all(void) {
    for (int i = 0; i < nguarded; ++i) munmap(guarded[i].base, guarded[i].size + (size_t)page);
    nguarded = 0;
}

/* ---------------------------------------------------------------------------------------
 * The model: the standard's state machine (see the top of this file)
 */

enum { ST_INSTANTIATED, ST_INIT, ST_STEP, ST_FAILED, ST_TERMINATED, ST_ERROR, ST_FATAL };
static const char *ST_NAMES[] = {"instantiated", "initialization", "step", "stepFailed",
                                 "terminated", "error", "fatal"};
#define IN(s) (1u << (s))
/* Where an Error leads: FMI 2.0 sec. 2.1.3, the error state; FMI 3.0 sec. 2.3.1, Terminated. */
static int error_state(void) { return FMI == 2 ? ST_ERROR : ST_TERMINATED; }

/* FMI 2.0.4 sec. 4.2.4, the table: */
#define F2_ANY (IN(ST_INSTANTIATED) | IN(ST_INIT) | IN(ST_STEP) | IN(ST_FAILED)               \
                | IN(ST_TERMINATED) | IN(ST_ERROR))
#define F2_GET (IN(ST_INIT) | IN(ST_STEP) | IN(ST_FAILED) | IN(ST_TERMINATED) | IN(ST_ERROR))
#define F2_SET (IN(ST_INSTANTIATED) | IN(ST_INIT) | IN(ST_STEP))
#define F2_STATUS (IN(ST_STEP) | IN(ST_FAILED) | IN(ST_TERMINATED))
/* FMI 3.0 sec. 2.3 and 4.2: the super state FMU State Setable, and what sets/gets may do. */
#define F3_ANY (IN(ST_INSTANTIATED) | IN(ST_INIT) | IN(ST_STEP) | IN(ST_TERMINATED))
#define F3_GET F3_ANY
#define F3_SET (IN(ST_INSTANTIATED) | IN(ST_INIT) | IN(ST_STEP))

/* May fmi?Set* write a variable of kind `k` in state `st`? FMI 2.0.4 sec. 4.2.4 footnotes
   1-3; FMI 3.0 sec. 2.3.2 (Instantiated: initial exact or approx), 2.3.4 (Initialization
   Mode: initial exact, and inputs), 4.2.1 (Step Mode: inputs, tunable parameters). The
   inputs in Instantiated as well: they must have a start value (FMI 2.0.4 sec. 2.2.7), and
   the importers set it there (fmpy, written by the author of the standard's reference FMUs,
   counts inputs as settable in Instantiated). */
static int settable(int st, char k) {
    if (st == ST_INSTANTIATED) return k == 'p' || k == 't' || k == 'i';
    if (st == ST_INIT) return k == 'p' || k == 't' || k == 'i';
    if (st == ST_STEP) return k == 'i' || k == 't';
    return 0;
}

typedef struct Snap {
    int st;
    double time, start, stop;
    int stop_defined, diverged;
    unsigned char bad[MAX_VARS]; /* per input: 1 set to a non-finite value, 2 to a huge one */
} Snap;

static int any_bad(const Snap *s) {
    for (int i = 0; i < nvars; ++i)
        if (s->bad[i] == 1) return 1;
    return 0;
}

/* An input so large that what the FMU computes from it may overflow. */
static int any_huge(const Snap *s) {
    for (int i = 0; i < nvars; ++i)
        if (s->bad[i] == 2) return 1;
    return 0;
}

#define MAX_INST 6
#define MAX_SAVED 24
#define MAX_BLOBS 12
typedef struct Inst {
    void *h;
    int fmu;   /* OWN, OTHER, TWIN */
    int alive; /* not freed */
    Snap m;
} Inst;
typedef struct Saved {
    void *h;
    int inst, fmu;
    int alive;
    Snap snap;
} Saved;
typedef struct Blob {
    char *bytes;
    size_t size;
    int fmu;
    Snap snap;
} Blob;

static Inst inst[MAX_INST];
static int ninst;
static Saved saved[MAX_SAVED];
static int nsaved;
static Blob blobs[MAX_BLOBS];
static int nblobs;
static int sequence_no, call_no, tracing;
static long errors_logged;

#define TRACE_LINES 400
static char trace_buf[TRACE_LINES][256];
static int ntrace;

static void note(const char *format, ...) {
    char line[256];
    va_list args;
    va_start(args, format);
    vsnprintf(line, sizeof line, format, args);
    va_end(args);
    if (tracing) {
        fprintf(stderr, "  %s\n", line);
        fflush(stderr);
    }
    if (ntrace < TRACE_LINES) snprintf(trace_buf[ntrace++], sizeof trace_buf[0], "%s", line);
}

static void mismatch(const char *format, ...) {
    char why[1024];
    va_list args;
    va_start(args, format);
    vsnprintf(why, sizeof why, format, args);
    va_end(args);
    fprintf(stderr, "sequence %d, call %d: %s\n  the calls so far:\n", sequence_no, call_no, why);
    for (int i = 0; i < ntrace; ++i) fprintf(stderr, "    %s\n", trace_buf[i]);
    fflush(stderr);
    _exit(1);
}

static int print_log;

static void logger2(void *env, fmi2String name, int status, fmi2String category,
                    fmi2String message, ...) {
    (void)env, (void)name, (void)category;
    if (status >= 3) errors_logged++;
    if (print_log) fprintf(stderr, "log %d: %s\n", status, message ? message : "(null)");
}
static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                    fmi3String message) {
    (void)env, (void)category;
    if (status >= fmi3Error) errors_logged++;
    if (print_log) fprintf(stderr, "log %d: %s\n", (int)status, message ? message : "(null)");
}
static const fmi2CallbackFunctions CALLBACKS = {(fmi2CallbackLogger)logger2, calloc, free,
                                                NULL, NULL};

/* A status and the set the model allows. */
#define W(s) (1u << (s))
static const char *STATUS_NAMES[] = {"OK", "Warning", "Discard", "Error", "Fatal", "Pending"};
static const char *status_name(int s) { return s >= 0 && s <= 5 ? STATUS_NAMES[s] : "?"; }

typedef struct Want {
    unsigned allowed; /* W(...) */
    int target;       /* the live instance the call acts on, or -1 */
    const char *why;  /* why the model expects what it does */
} Want;

static void expect(const Want *w, int status, long logged_before, const char *what) {
    note("%s -> %s", what, status_name(status));
    if (status < 0 || status > 4 || !(w->allowed & W(status))) {
        char allowed[64] = "";
        for (int s = 0; s <= 4; ++s)
            if (w->allowed & W(s))
                snprintf(allowed + strlen(allowed), sizeof allowed - strlen(allowed), "%s%s",
                         allowed[0] ? " or " : "", STATUS_NAMES[s]);
        mismatch("%s returned %s; the model expects %s (%s)", what, status_name(status),
                 allowed, w->why);
    }
    if (status == 3 && errors_logged == logged_before)
        mismatch("%s returned Error without a logged message", what);
}

/* The state change every answer brings: Error to the error state, Fatal the end of every
   instance of the FMU (sec. 2.1.3 / 2.2.4). */
static void after(const Want *w, int status) {
    if (w->target < 0) return;
    Inst *x = &inst[w->target];
    if (status == 4) {
        for (int i = 0; i < ninst; ++i)
            if (inst[i].fmu == x->fmu && inst[i].alive) inst[i].m.st = ST_FATAL;
    } else if (status == 3 && x->m.st != ST_FATAL) {
        x->m.st = error_state();
    }
}

/* ---------------------------------------------------------------------------------------
 * Handles: a live instance, or one of the ways a host gets it wrong
 */

static char junk[64];
static long visits[ST_FATAL + 1]; /* calls on a live instance, by its state (--trace) */
/* Drawn per call: 1 (most calls) makes the call's arguments valid for the instance's state,
   so that sequences reach every state; 0 lets every argument go wrong. */
static int valid_call;

/* A handle to call on, and the live instance of this FMU it names (or -1). */
static void *pick_instance(int *target, const char **kind) {
    int live[MAX_INST], n = 0, dead[MAX_INST], nd = 0, foreign[MAX_INST], nf = 0;
    for (int i = 0; i < ninst; ++i) {
        if (inst[i].fmu == OWN && inst[i].alive) live[n++] = i;
        else if (inst[i].fmu == OWN) dead[nd++] = i;
        else if (inst[i].alive) foreign[nf++] = i;
    }
    *target = -1;
    int r = valid_call ? below(90) : below(100);
    if (n > 0 && r < 80) {
        static char text[64];
        *target = live[below(n)];
        snprintf(text, sizeof text, "#%d in %s", *target, ST_NAMES[inst[*target].m.st]);
        *kind = text;
        visits[inst[*target].m.st]++;
        return inst[*target].h;
    }
    if (nd > 0 && r < 85) {
        *kind = "freed";
        return inst[dead[below(nd)]].h;
    }
    if (nf > 0 && r < 90) {
        *kind = "foreign";
        return inst[foreign[below(nf)]].h;
    }
    switch (below(6)) {
    case 0: *kind = "NULL"; return NULL;
    case 1: *kind = "0x2001"; return (void *)(uintptr_t)0x2001;
    case 2: *kind = "junk"; return junk;
    case 3: *kind = "random"; return (void *)(uintptr_t)next64();
    case 4:
        if (nsaved > 0) {
            *kind = "a state";
            return saved[below(nsaved)].h;
        }
        /* fall through */
    default:
        if (n > 0) { /* a live handle with another generation */
            *kind = "forged";
            return (void *)((uintptr_t)inst[live[below(n)]].h ^ ((uintptr_t)1 << 50));
        }
        *kind = "NULL";
        return NULL;
    }
}

/* The expectation for a call of a function allowed in `states` (provided: 0 if these FMUs
   never provide it) on `target`; 1 when the function's own checks decide. */
static int gate(Want *w, int target, unsigned states, int provided) {
    w->target = target;
    w->allowed = W(3);
    if (target < 0) {
        w->why = "not a live instance of this FMU";
        return 0;
    }
    int st = inst[target].m.st;
    if (st == ST_FATAL) {
        w->why = "the FMU answered Fatal before";
        return 0;
    }
    if (!provided) {
        w->why = "a function this FMU does not provide";
        return 0;
    }
    if (!(states & IN(st))) {
        w->why = "not allowed in this state";
        return 0;
    }
    return 1;
}

static const char *fmi_name(const char *fmi2, const char *fmi3) { return FMI == 2 ? fmi2 : fmi3; }

/* ---------------------------------------------------------------------------------------
 * The calls
 */

static void *instantiate_on(int fmu, int valid_variant, int *made) {
    struct Fmu *u = &fmus[fmu];
    char uri[4200], path[4200];
    snprintf(uri, sizeof uri, "file://%s/resources", u->dir);
    snprintf(path, sizeof path, "%s/resources", u->dir);
    const char *name = "fuzz", *token = u->token, *where = FMI == 2 ? uri : path;
    int variant = valid_variant ? -1 : below(9);
    if (variant == 0) name = NULL;
    if (variant == 1) name = "";
    if (variant == 2) token = "{00000000-0000-0000-0000-000000000000}";
    if (variant == 3) token = NULL;
    if (variant == 4) where = FMI == 2 ? "file:///no/such/folder" : "/no/such/folder";
    if (variant == 5) where = FMI == 2 ? "http://example.com/resources" : "";
    if (variant == 6) where = NULL;
    void *h;
    if (FMI == 2) {
        fmi2CallbackFunctions cb = CALLBACKS, *callbacks = &cb;
        int type = 1; /* fmi2CoSimulation */
        if (variant == 7) cb.allocateMemory = NULL;
        if (variant == 8) type = 0; /* fmi2ModelExchange */
        h = u->f2.Instantiate(name, type, token, where, callbacks, 0, chance(50));
    } else {
        int event = variant == 7, required = variant == 8;
        fmi3ValueReference vr = 0;
        h = u->f3.InstantiateCoSimulation(name, token, where, 0, chance(50), event, chance(30),
                                          required ? &vr : NULL, required ? 1 : 0, NULL,
                                          logger3, NULL);
    }
    *made = variant;
    return h;
}

static void act_instantiate(void) {
    if (ninst >= MAX_INST) return;
    int fmu = chance(80) || !fmus[OTHER].loaded ? OWN : OTHER;
    if (fmu == OWN && fmus[TWIN].loaded && chance(15)) fmu = TWIN;
    int valid = fmu != OWN || valid_call || chance(40), variant;
    long before = errors_logged;
    void *h = instantiate_on(fmu, valid, &variant);
    note("%s(%s%s variant %d) -> %p", fmi_name("fmi2Instantiate", "fmi3InstantiateCoSimulation"),
         fmu == OWN ? "this FMU" : fmu == OTHER ? "the other FMU" : "the copy",
         valid ? "" : ", invalid", variant, h);
    if (valid && h == NULL) mismatch("a valid instantiation returned NULL");
    if (!valid && h != NULL) mismatch("an instantiation with invalid argument %d was accepted",
                                      variant);
    if (!valid && errors_logged == before)
        mismatch("a refused instantiation logged no message");
    if (h == NULL) return;
    for (int i = 0; i < ninst; ++i)
        if (inst[i].h == h) mismatch("a new instance has the handle of another (%p)", h);
    Inst *x = &inst[ninst++];
    memset(x, 0, sizeof *x);
    x->h = h, x->fmu = fmu, x->alive = 1, x->m.st = ST_INSTANTIATED;
}

static void act_instantiate_other_kinds(void) {
    if (FMI != 3) return;
    struct Fmu *u = &fmus[OWN];
    char path[4200];
    snprintf(path, sizeof path, "%s/resources", u->dir);
    void *h = chance(50) ? u->f3.InstantiateModelExchange("me", u->token, path, 0, 0, NULL, logger3)
                         : u->f3.InstantiateScheduledExecution("se", u->token, path, 0, 0, NULL,
                                                               logger3, NULL, NULL, NULL);
    note("fmi3Instantiate{ModelExchange,ScheduledExecution} -> %p", h);
    if (h != NULL) mismatch("a Co-Simulation-only FMU instantiated another interface type");
}

static void free_states_of(int target) {
    for (int i = 0; i < nsaved; ++i)
        if (saved[i].inst == target) saved[i].alive = 0;
}

static void act_free(void) {
    const char *kind;
    int target;
    void *h = pick_instance(&target, &kind);
    note("%s(%s %p)", fmi_name("fmi2FreeInstance", "fmi3FreeInstance"), kind, h);
    if (FMI == 2) fmus[OWN].f2.FreeInstance(h);
    else fmus[OWN].f3.FreeInstance(h);
    if (target >= 0) {
        inst[target].alive = 0;
        free_states_of(target);
    }
}

static void free_foreign(void) {
    for (int i = 0; i < ninst; ++i) {
        if (inst[i].fmu != OWN && inst[i].alive) {
            if (FMI == 2) fmus[inst[i].fmu].f2.FreeInstance(inst[i].h);
            else fmus[inst[i].fmu].f3.FreeInstance(inst[i].h);
            inst[i].alive = 0;
        }
    }
}

/* A call with no arguments but the instance, and the state it leads to on OK; `rule`
   (or NULL) says what the instance's model allows once the state allows the call. */
static void simple(const char *name, int (*f2)(fmi2Component), fmi3Status (*f3)(fmi3Instance),
                   unsigned states, int next, void (*rule)(Want *, const Snap *)) {
    const char *kind;
    int target;
    void *h = pick_instance(&target, &kind);
    Want w = {0, -1, ""};
    if (gate(&w, target, states, 1)) {
        w.allowed = W(0), w.why = "allowed here";
        if (rule != NULL) rule(&w, &inst[target].m);
    }
    long before = errors_logged;
    int s = FMI == 2 ? f2(h) : (int)f3(h);
    char what[128];
    snprintf(what, sizeof what, "%s(%s)", name, kind);
    expect(&w, s, before, what);
    after(&w, s);
    if (s == 0 && target >= 0) {
        Snap *m = &inst[target].m;
        if (next == ST_INSTANTIATED) { /* Reset: as if instantiated */
            memset(m, 0, sizeof *m);
        }
        m->st = next;
    }
}

static void act_enter_init(void) {
    if (FMI == 2) {
        simple("fmi2EnterInitializationMode", fmus[OWN].f2.EnterInitializationMode, NULL,
               IN(ST_INSTANTIATED), ST_INIT, NULL);
        return;
    }
    /* FMI 3.0: with the experiment's times */
    const char *kind;
    int target;
    void *h = pick_instance(&target, &kind);
    Want w = {0, -1, ""};
    double start = chance(80) ? 0.0 : chance(50) || valid_call ? 0.25 : chance(50) ? NAN
                                                                            : INFINITY;
    int stop_defined = chance(30), tol_defined = chance(20);
    double stop = start + (valid_call || chance(80) ? 0.01 : -1.0);
    double tol = valid_call || chance(80) ? 1e-6 : NAN;
    if (!valid_call && chance(5)) stop = NAN;
    if (gate(&w, target, IN(ST_INSTANTIATED), 1)) {
        if (!isfinite(start)) w.why = "a non-finite startTime";
        else if (tol_defined && !(isfinite(tol) && tol > 0)) w.why = "a tolerance not > 0";
        else if (stop_defined && !(isfinite(stop) && stop >= start)) w.why = "stopTime < start";
        else w.allowed = W(0), w.why = "allowed here";
    }
    long before = errors_logged;
    int s = fmus[OWN].f3.EnterInitializationMode(h, tol_defined, tol, start, stop_defined, stop);
    char what[160];
    snprintf(what, sizeof what, "fmi3EnterInitializationMode(%s, start %g, stop %s%g)", kind,
             start, stop_defined ? "" : "undefined ", stop);
    expect(&w, s, before, what);
    after(&w, s);
    if (s == 0) {
        Snap *m = &inst[target].m;
        m->st = ST_INIT, m->time = m->start = start;
        m->stop_defined = stop_defined, m->stop = stop;
    }
}

static void act_setup(void) {
    if (FMI != 2) return act_enter_init();
    const char *kind;
    int target;
    void *h = pick_instance(&target, &kind);
    Want w = {0, -1, ""};
    double start = chance(80) ? 0.0 : chance(50) || valid_call ? 0.25 : chance(50) ? NAN
                                                                            : -INFINITY;
    int stop_defined = chance(30), tol_defined = chance(20);
    double stop = start + (valid_call || chance(80) ? 0.01 : -1.0);
    double tol = valid_call || chance(80) ? 1e-6 : -1.0;
    if (gate(&w, target, IN(ST_INSTANTIATED), 1)) {
        if (!isfinite(start)) w.why = "a non-finite startTime";
        else if (tol_defined && !(isfinite(tol) && tol > 0)) w.why = "a tolerance not > 0";
        else if (stop_defined && !(isfinite(stop) && stop >= start)) w.why = "stopTime < start";
        else w.allowed = W(0), w.why = "allowed here";
    }
    long before = errors_logged;
    int s = fmus[OWN].f2.SetupExperiment(h, tol_defined, tol, start, stop_defined, stop);
    char what[160];
    snprintf(what, sizeof what, "fmi2SetupExperiment(%s, start %g, stop %s%g)", kind, start,
             stop_defined ? "" : "undefined ", stop);
    expect(&w, s, before, what);
    after(&w, s);
    if (s == 0) {
        Snap *m = &inst[target].m;
        m->time = m->start = start;
        m->stop_defined = stop_defined, m->stop = stop;
    }
}

/* Initialisation computes the first outputs from the inputs set: refused (Error, logged)
   for a non-finite input, and for a huge one whose outputs would not be finite. */
static void inputs_rule(Want *w, const Snap *m) {
    if (any_bad(m)) w->allowed = W(3), w->why = "a non-finite input";
    else if (any_huge(m)) w->allowed = W(0) | W(3), w->why = "a huge input";
}

static void act_exit_init(void) {
    simple(fmi_name("fmi2ExitInitializationMode", "fmi3ExitInitializationMode"),
           fmus[OWN].f2.ExitInitializationMode, fmus[OWN].f3.ExitInitializationMode,
           IN(ST_INIT), ST_STEP, inputs_rule);
}

static void act_terminate(void) {
    simple(fmi_name("fmi2Terminate", "fmi3Terminate"), fmus[OWN].f2.Terminate,
           fmus[OWN].f3.Terminate,
           FMI == 2 ? IN(ST_STEP) | IN(ST_FAILED) : IN(ST_STEP), ST_TERMINATED, NULL);
}

static void act_reset(void) {
    simple(fmi_name("fmi2Reset", "fmi3Reset"), fmus[OWN].f2.Reset, fmus[OWN].f3.Reset,
           FMI == 2 ? F2_ANY : F3_ANY, ST_INSTANTIATED, NULL);
}

static void act_debug_logging(void) {
    const char *kind;
    int target;
    void *h = pick_instance(&target, &kind);
    Want w = {0, -1, ""};
    const char *categories[2] = {"logStatusError", "logAll"};
    int variant = valid_call ? below(2) : below(4); /* none; two; NULL array; one NULL */
    size_t n = variant == 0 ? 0 : 2;
    const char *const *array = variant == 2 ? NULL : categories;
    if (variant == 3) categories[1] = NULL;
    int bad = variant == 2 || (n == 2 && categories[1] == NULL);
    if (gate(&w, target, FMI == 2 ? F2_ANY : F3_ANY, 1)) {
        if (bad) w.why = "a NULL category";
        else w.allowed = W(0), w.why = "allowed here";
    }
    long before = errors_logged;
    int s = FMI == 2 ? fmus[OWN].f2.SetDebugLogging(h, chance(50), n, array)
                     : fmus[OWN].f3.SetDebugLogging(h, chance(50), n, array);
    char what[128];
    snprintf(what, sizeof what, "%s(%s, %zu categories%s)",
             fmi_name("fmi2SetDebugLogging", "fmi3SetDebugLogging"), kind, n, bad ? ", NULL" : "");
    expect(&w, s, before, what);
    after(&w, s);
}

/* Value references for a value call of type index `t`: of the type, of another, unknown. */
static size_t pick_refs(unsigned *vr, size_t cap, int t, int for_set, int *any_bad_ref,
                        int st) {
    char want = type_letter(t);
    size_t n = (size_t)below(5);
    if (chance(10)) n = 0;
    if (n > cap) n = cap;
    *any_bad_ref = 0;
    for (size_t i = 0; i < n; ++i) {
        int r = valid_call ? 0 : below(100);
        const Var *v = NULL;
        if (r < 75 && want) { /* one of the type; for a set, one it may set here, mostly */
            for (int tries = 0; tries < 40; ++tries) {
                const Var *c = &vars[below(nvars)];
                if (c->type != want) continue;
                if (for_set && tries < 35 && !(st >= 0 ? settable(st, c->kind)
                                                       : c->kind == 'i' || c->kind == 'p'))
                    continue;
                v = c;
                break;
            }
        }
        if (v == NULL && valid_call) {
            n = i; /* no variable of the type: fewer references */
            break;
        }
        if (v == NULL && r < 90) v = &vars[below(nvars)];
        vr[i] = v != NULL ? v->vr : (chance(50) ? max_vr + 1 + (unsigned)below(5)
                                                : (unsigned)next64());
        if (v == NULL || v->type != want) *any_bad_ref = 1;
    }
    return n;
}

/* A value for a set of variable `v` (or of type letter `want` when v is unknown), whether
   the FMU's declared rules refuse it, and whether it is a non-finite (1) or huge (2) one. */
static void pick_value(const Var *v, int t, void *slot, int *refused, int *non_finite) {
    char want = type_letter(t);
    *refused = 0, *non_finite = 0;
    int param = v != NULL && (v->kind == 'p' || v->kind == 't');
    if (want == 'R' || (FMI == 3 && t == T32)) {
        double x;
        if (param) {
            int r = valid_call ? 0 : below(100);
            if (r < 70) x = strtod(v->start, NULL);
            else if (r < 85) x = NAN, *refused = 1;
            else if (v->has_min) x = v->min - 1.0 - fabs(v->min), *refused = 1;
            else if (v->has_max) x = v->max + 1.0 + fabs(v->max), *refused = 1;
            else x = strtod(v->start, NULL);
        } else {
            int r = valid_call ? below(88) : below(100);
            x = r < 75 ? (double)(below(2001) - 1000) / 100.0 : r < 85 ? NAN
                : r < 92 ? (chance(50) ? INFINITY : -INFINITY) : 1e300;
        }
        if (!isfinite(x)) *non_finite = 1;
        else if (fabs(x) > 1e100) *non_finite = 2;
        if (FMI == 3 && t == T32) *(float *)slot = (float)x;
        else *(double *)slot = x;
    } else if (want == 'I') {
        int x = 0;
        if (param) {
            int r = valid_call ? 0 : below(100);
            x = (int)strtol(v->start, NULL, 10);
            if (r >= 75 && v->has_min) x = (int)v->min - 1, *refused = 1;
        } else {
            x = below(200) - 100;
        }
        *(int *)slot = x;
    } else if (want == 'B') {
        if (FMI == 3) *(fmi3Boolean *)slot = (fmi3Boolean)chance(50);
        else *(int *)slot = chance(50);
    } else if (want == 'S') {
        static const char *const other = "not-a-choice";
        const char *x = v != NULL && v->start[0] && strcmp(v->start, "-") != 0 ? v->start : "";
        if (!valid_call && param && v->nallowed > 0 && chance(25)) x = other, *refused = 1;
        if (!valid_call && chance(5)) x = NULL, *refused = 2; /* a NULL string */
        *(const char **)slot = x;
    } else {
        memset(slot, 0, FMI == 3 ? SIZES3[t] : 8);
    }
}

static void act_get(void) {
    const char *kind;
    int target;
    void *h = pick_instance(&target, &kind);
    int t = FMI == 2 ? (valid_call ? (int[]){0, 0, 0, 1, 3}[below(5)] : below(4))
                     : (valid_call || chance(80) ? (int[]){T64, T64, TI32, TSTR}[below(4)]
                                                 : below(N_TYPES3));
    unsigned vr_space[8];
    int bad_ref;
    size_t n = pick_refs(vr_space, 8, t, 0, &bad_ref, -1);
    size_t elem = FMI == 2 ? (t == 0 ? 8 : t == 3 ? sizeof(char *) : 4) : SIZES3[t];
    size_t nvalues = n;
    int variant = valid_call ? 100 : below(100);
    if (FMI == 3 && variant < 10) nvalues = n + 1 + (size_t)below(3); /* too many */
    else if (FMI == 3 && variant < 15 && n > 0) nvalues = n - 1;      /* too few */
    else if (FMI == 3 && variant < 18) nvalues = (size_t)1 << 20;     /* far too many */
    size_t room = nvalues > n + 4 ? n : nvalues; /* what the buffer really holds */
    unsigned *vr = n > 0 && !(variant >= 18 && variant < 21) ? fenced(n * sizeof *vr) : NULL;
    if (vr != NULL) memcpy(vr, vr_space, n * sizeof *vr);
    void *values = !(variant >= 21 && variant < 24) ? fenced(room * elem + (room == 0)) : NULL;
    Want w = {0, -1, ""};
    if (gate(&w, target, FMI == 2 ? F2_GET : F3_GET, 1)) {
        if (n > 0 && (vr == NULL || values == NULL)) w.why = "a NULL array";
        else if (FMI == 3 && nvalues != n) w.why = "nValues != nValueReferences";
        else if (bad_ref) w.why = "a value reference that is not of this type";
        else w.allowed = W(0), w.why = "allowed here";
    }
    long before = errors_logged;
    int s;
    if (FMI == 2) {
        s = fmus[OWN].f2.Get[t](h, vr, n, values);
    } else if (t == TBIN) { /* valueSizes before the values */
        size_t *sizes = fenced((room + 1) * sizeof *sizes);
        s = ((fmi3GetBinaryTYPE *)(void *)fmus[OWN].f3.Get[t])(h, vr, n, sizes, values, nvalues);
    } else {
        s = fmus[OWN].f3.Get[t](h, vr, n, values, nvalues);
    }
    char what[160];
    snprintf(what, sizeof what, "%s%s(%s, %zu refs%s, %zu values%s)", FMI == 2 ? "" : "fmi3Get",
             FMI == 2 ? FMI2_GET[t] : TYPES3[t], kind, n, bad_ref ? " (bad)" : "", nvalues,
             values == NULL ? " NULL" : "");
    expect(&w, s, before, what);
    after(&w, s);
    if (s == 0 && t == (FMI == 2 ? 3 : TSTR))
        for (size_t i = 0; i < n; ++i)
            if (((const char **)values)[i] == NULL) mismatch("%s gave a NULL string", what);
    /* No silent NaN: an output answered with OK is a finite number, whatever the inputs. */
    if (s == 0 && t == (FMI == 2 ? 0 : T64) && values != NULL)
        for (size_t i = 0; i < n; ++i) {
            const Var *v = var_of(vr[i]);
            double x = ((double *)values)[i];
            if (v != NULL && v->kind == 'o' && !isfinite(x))
                mismatch("%s: output (value reference %u) is %g, not a finite number", what,
                         vr[i], x);
        }
    /* FMI 3.0's independent variable is the FMU's time. */
    if (s == 0 && FMI == 3 && t == T64 && target >= 0)
        for (size_t i = 0; i < n; ++i) {
            const Var *v = var_of(vr[i]);
            if (v != NULL && v->kind == 'x' && ((double *)values)[i] != inst[target].m.time)
                mismatch("time is %.17g; the model says %.17g", ((double *)values)[i],
                         inst[target].m.time);
        }
}

static void act_set(void) {
    const char *kind;
    int target;
    void *h = pick_instance(&target, &kind);
    int t = FMI == 2 ? (valid_call || chance(70) ? (int[]){0, 0, 0, 1, 3}[below(5)] : below(4))
                     : (valid_call || chance(80) ? (int[]){T64, T64, T64, TI32, TSTR}[below(5)]
                                                 : below(N_TYPES3));
    unsigned vr_space[8];
    int bad_ref;
    size_t n = pick_refs(vr_space, 8, t, 1, &bad_ref,
                         target >= 0 ? inst[target].m.st : -1);
    size_t elem = FMI == 2 ? (t == 0 ? 8 : t == 3 ? sizeof(char *) : 4) : SIZES3[t];
    size_t nvalues = n;
    int variant = valid_call ? 100 : below(100);
    if (FMI == 3 && variant < 8) nvalues = n + 1;
    else if (FMI == 3 && variant < 12 && n > 0) nvalues = n - 1;
    size_t room = nvalues;
    unsigned *vr = n > 0 && !(variant >= 12 && variant < 15) ? fenced(n * sizeof *vr) : NULL;
    if (vr != NULL) memcpy(vr, vr_space, n * sizeof *vr);
    void *values = !(variant >= 15 && variant < 18) ? fenced(room * elem + (room == 0)) : NULL;
    int refused = 0, null_string = 0, not_settable = 0;
    unsigned char bad_after[MAX_VARS];
    if (target >= 0) memcpy(bad_after, inst[target].m.bad, sizeof bad_after);
    for (size_t i = 0; i < room && values != NULL; ++i) {
        const Var *v = i < n ? var_of(vr_space[i]) : NULL;
        int r, nf;
        pick_value(v, t, (char *)values + i * elem, &r, &nf);
        if (i < n) {
            if (r == 2) null_string = 1;
            else if (r) refused = 1;
            if (v != NULL && v->kind == 'i') bad_after[v - vars] = (unsigned char)nf;
        }
    }
    int st = target >= 0 ? inst[target].m.st : -1;
    for (size_t i = 0; i < n; ++i) {
        const Var *v = var_of(vr_space[i]);
        if (v != NULL && st >= 0 && !settable(st, v->kind)) not_settable = 1;
    }
    Want w = {0, -1, ""};
    if (gate(&w, target, FMI == 2 ? F2_SET : F3_SET, 1)) {
        if (n > 0 && (vr == NULL || values == NULL)) w.why = "a NULL array";
        else if (FMI == 3 && nvalues != n) w.why = "nValues != nValueReferences";
        else if (bad_ref) w.why = "a value reference that is not of this type";
        else if (not_settable) w.why = "a variable that cannot be set in this state";
        else if (null_string) w.why = "a NULL string";
        else if (refused) w.why = "a value the parameter's declared rules refuse";
        else w.allowed = W(0), w.why = "allowed here";
    }
    long before = errors_logged;
    int s;
    if (FMI == 2) {
        s = fmus[OWN].f2.Set[t](h, vr, n, values);
    } else if (t == TBIN) { /* valueSizes before the values */
        size_t *sizes = fenced((room + 1) * sizeof *sizes);
        s = ((fmi3SetBinaryTYPE *)(void *)fmus[OWN].f3.Set[t])(h, vr, n, sizes, values, nvalues);
    } else {
        s = fmus[OWN].f3.Set[t](h, vr, n, values, nvalues);
    }
    char what[160];
    snprintf(what, sizeof what, "%s%s(%s, %zu refs%s, %zu values%s)", FMI == 2 ? "" : "fmi3Set",
             FMI == 2 ? FMI2_SET[t] : TYPES3[t], kind, n, bad_ref ? " (bad)" : "", nvalues,
             values == NULL ? " NULL" : refused ? " refused" : "");
    expect(&w, s, before, what);
    after(&w, s);
    if (s == 0 && target >= 0) memcpy(inst[target].m.bad, bad_after, sizeof bad_after);
}

static void act_do_step(void) {
    const char *kind;
    int target;
    void *h = pick_instance(&target, &kind);
    double now = target >= 0 ? inst[target].m.time : 0.0;
    double t = now, step = (double[]){1e-3, 1e-3, 2.5e-4, 1e-2, 0.05}[below(5)];
    int r = valid_call ? 100 : below(100);
    if (valid_call && target >= 0 && inst[target].m.stop_defined && now + step > inst[target].m.stop
        && inst[target].m.stop - now > 1e-6)
        step = inst[target].m.stop - now; /* up to the declared stopTime */
    if (r < 6) t = now + 1e-3 * (1 + below(3));
    else if (r < 9) t = NAN;
    else if (r < 11) t = INFINITY;
    else if (r < 14) t = now * (1.0 + 1e-13); /* round-off */
    else if (r < 16) step = 0.0;
    else if (r < 18) step = -step;
    else if (r < 20) step = NAN;
    else if (r < 22) step = INFINITY;
    Want w = {0, -1, ""};
    int discarded_rule = 0;
    if (gate(&w, target, IN(ST_STEP), 1)) {
        const Snap *m = &inst[target].m;
        double end = t + step;
        if (!isfinite(t)) w.why = "a non-finite currentCommunicationPoint";
        else if (!(isfinite(step) && step > 0)) w.why = "a step size not > 0";
        else if (fabs(t - m->time) > 1e-9 * fmax(1.0, fabs(m->time)))
            w.why = "a currentCommunicationPoint that is not the FMU's time";
        else if (!isfinite(end)) w.why = "a step end that is not finite";
        else if (m->stop_defined && end > m->stop + 1e-9 * fmax(1.0, fabs(m->stop)))
            w.why = "a step past the declared stopTime";
        else if (any_bad(m)) w.allowed = W(2), w.why = "a non-finite input", discarded_rule = 1;
        else if (m->diverged) w.allowed = W(2), w.why = "a step after the plant left its domain";
        else w.allowed = W(0) | W(2), w.why = "a step (the plant may leave its domain)";
    }
    long before = errors_logged;
    int s;
    double last = -1.0;
    fmi3Boolean flags[3];
    memset(flags, 7, sizeof flags);
    if (FMI == 2) {
        s = fmus[OWN].f2.DoStep(h, t, step, chance(50));
    } else {
        int nulls = chance(5);
        s = fmus[OWN].f3.DoStep(h, t, step, chance(50), nulls ? NULL : &flags[0], &flags[1],
                                &flags[2], &last);
        if (nulls && w.allowed != W(3)) w.allowed = W(3), w.why = "a NULL out-argument";
    }
    char what[160];
    snprintf(what, sizeof what, "%s(%s, t %.17g, h %g)", fmi_name("fmi2DoStep", "fmi3DoStep"),
             kind, t, step);
    expect(&w, s, before, what);
    after(&w, s);
    if (target < 0) return;
    Snap *m = &inst[target].m;
    if (s == 0) m->time = t + step;
    if (s == 2) {
        if (!discarded_rule) m->diverged = 1;
        if (FMI == 2) m->st = ST_FAILED; /* FMI 2.0.4 sec. 4.2.4: stepFailed */
    }
    if (FMI == 3 && (s == 0 || s == 2) && last != m->time)
        mismatch("%s: lastSuccessfulTime %.17g; the model says %.17g", what, last, m->time);
    unsigned char raw[3];
    memcpy(raw, flags, sizeof raw);
    if (FMI == 3 && s <= 2 && (raw[1] > 1 || raw[2] > 1))
        mismatch("%s: terminateSimulation or earlyReturn is not set to a boolean", what);
}

/* FMI 2.0's status functions (sec. 4.2.3). */
static void act_status(void) {
    if (FMI != 2) return;
    const char *kind;
    int target;
    void *h = pick_instance(&target, &kind);
    int fn = valid_call ? (int[]){1, 3, 0, 4}[below(4)] : below(5);
    static const int answered[5] = {0, 2, 0, 3, 1};
    int status_kind = valid_call ? answered[fn] : chance(85) ? below(4)
                                                             : (int)(next64() % 1000) - 500;
    /* The kind each function answers: fmi2DoStepStatus, fmi2LastSuccessfulTime,
       none, fmi2Terminated, fmi2PendingStatus. */
    static const int defined[5] = {0, 2, -1, 3, 1};
    union { int i; double d; const char *s; } value;
    void *out = valid_call || chance(95) ? fenced(sizeof value) : NULL;
    Want w = {0, -1, ""};
    if (gate(&w, target, F2_STATUS, 1)) {
        if (out == NULL) w.why = "a NULL value";
        else if (status_kind != defined[fn]) w.why = "a status kind this function does not answer";
        else if (status_kind == 0 || status_kind == 1)
            w.allowed = W(2), w.why = "no asynchronous step is ever pending";
        else w.allowed = W(0), w.why = "allowed here";
    }
    long before = errors_logged;
    int s = fmus[OWN].f2.Status[fn](h, status_kind, out);
    char what[128];
    snprintf(what, sizeof what, "%s(%s, kind %d)", FMI2_STATUS[fn], kind, status_kind);
    expect(&w, s, before, what);
    after(&w, s);
    if (s != 0 || target < 0) return;
    const Snap *m = &inst[target].m;
    if (fn == 1 && *(double *)out != m->time)
        mismatch("%s: fmi2LastSuccessfulTime %.17g; the model says %.17g", what, *(double *)out,
                 m->time);
    if (fn == 3 && *(int *)out != (m->st == ST_FAILED || m->st == ST_TERMINATED))
        mismatch("%s: fmi2Terminated %d in state %s", what, *(int *)out, ST_NAMES[m->st]);
}

static void act_not_provided(void) {
    const char *kind;
    int target;
    void *h = pick_instance(&target, &kind);
    int i = FMI == 2 ? below(12) : below(32);
    static double storage[64];
    void *p = chance(80) ? storage : NULL;
    Want w = {0, -1, ""};
    gate(&w, target, 0, 0);
    long before = errors_logged;
    int s = FMI == 2 ? fmus[OWN].f2.Other[i](h, p, 0, p, 0, p, p)
                     : fmus[OWN].f3.Other[i](h, p, 0, p, 0, p, p);
    char what[128];
    snprintf(what, sizeof what, "%s(%s)", FMI == 2 ? FMI2_OTHER[i] : FMI3_OTHER[i], kind);
    expect(&w, s, before, what);
    after(&w, s);
}

/* FMU states */

static void *pick_state(int target, int *index, const char **kind) {
    int r = valid_call ? 0 : below(100);
    *index = -1;
    int own[MAX_SAVED], n = 0, rest[MAX_SAVED], nr = 0;
    for (int i = 0; i < nsaved; ++i) {
        if (saved[i].alive && saved[i].inst == target && target >= 0) own[n++] = i;
        else rest[nr++] = i;
    }
    if (n > 0 && r < 75) {
        *index = own[below(n)];
        *kind = "live";
        return saved[*index].h;
    }
    if (nr > 0 && r < 88) {
        int k = rest[below(nr)];
        *kind = saved[k].fmu != OWN ? "another FMU's" : saved[k].alive ? "another instance's"
                                                                         : "freed";
        return saved[k].h;
    }
    switch (below(4)) {
    case 0: *kind = "NULL"; return NULL;
    case 1: *kind = "junk"; return junk;
    case 2: *kind = "random"; return (void *)(uintptr_t)next64();
    default:
        if (target >= 0) {
            *kind = "an instance";
            return inst[target].h;
        }
        *kind = "NULL";
        return NULL;
    }
}

static void act_get_state(void) {
    const char *kind;
    int target;
    void *h = pick_instance(&target, &kind);
    /* *FMUstate: NULL (a new state), or a state to overwrite */
    int index = -1;
    const char *skind = "NULL";
    void *state = NULL;
    if (chance(25)) state = pick_state(target, &index, &skind);
    void **where = valid_call || chance(97) ? fenced(sizeof(void *)) : NULL;
    if (where != NULL) *where = state;
    Want w = {0, -1, ""};
    if (gate(&w, target, FMI == 2 ? F2_ANY : F3_ANY, 1)) {
        if (where == NULL) w.why = "a NULL FMUstate pointer";
        else if (state != NULL && index < 0) w.why = "*FMUstate is not a live state of it";
        else w.allowed = W(0), w.why = "allowed here";
    }
    if (nsaved >= MAX_SAVED && state == NULL && w.allowed == W(0)) return;
    long before = errors_logged;
    int s = FMI == 2 ? fmus[OWN].f2.GetFMUstate(h, where) : fmus[OWN].f3.GetFMUState(h, where);
    char what[128];
    snprintf(what, sizeof what, "%s(%s, *state %s)", fmi_name("fmi2GetFMUstate",
             "fmi3GetFMUState"), kind, skind);
    expect(&w, s, before, what);
    after(&w, s);
    if (s != 0) return;
    if (index >= 0) {
        if (*where != state) mismatch("%s: an overwritten state changed its handle", what);
        saved[index].snap = inst[target].m;
        return;
    }
    for (int i = 0; i < nsaved; ++i)
        if (saved[i].alive && saved[i].h == *where) mismatch("%s: a new state has the handle of "
                                                             "a live one", what);
    Saved *x = &saved[nsaved++];
    x->h = *where, x->inst = target, x->fmu = OWN, x->alive = 1, x->snap = inst[target].m;
}

static void act_set_state(void) {
    const char *kind, *skind;
    int target, index;
    void *h = pick_instance(&target, &kind);
    void *state = pick_state(target, &index, &skind);
    Want w = {0, -1, ""};
    if (gate(&w, target, FMI == 2 ? F2_ANY : F3_ANY, 1)) {
        if (index < 0) w.why = "not a live state of this instance";
        else if (saved[index].snap.st == ST_ERROR)
            w.why = "a state got in the error state cannot restart (FMI 2.0.4 sec. 2.1.3)";
        else w.allowed = W(0), w.why = "allowed here";
    }
    long before = errors_logged;
    int s = FMI == 2 ? fmus[OWN].f2.SetFMUstate(h, state) : fmus[OWN].f3.SetFMUState(h, state);
    char what[128];
    snprintf(what, sizeof what, "%s(%s, %s state)", fmi_name("fmi2SetFMUstate",
             "fmi3SetFMUState"), kind, skind);
    expect(&w, s, before, what);
    after(&w, s);
    if (s == 0) inst[target].m = saved[index].snap;
}

static void act_free_state(void) {
    const char *kind, *skind = "NULL";
    int target, index = -1;
    void *h = pick_instance(&target, &kind);
    void *state = chance(90) ? pick_state(target, &index, &skind) : NULL;
    void **where = chance(95) ? fenced(sizeof(void *)) : NULL;
    if (where != NULL) *where = state;
    Want w = {0, -1, ""};
    if (gate(&w, target, FMI == 2 ? F2_ANY : F3_ANY, 1)) {
        if (where == NULL || state == NULL) w.allowed = W(0), w.why = "NULL: nothing to free";
        else if (index < 0) w.why = "not a live state of this instance";
        else w.allowed = W(0), w.why = "allowed here";
    }
    long before = errors_logged;
    int s = FMI == 2 ? fmus[OWN].f2.FreeFMUstate(h, where) : fmus[OWN].f3.FreeFMUState(h, where);
    char what[128];
    snprintf(what, sizeof what, "%s(%s, %s state)", fmi_name("fmi2FreeFMUstate",
             "fmi3FreeFMUState"), kind, where == NULL ? "NULL pointer, no" : skind);
    expect(&w, s, before, what);
    after(&w, s);
    if (s == 0 && index >= 0 && where != NULL) {
        saved[index].alive = 0;
        if (*where != NULL) mismatch("%s: the freed state was not set to NULL", what);
    }
}

/* SerializedFMUstateSize, then SerializeFMUstate into a buffer of the right size, one byte
   short, or larger; the bytes are kept for DeSerializeFMUstate. */
static void act_serialize(void) {
    const char *kind, *skind;
    int target, index;
    void *h = pick_instance(&target, &kind);
    void *state = pick_state(target, &index, &skind);
    size_t *size = valid_call || chance(95) ? fenced(sizeof(size_t)) : NULL;
    Want w = {0, -1, ""};
    if (gate(&w, target, FMI == 2 ? F2_ANY : F3_ANY, 1)) {
        if (size == NULL) w.why = "a NULL size";
        else if (index < 0) w.why = "not a live state of this instance";
        else w.allowed = W(0), w.why = "allowed here";
    }
    long before = errors_logged;
    int s = FMI == 2 ? fmus[OWN].f2.SerializedFMUstateSize(h, state, size)
                     : fmus[OWN].f3.SerializedFMUStateSize(h, state, size);
    char what[160];
    snprintf(what, sizeof what, "%s(%s, %s state)", fmi_name("fmi2SerializedFMUstateSize",
             "fmi3SerializedFMUStateSize"), kind, skind);
    expect(&w, s, before, what);
    after(&w, s);
    if (s != 0) return;
    size_t n = *size;
    if (n == 0 || n > (1u << 26)) mismatch("%s: a state of %zu bytes", what, n);
    /* The buffer: exact, one short, larger; or NULL. */
    int variant = valid_call ? (chance(70) ? 0 : 7) : below(10);
    size_t room = variant < 5 ? n : variant < 7 ? n - 1 : variant < 9 ? n + 4096 : n;
    char *buffer = variant == 9 ? NULL : fenced(room);
    w = (Want){0, -1, ""};
    if (gate(&w, target, FMI == 2 ? F2_ANY : F3_ANY, 1)) {
        if (buffer == NULL) w.why = "a NULL buffer";
        else if (room < n) w.why = "a buffer smaller than the state";
        else w.allowed = W(0), w.why = "allowed here (a larger buffer included)";
    }
    before = errors_logged;
    s = FMI == 2 ? fmus[OWN].f2.SerializeFMUstate(h, state, buffer, room)
                 : fmus[OWN].f3.SerializeFMUState(h, state, (fmi3Byte *)buffer, room);
    snprintf(what, sizeof what, "%s(%s, %s state, %zu bytes for %zu)", fmi_name(
             "fmi2SerializeFMUstate", "fmi3SerializeFMUState"), kind, skind, room, n);
    expect(&w, s, before, what);
    after(&w, s);
    if (buffer != NULL && room < n)
        for (size_t i = 0; i < room; ++i)
            if ((unsigned char)buffer[i] != 0xA5)
                mismatch("%s: a refused serialisation wrote into the buffer", what);
    if (s == 0 && room > n)
        for (size_t i = n; i < room; ++i)
            if ((unsigned char)buffer[i] != 0xA5)
                mismatch("%s: wrote %zu bytes past the state's %zu", what, room - n, n);
    if (s == 0 && nblobs < MAX_BLOBS) {
        Blob *b = &blobs[nblobs++];
        b->bytes = malloc(n);
        memcpy(b->bytes, buffer, n);
        b->size = n, b->fmu = OWN, b->snap = saved[index].snap;
    }
}

/* Bytes of another FMU, to deserialise: made once per sequence. */
static void foreign_bytes(int fmu) {
    if (!fmus[fmu].loaded || nblobs >= MAX_BLOBS) return;
    int made;
    void *h = instantiate_on(fmu, 1, &made), *state = NULL;
    size_t n = 0;
    if (h == NULL) mismatch("the %s FMU did not instantiate", fmu == OTHER ? "other" : "copied");
    if (FMI == 2) {
        struct Fmu *u = &fmus[fmu];
        u->f2.GetFMUstate(h, &state);
        u->f2.SerializedFMUstateSize(h, state, &n);
        char *bytes = malloc(n);
        u->f2.SerializeFMUstate(h, state, bytes, n);
        blobs[nblobs++] = (Blob){bytes, n, fmu, {.st = ST_INSTANTIATED}};
        u->f2.FreeInstance(h);
    } else {
        struct Fmu *u = &fmus[fmu];
        u->f3.GetFMUState(h, &state);
        u->f3.SerializedFMUStateSize(h, state, &n);
        char *bytes = malloc(n);
        u->f3.SerializeFMUState(h, state, (fmi3Byte *)bytes, n);
        blobs[nblobs++] = (Blob){bytes, n, fmu, {.st = ST_INSTANTIATED}};
        u->f3.FreeInstance(h);
    }
    note("bytes of the %s FMU's state (%zu)", fmu == OTHER ? "other" : "copied", n);
}

static void act_deserialize(void) {
    const char *kind;
    int target;
    void *h = pick_instance(&target, &kind);
    if (nsaved >= MAX_SAVED) return;
    Blob *b = nblobs > 0 ? &blobs[below(nblobs)] : NULL;
    if (valid_call && b != NULL && b->fmu == OTHER)
        for (int i = 0; i < nblobs; ++i)
            if (blobs[i].fmu != OTHER) b = &blobs[i];
    int variant = valid_call ? 100 : below(100);
    size_t n = b ? b->size : 0;
    char *bytes;
    const char *how = "whole";
    int valid = b != NULL && b->fmu != OTHER;
    if (b == NULL || variant < 8) { /* made up */
        n = (size_t)below(400);
        bytes = fenced(n + 1);
        for (size_t i = 0; i < n; ++i) bytes[i] = (char)next64();
        how = "made-up", valid = 0;
    } else if (variant < 20) { /* one byte changed */
        bytes = fenced(n);
        memcpy(bytes, b->bytes, n);
        bytes[below((int)n)] ^= (char)(1 + below(255));
        how = "changed", valid = 0;
    } else if (variant < 28) { /* cut short */
        size_t cut = 1 + (size_t)below((int)n);
        bytes = fenced(n);
        memcpy(bytes, b->bytes, n);
        n -= cut;
        how = "cut short", valid = 0;
    } else if (variant < 34) { /* followed by more */
        bytes = fenced(n + 64);
        memcpy(bytes, b->bytes, n);
        n += 64;
        how = "followed by more bytes";
    } else {
        bytes = fenced(n);
        memcpy(bytes, b->bytes, n);
    }
    void **where = valid_call || chance(96) ? fenced(sizeof(void *)) : NULL;
    if (where != NULL) *where = NULL;
    char *given = valid_call || chance(97) ? bytes : NULL;
    Want w = {0, -1, ""};
    if (gate(&w, target, FMI == 2 ? F2_ANY : F3_ANY, 1)) {
        if (where == NULL || given == NULL) w.why = "a NULL argument";
        else if (!valid) w.why = b && b->fmu == OTHER ? "another FMU's state"
                                                      : "not a serialised state of this FMU";
        else w.allowed = W(0), w.why = "a serialised state of this FMU";
    }
    long before = errors_logged;
    int s = FMI == 2 ? fmus[OWN].f2.DeSerializeFMUstate(h, given, n, where)
                     : fmus[OWN].f3.DeserializeFMUState(h, (const fmi3Byte *)given, n, where);
    char what[160];
    snprintf(what, sizeof what, "%s(%s, %zu bytes %s%s)", fmi_name("fmi2DeSerializeFMUstate",
             "fmi3DeserializeFMUState"), kind, n, how,
             b && b->fmu == OTHER ? " of another FMU" : b && b->fmu == TWIN ? " of the copy" : "");
    expect(&w, s, before, what);
    after(&w, s);
    if (s == 0) {
        Saved *x = &saved[nsaved++];
        x->h = *where, x->inst = target, x->fmu = OWN, x->alive = 1, x->snap = b->snap;
    }
}

static void act_version(void) {
    const char *v = FMI == 2 ? fmus[OWN].f2.GetVersion() : fmus[OWN].f3.GetVersion();
    note("GetVersion -> %s", v ? v : "NULL");
    if (v == NULL || strcmp(v, FMI == 2 ? "2.0" : "3.0") != 0)
        mismatch("GetVersion returned %s", v ? v : "NULL");
    if (FMI == 2) {
        const char *p = fmus[OWN].f2.GetTypesPlatform();
        if (p == NULL || strcmp(p, "default") != 0) mismatch("fmi2GetTypesPlatform: %s", p);
    }
}

static void act_enter_step_mode(void) {
    if (FMI != 3) return act_status();
    const char *kind;
    int target;
    void *h = pick_instance(&target, &kind);
    Want w = {0, -1, ""};
    gate(&w, target, 0, 1); /* only in Event Mode, which this FMU never enters */
    if (w.why[0] == 'n' && target >= 0 && inst[target].m.st != ST_FATAL)
        w.why = "only in Event Mode (sec. 4.2.2), never entered";
    long before = errors_logged;
    int s = fmus[OWN].f3.EnterStepMode(h);
    char what[64];
    snprintf(what, sizeof what, "fmi3EnterStepMode(%s)", kind);
    expect(&w, s, before, what);
    after(&w, s);
}

/* The next call a careful importer would make in the instance's state: into initialisation,
   out of it, a step, back from an error or the end through a saved state or a reset. */
static void act_valid_path(void) {
    int target = -1;
    for (int i = 0; i < ninst; ++i)
        if (inst[i].fmu == OWN && inst[i].alive) target = i;
    if (target < 0) return act_instantiate();
    valid_call = 1;
    switch (inst[target].m.st) {
    case ST_INSTANTIATED:
        if (FMI == 2 && chance(40)) return act_setup();
        return chance(30) ? act_set() : act_enter_init();
    case ST_INIT:
        return chance(50) ? act_set() : act_exit_init();
    case ST_STEP: {
        int r = below(100);
        return r < 40 ? act_do_step() : r < 60 ? act_set() : r < 75 ? act_get()
             : r < 83 ? act_get_state() : r < 88 ? act_serialize() : r < 92 ? act_deserialize()
             : r < 96 ? act_set_state() : r < 98 ? act_status() : act_terminate();
    }
    default: /* stepFailed, terminated, error: a saved state, or a reset */
        for (int i = 0; i < nsaved; ++i)
            if (saved[i].alive && saved[i].inst == target && saved[i].snap.st != ST_ERROR
                && chance(60))
                return act_set_state();
        if (inst[target].m.st == ST_FAILED && chance(40)) return act_status();
        return chance(80) ? act_reset() : act_terminate();
    }
}

/* ---------------------------------------------------------------------------------------
 * A sequence
 */

typedef void (*Action)(void);
static const struct {
    Action act;
    int weight;
    const char *name;
} ACTIONS[] = {
    {act_instantiate, 6, "instantiate"},
    {act_instantiate_other_kinds, 1, "instantiate_other_kinds"}, {act_free, 3, "free"},
    {act_debug_logging, 2, "debug_logging"}, {act_setup, 4, "setup"},
    {act_enter_init, 5, "enter_init"}, {act_exit_init, 5, "exit_init"},
    {act_terminate, 3, "terminate"}, {act_reset, 2, "reset"}, {act_get, 12, "get"},
    {act_set, 12, "set"}, {act_do_step, 12, "do_step"}, {act_status, 4, "status"},
    {act_not_provided, 3, "not_provided"}, {act_get_state, 5, "get_state"},
    {act_set_state, 5, "set_state"}, {act_free_state, 3, "free_state"},
    {act_serialize, 4, "serialize"}, {act_deserialize, 4, "deserialize"},
    {act_version, 1, "version"}, {act_enter_step_mode, 2, "enter_step_mode"},
    {act_valid_path, 10, "valid_path"},
};
#define N_ACTIONS ((int)(sizeof ACTIONS / sizeof ACTIONS[0]))

static void run_sequence(uint64_t seed, int k, int length) {
    rng = seed * 0x100000001B3ull ^ (uint64_t)k * 0x9E3779B97F4A7C15ull;
    for (int i = 0; i < 3; ++i) next64();
    sequence_no = k;
    ninst = nsaved = nblobs = ntrace = 0;
    for (size_t i = 0; i < sizeof junk; ++i) junk[i] = (char)next64();
    int total = 0;
    for (int i = 0; i < N_ACTIONS; ++i) total += ACTIONS[i].weight;
    valid_call = 1;
    act_instantiate();
    if (chance(50)) foreign_bytes(OTHER);
    if (chance(30)) foreign_bytes(TWIN);
    for (call_no = 1; call_no <= length; ++call_no) {
        valid_call = chance(80);
        if (valid_call && chance(70)) {
            if (tracing) fprintf(stderr, "  next: a valid call for the state\n");
            act_valid_path();
            release_all();
            continue;
        }
        int r = below(total);
        for (int i = 0; i < N_ACTIONS; ++i) {
            if ((r -= ACTIONS[i].weight) < 0) {
                if (tracing) fprintf(stderr, "  next: %s\n", ACTIONS[i].name);
                ACTIONS[i].act();
                break;
            }
        }
        release_all();
    }
    free_foreign();
    if (tracing) {
        fprintf(stderr, "  calls on live instances by state:");
        for (int i = 0; i <= ST_FATAL; ++i) fprintf(stderr, " %s %ld", ST_NAMES[i], visits[i]);
        fprintf(stderr, "\n");
    }
}

/* In a batch, the next sequence starts with no instance of this one left. */
static void free_own(void) {
    for (int i = 0; i < ninst; ++i) {
        if (inst[i].fmu == OWN && inst[i].alive) {
            if (FMI == 2) fmus[OWN].f2.FreeInstance(inst[i].h);
            else fmus[OWN].f3.FreeInstance(inst[i].h);
            inst[i].alive = 0;
        }
    }
    for (int i = 0; i < nblobs; ++i) free(blobs[i].bytes);
    nblobs = 0;
}

/* ---------------------------------------------------------------------------------------
 * Named cases: the crashes and wrong answers found once, each replayed alone (--case NAME)
 */

static int case_failed;

#define CASE_CHECK(what, got, want)                                                          \
    do {                                                                                     \
        int got_ = (got);                                                                    \
        if (got_ != (want)) {                                                                \
            printf("%s: %s, expected %s\n", what, status_name(got_), status_name(want));     \
            case_failed = 1;                                                                 \
        } else {                                                                             \
            printf("%s: %s\n", what, status_name(got_));                                     \
        }                                                                                    \
    } while (0)

/* The first variable of `kind` ('i', 'o', 'p', 'x') of type `type`, or NULL. */
static const Var *first_var(char kind, char type) {
    for (int i = 0; i < nvars; ++i)
        if (vars[i].kind == kind && (type == 0 || vars[i].type == type)) return &vars[i];
    return NULL;
}

static void *new_instance(int fmu) {
    int made;
    void *h = instantiate_on(fmu, 1, &made);
    printf("instantiate %s\n", h == NULL ? "NULL" : "an instance");
    return h;
}

static int setup(void *h, double start, int stop_defined, double stop) {
    if (FMI == 2) {
        int s = fmus[OWN].f2.SetupExperiment(h, 0, 0.0, start, stop_defined, stop);
        return s != 0 ? s : fmus[OWN].f2.EnterInitializationMode(h);
    }
    return fmus[OWN].f3.EnterInitializationMode(h, 0, 0.0, start, stop_defined, stop);
}

static int exit_init(void *h) {
    return FMI == 2 ? fmus[OWN].f2.ExitInitializationMode(h)
                    : fmus[OWN].f3.ExitInitializationMode(h);
}

static int step(void *h, double t, double dt) {
    if (FMI == 2) return fmus[OWN].f2.DoStep(h, t, dt, 1);
    fmi3Boolean event, terminate, early;
    double last;
    return fmus[OWN].f3.DoStep(h, t, dt, 1, &event, &terminate, &early, &last);
}

static void *ready(double start, int stop_defined, double stop) {
    void *h = new_instance(OWN);
    if (h == NULL) return NULL;
    CASE_CHECK("enter initialization", setup(h, start, stop_defined, stop), 0);
    CASE_CHECK("exit initialization", exit_init(h), 0);
    return h;
}

static int get_state(void *h, void **s) {
    return FMI == 2 ? fmus[OWN].f2.GetFMUstate(h, s) : fmus[OWN].f3.GetFMUState(h, s);
}
static int set_state(void *h, void *s) {
    return FMI == 2 ? fmus[OWN].f2.SetFMUstate(h, s) : fmus[OWN].f3.SetFMUState(h, s);
}
static int free_state(void *h, void **s) {
    return FMI == 2 ? fmus[OWN].f2.FreeFMUstate(h, s) : fmus[OWN].f3.FreeFMUState(h, s);
}
static int set_real(void *h, unsigned vr, double x) {
    return FMI == 2 ? fmus[OWN].f2.Set[0](h, &vr, 1, &x) : fmus[OWN].f3.Set[T64](h, &vr, 1, &x, 1);
}
static void free_instance(int fmu, void *h) {
    if (FMI == 2) fmus[fmu].f2.FreeInstance(h);
    else fmus[fmu].f3.FreeInstance(h);
}

/* fmi2SerializeFMUstate / fmi3SerializeFMUState into a buffer larger than the state (the
   standard allows it; pythonfmu copied as many bytes as the buffer held, out of a state of
   about 1 KB). */
static void case_serialize_larger_buffer(void) {
    void *h = ready(0.0, 0, 0.0), *state = NULL, *back = NULL;
    CASE_CHECK("doStep", step(h, 0.0, 1e-3), 0);
    CASE_CHECK("get state", get_state(h, &state), 0);
    size_t n = 0;
    CASE_CHECK("state size", FMI == 2 ? fmus[OWN].f2.SerializedFMUstateSize(h, state, &n)
                                      : fmus[OWN].f3.SerializedFMUStateSize(h, state, &n), 0);
    size_t room = n + (1u << 20);
    char *buffer = fenced(room);
    CASE_CHECK("serialize into a larger buffer",
               FMI == 2 ? fmus[OWN].f2.SerializeFMUstate(h, state, buffer, room)
                        : fmus[OWN].f3.SerializeFMUState(h, state, (fmi3Byte *)buffer, room), 0);
    for (size_t i = n; i < room; ++i)
        if ((unsigned char)buffer[i] != 0xA5) {
            printf("wrote past the state's %zu bytes\n", n);
            case_failed = 1;
            break;
        }
    CASE_CHECK("deserialize", FMI == 2 ? fmus[OWN].f2.DeSerializeFMUstate(h, buffer, n, &back)
                   : fmus[OWN].f3.DeserializeFMUState(h, (fmi3Byte *)buffer, n, &back), 0);
    CASE_CHECK("set the deserialized state", set_state(h, back), 0);
    CASE_CHECK("doStep from it", step(h, 1e-3, 1e-3), 0);
    free_state(h, &state), free_state(h, &back);
    free_instance(OWN, h);
}

/* fmi2SetFMUstate / fmi3SetFMUState of what is no live state: made up, freed, freed twice. */
static void case_set_dead_states(void) {
    void *h = ready(0.0, 0, 0.0), *state = NULL, *kept;
    CASE_CHECK("set a made-up state", set_state(h, junk), 3);
    CASE_CHECK("set 0x2001", set_state(h, (void *)(uintptr_t)0x2001), 3);
    free_instance(OWN, h);
    h = ready(0.0, 0, 0.0);
    CASE_CHECK("get state", get_state(h, &state), 0);
    kept = state;
    CASE_CHECK("free it", free_state(h, &state), 0);
    state = kept;
    CASE_CHECK("free it again", free_state(h, &state), 3);
    CASE_CHECK("set the freed state", set_state(h, kept), 3);
    free_instance(OWN, h);
}

/* fmi3GetFloat64 with nValues != nValueReferences: too many (writes past what was asked),
   2^20 (crashed), too few (answered OK with values missing). */
static void case_get_counts(void) {
    if (FMI != 3) return;
    void *h = ready(0.0, 0, 0.0);
    const Var *out = first_var('o', 'R');
    unsigned vr[2] = {out->vr, out->vr};
    double *values = fenced(5 * sizeof(double));
    CASE_CHECK("2 references, 5 values", fmus[OWN].f3.Get[T64](h, vr, 2, values, 5), 3);
    for (int i = 0; i < 5; ++i)
        if (((unsigned char *)values)[i * 8] != 0xA5) {
            printf("a refused get wrote value %d\n", i);
            case_failed = 1;
        }
    free_instance(OWN, h);
    h = ready(0.0, 0, 0.0);
    values = fenced(2 * sizeof(double));
    CASE_CHECK("2 references, 2^20 values", fmus[OWN].f3.Get[T64](h, vr, 2, values, 1u << 20),
               3);
    free_instance(OWN, h);
    h = ready(0.0, 0, 0.0);
    CASE_CHECK("2 references, 1 value", fmus[OWN].f3.Get[T64](h, vr, 2, values, 1), 3);
    free_instance(OWN, h);
}

/* The wrong answers the standard forbids: a step past a declared stopTime, from a NaN
   communication point; fmi3EnterStepMode before initialisation; fmi3Terminate twice, then a
   step. */
static void case_wrong_answers(void) {
    void *h = ready(0.0, 1, 2e-3);
    CASE_CHECK("doStep to 1 ms", step(h, 0.0, 1e-3), 0);
    CASE_CHECK("doStep to 2 ms (the stopTime)", step(h, 1e-3, 1e-3), 0);
    CASE_CHECK("doStep past the stopTime", step(h, 2e-3, 1e-3), 3);
    free_instance(OWN, h);
    h = ready(0.0, 0, 0.0);
    CASE_CHECK("doStep from NaN", step(h, NAN, 1e-3), 3);
    free_instance(OWN, h);
    h = new_instance(OWN);
    if (FMI == 3) CASE_CHECK("fmi3EnterStepMode before initialisation",
                             fmus[OWN].f3.EnterStepMode(h), 3);
    else CASE_CHECK("fmi2DoStep before initialisation", step(h, 0.0, 1e-3), 3);
    free_instance(OWN, h);
    h = ready(0.0, 0, 0.0);
    CASE_CHECK("doStep", step(h, 0.0, 1e-3), 0);
    int (*terminate)(void *) = FMI == 2 ? fmus[OWN].f2.Terminate
                                        : (int (*)(void *))(void *)fmus[OWN].f3.Terminate;
    CASE_CHECK("terminate", terminate(h), 0);
    CASE_CHECK("terminate again", terminate(h), 3);
    CASE_CHECK("doStep after it", step(h, 1e-3, 1e-3), 3);
    free_instance(OWN, h);
}

/* Every FMU's first instance was 0x2001: another FMU's handle, or another copy's, acted on
   the wrong instance and could free it. */
static void case_foreign_handles(void) {
    for (int fmu = OTHER; fmu <= TWIN; ++fmu) {
        if (!fmus[fmu].loaded) continue;
        void *own = ready(0.0, 0, 0.0);
        int made;
        void *theirs = instantiate_on(fmu, 1, &made);
        if (own == theirs) {
            printf("two FMUs gave out the same handle %p\n", own);
            case_failed = 1;
        }
        CASE_CHECK(fmu == OTHER ? "doStep with another FMU's handle"
                                : "doStep with another copy's handle", step(theirs, 0.0, 1e-3), 3);
        free_instance(OWN, theirs); /* refused: not ours */
        /* theirs is still theirs: it initialises and steps */
        int s = FMI == 2 ? fmus[fmu].f2.SetupExperiment(theirs, 0, 0, 0, 0, 0) : 0;
        if (FMI == 2 && s == 0) s = fmus[fmu].f2.EnterInitializationMode(theirs);
        if (FMI == 3) s = fmus[fmu].f3.EnterInitializationMode(theirs, 0, 0, 0, 0, 0);
        CASE_CHECK("the other instance still initialises", s, 0);
        CASE_CHECK("ours still steps", step(own, 0.0, 1e-3), 0);
        free_instance(fmu, theirs);
        free_instance(OWN, own);
    }
}

/* Found by the fuzzer: fmi2SetBoolean of no values was fmi2Fatal (the slave had no cast for
   Booleans); pythonfmu3 dropped fmi3EnterInitializationMode's startTime, so every step from
   it was refused. */
static void case_found_by_fuzzing(void) {
    void *h = ready(0.25, 0, 0.0);
    unsigned vr = 0;
    int none = 0;
    CASE_CHECK("set no Booleans", FMI == 2 ? fmus[OWN].f2.Set[2](h, &vr, 0, &none)
                                           : fmus[OWN].f3.Set[TBOOL](h, &vr, 0, &none, 0), 0);
    CASE_CHECK("doStep from the startTime 0.25 s", step(h, 0.25, 1e-3), 0);
    free_instance(OWN, h);
}

/* fmusim's case: after a discarded step (a NaN input) the importer asks fmi2Terminated and
   fmi2LastSuccessfulTime; fmi2GetBooleanStatus was never resolved (a jump to 0). */
static void case_status_after_discard(void) {
    const Var *in = first_var('i', 'R');
    if (in == NULL) return;
    void *h = ready(0.0, 0, 0.0);
    CASE_CHECK("doStep", step(h, 0.0, 1e-3), 0);
    CASE_CHECK("set a NaN input", set_real(h, in->vr, NAN), 0);
    CASE_CHECK("doStep with it", step(h, 1e-3, 1e-3), 2);
    if (FMI == 2) {
        int done = 0;
        double last = -1;
        CASE_CHECK("fmi2GetBooleanStatus(fmi2Terminated)",
                   fmus[OWN].f2.Status[3](h, 3, &done), 0);
        CASE_CHECK("fmi2GetRealStatus(fmi2LastSuccessfulTime)",
                   fmus[OWN].f2.Status[1](h, 2, &last), 0);
        if (!done || last != 1e-3) {
            printf("terminated %d at %g, expected 1 at 0.001\n", done, last);
            case_failed = 1;
        }
        CASE_CHECK("fmi2Terminate", fmus[OWN].f2.Terminate(h), 0);
    } else {
        CASE_CHECK("set a finite input", set_real(h, in->vr, 1.0), 0);
        CASE_CHECK("doStep again", step(h, 1e-3, 1e-3), 0);
        CASE_CHECK("fmi3Terminate", fmus[OWN].f3.Terminate(h), 0);
    }
    free_instance(OWN, h);
}

/* A plain life: what a host does; with a foreign libpython preloaded, the instantiation is
   refused with the reason (exit status 4), never a crash. */
static void case_life(void) {
    void *h = new_instance(OWN);
    if (h == NULL) {
        fflush(stdout);
        _exit(4);
    }
    CASE_CHECK("enter initialization", setup(h, 0.0, 0, 0.0), 0);
    CASE_CHECK("exit initialization", exit_init(h), 0);
    for (int k = 0; k < 3; ++k) CASE_CHECK("doStep", step(h, k * 1e-3, 1e-3), 0);
    free_instance(OWN, h);
}

static const struct { const char *name; void (*run)(void); } CASES[] = {
    {"serialize_larger_buffer", case_serialize_larger_buffer},
    {"set_dead_states", case_set_dead_states},
    {"get_counts", case_get_counts},
    {"wrong_answers", case_wrong_answers},
    {"foreign_handles", case_foreign_handles},
    {"found_by_fuzzing", case_found_by_fuzzing},
    {"status_after_discard", case_status_after_discard},
    {"life", case_life},
};

static int run_case(const char *name) {
    for (size_t i = 0; i < sizeof CASES / sizeof CASES[0]; ++i) {
        if (strcmp(CASES[i].name, name) == 0) {
            for (size_t k = 0; k < sizeof junk; ++k) junk[k] = (char)(0x5A ^ k);
            CASES[i].run();
            release_all();
            printf(case_failed ? "failed\n" : "done\n");
            return case_failed;
        }
    }
    printf("unknown case %s\n", name);
    return 2;
}

/* ---------------------------------------------------------------------------------------
 * The runner
 */

static void warm_up(void) {
    for (int u = 0; u < N_FMUS; ++u) {
        if (!fmus[u].loaded) continue;
        int made;
        void *h = instantiate_on(u, 1, &made);
        if (h == NULL) {
            printf("the %s FMU cannot be instantiated\n", u == OWN ? "checked" : "other");
            _exit(3);
        }
        if (FMI == 2) fmus[u].f2.FreeInstance(h);
        else fmus[u].f3.FreeInstance(h);
    }
}

static double now_s(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

static const char *self_path;
static char **self_argv;

int main(int argc, char **argv) {
    if (argc < 6) {
        fprintf(stderr, "usage: fuzz FMI DIR MODEL TOKEN VARIABLES [--other DIR MODEL TOKEN] "
                        "[--twin DIR] [--seed S] [--sequences N] [--first K] [--length L] "
                        "[--jobs J] [--timeout T] [--exits E] [--trace] [--in-process]\n");
        return 2;
    }
    self_path = argv[0], self_argv = argv;
    page = sysconf(_SC_PAGESIZE);
    FMI = atoi(argv[1]);
    snprintf(fmus[OWN].dir, sizeof fmus[OWN].dir, "%s", argv[2]);
    snprintf(fmus[OWN].model, sizeof fmus[OWN].model, "%s", argv[3]);
    snprintf(fmus[OWN].token, sizeof fmus[OWN].token, "%s", argv[4]);
    read_vars(argv[5]);
    uint64_t seed = 1;
    int sequences = 100, first = 0, length = 40, jobs = 1, exits = 0, in_process = 0, batch = 1;
    const char *named_case = NULL;
    double timeout = 30.0;
    for (int i = 6; i < argc; ++i) {
        if (!strcmp(argv[i], "--other") && i + 3 < argc) {
            snprintf(fmus[OTHER].dir, sizeof fmus[OTHER].dir, "%s", argv[++i]);
            snprintf(fmus[OTHER].model, sizeof fmus[OTHER].model, "%s", argv[++i]);
            snprintf(fmus[OTHER].token, sizeof fmus[OTHER].token, "%s", argv[++i]);
            fmus[OTHER].loaded = -1;
        } else if (!strcmp(argv[i], "--twin") && i + 1 < argc) {
            snprintf(fmus[TWIN].dir, sizeof fmus[TWIN].dir, "%s", argv[++i]);
            snprintf(fmus[TWIN].model, sizeof fmus[TWIN].model, "%s", fmus[OWN].model);
            snprintf(fmus[TWIN].token, sizeof fmus[TWIN].token, "%s", fmus[OWN].token);
            fmus[TWIN].loaded = -1;
        } else if (!strcmp(argv[i], "--seed") && i + 1 < argc) seed = strtoull(argv[++i], 0, 10);
        else if (!strcmp(argv[i], "--sequences") && i + 1 < argc) sequences = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--first") && i + 1 < argc) first = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--length") && i + 1 < argc) length = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--jobs") && i + 1 < argc) jobs = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--batch") && i + 1 < argc) batch = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--timeout") && i + 1 < argc) timeout = atof(argv[++i]);
        else if (!strcmp(argv[i], "--exits") && i + 1 < argc) exits = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--trace")) tracing = 1;
        else if (!strcmp(argv[i], "--in-process")) in_process = 1;
        else if (!strcmp(argv[i], "--case") && i + 1 < argc) named_case = argv[++i];
        else {
            fprintf(stderr, "fuzz: unknown argument %s\n", argv[i]);
            return 2;
        }
    }
    if (jobs < 1) jobs = 1;
    if (batch < 1) batch = 1;
    if (jobs > 64) jobs = 64;
    setvbuf(stdout, NULL, _IOLBF, 0);
    for (int u = 0; u < N_FMUS; ++u)
        if (u == OWN || fmus[u].loaded == -1) load(&fmus[u]);
    if (named_case != NULL) { /* in this process, the FMU's log on stderr */
        print_log = 1;
        return run_case(named_case);
    }
    warm_up();
    if (in_process) { /* one sequence here, then a normal exit: what a host's exit meets */
        alarm((unsigned)timeout);
        run_sequence(seed, first, length);
        printf("done\n");
        return 0; /* atexit handlers and static destructors run */
    }
    double started = now_s();
    int crashes = 0, hangs = 0, mismatches = 0, failed = 0;
    /* Batches of `batch` sequences per child; a failed batch again one sequence per child, so
       that each failure is named by its sequence (and replays alone). */
    int nbatches = (sequences + batch - 1) / batch;
    int *retry = calloc((size_t)nbatches + 1, sizeof *retry), nretry = 0;
    for (int pass = 0; pass < 2; ++pass) {
        int units = pass == 0 ? nbatches : nretry * batch, next = 0, running = 0;
        pid_t pids[64];
        int which[64];
        if (pass == 1 && batch == 1) break;
        while (next < units || running > 0) {
            while (running < jobs && next < units) {
                int from, count;
                if (pass == 0) from = first + next * batch, count = batch;
                else from = first + retry[next / batch] * batch + next % batch, count = 1;
                if (from >= first + sequences) {
                    next++;
                    continue;
                }
                if (count > first + sequences - from) count = first + sequences - from;
                fflush(stdout), fflush(stderr);
                pid_t pid = fork();
                if (pid == 0) {
                    if (pass == 0 && batch > 1 && !tracing) { /* told by its own run */
                        int null = open("/dev/null", O_WRONLY);
                        if (null >= 0) dup2(null, 2);
                    }
                    alarm((unsigned)(timeout * count + 1));
                    for (int k = from; k < from + count; ++k) {
                        run_sequence(seed, k, length);
                        if (count > 1) free_own();
                    }
                    _exit(0); /* the parent's FMUs: no exit handlers here (see --exits) */
                }
                pids[running] = pid, which[running] = pass == 0 ? next : from;
                running++, next++;
            }
            int status;
            pid_t done = waitpid(-1, &status, 0);
            if (done < 0) break;
            int slot = -1;
            for (int i = 0; i < running; ++i)
                if (pids[i] == done) slot = i;
            if (slot < 0) continue;
            int unit = which[slot];
            pids[slot] = pids[running - 1], which[slot] = which[running - 1];
            running--;
            if (WIFEXITED(status) && WEXITSTATUS(status) == 0) continue;
            if (pass == 0 && batch > 1) {
                retry[nretry++] = unit;
                continue;
            }
            int k = unit;
            failed++;
            if (WIFSIGNALED(status) && WTERMSIG(status) == SIGALRM) {
                hangs++;
                printf("sequence %d: hung (no end within %g s)\n", k, timeout);
            } else if (WIFSIGNALED(status)) {
                crashes++;
                printf("sequence %d: crashed (signal %d, %s)\n", k, WTERMSIG(status),
                       strsignal(WTERMSIG(status)));
            } else if (WEXITSTATUS(status) == 1) {
                mismatches++;
                printf("sequence %d: a status the model does not expect (details on stderr)\n",
                       k);
            } else {
                crashes++;
                printf("sequence %d: exit status %d\n", k, WEXITSTATUS(status));
            }
        }
    }
    if (nretry > 0 && failed == 0) { /* failed together, never alone */
        failed = nretry;
        for (int i = 0; i < nretry; ++i)
            printf("sequences %d to %d: failed as one batch, never one by one (replay with "
                   "--first %d --sequences %d --batch %d)\n", first + retry[i] * batch,
                   first + retry[i] * batch + batch - 1, first + retry[i] * batch, batch, batch);
        crashes += nretry;
    }
    free(retry);
    /* The exits: sequences again, each in a fresh process that leaves through exit(). */
    int exit_failures = 0;
    for (int e = 0; e < exits; ++e) {
        int k = first + (sequences > 0 ? e * sequences / exits : e);
        char seed_text[32], first_text[32], length_text[32];
        snprintf(seed_text, sizeof seed_text, "%llu", (unsigned long long)seed);
        snprintf(first_text, sizeof first_text, "%d", k);
        snprintf(length_text, sizeof length_text, "%d", length);
        char *args[64];
        int n = 0;
        for (int i = 0; i < 6 && i < argc; ++i) args[n++] = self_argv[i];
        for (int i = 6; i < argc && n < 48; ++i) {
            int take = !strcmp(argv[i], "--other") ? 4 : !strcmp(argv[i], "--twin") ? 2 : 0;
            for (int j = 0; j < take && i + j < argc; ++j) args[n++] = argv[i + j];
            if (take) i += take - 1;
        }
        args[n++] = "--seed", args[n++] = seed_text, args[n++] = "--first";
        args[n++] = first_text, args[n++] = "--length", args[n++] = length_text;
        args[n++] = "--in-process", args[n] = NULL;
        fflush(stdout), fflush(stderr);
        pid_t pid = fork();
        if (pid == 0) {
            execv(self_path, args);
            _exit(127);
        }
        int status;
        waitpid(pid, &status, 0);
        if (!(WIFEXITED(status) && WEXITSTATUS(status) == 0)) {
            exit_failures++;
            if (WIFSIGNALED(status))
                printf("sequence %d in a fresh process: killed by signal %d (%s)%s\n", k,
                       WTERMSIG(status), strsignal(WTERMSIG(status)),
                       WTERMSIG(status) == SIGABRT ? " at exit" : "");
            else
                printf("sequence %d in a fresh process: exit status %d\n", k,
                       WEXITSTATUS(status));
        }
    }
    printf("FMI %d %s: %d sequences of %d calls (seed %llu, from %d): %d crashed, %d hung, "
           "%d mismatched; %d of %d fresh processes failed at exit; %.1f s\n", FMI,
           fmus[OWN].model, sequences, length, (unsigned long long)seed, first, crashes, hangs,
           mismatches, exit_failures, exits, now_s() - started);
    return failed || exit_failures ? 1 : 0;
}
