/* The version-neutral core of an mrise FMU's adapter (core.c), shared by the FMI 2.0
 * layer (fmi2.c) and the FMI 3.0 layer (fmi3.c); see fmi2.c for what the adapter adds to
 * pythonfmu's library. A layer is compiled with the core into one binary per FMU and
 * supplies `LAYER`: its table of rules (one row per FMI function: the states the standard
 * allows it in, the state it leads to, the values it touches, the checks of its arguments),
 * pythonfmu's functions, and the names of its FMI functions in messages.
 *
 * Every call on an instance passes `gate` (the instance handle, its row of the table, its
 * arguments) before pythonfmu sees it, and `finish` (the state the answer leads to) after.
 *
 * FMI 2.0 and FMI 3.0 number their statuses alike (OK 0 ... Fatal 4), so the core keeps
 * them as ints.
 */
#ifndef MRISE_SHIM_CORE_H
#define MRISE_SHIM_CORE_H

#include <stddef.h>

#define EXPORT __attribute__((visibility("default")))
#define MRISE_REFUSED "mrise.refused"
#define POOL_SIZE 16
#define MAX_INSTANCES 4096 /* live at once, per FMU binary */
#define MAX_STATES 65536   /* FMU states live at once, per FMU binary */
/* How far a currentCommunicationPoint may be from the FMU's time, and a step's end past a
   declared stopTime, relative to max(1, |time|): a master's round-off, never a step. */
#define TIME_ROUND_OFF 1e-9

enum { STATUS_OK, STATUS_WARNING, STATUS_DISCARD, STATUS_ERROR, STATUS_FATAL };

/* The states of the standard's state machines, both versions' in one list (a layer's table
   uses the ones of its version): FMI 2.0 (sec. 4.2.4) instantiated, initializationMode,
   stepComplete (M_STEP), stepFailed, terminated, error, fatal (stepInProgress and
   stepCanceled are never entered: every step completes before fmi2DoStep returns); FMI 3.0
   (sec. 2.3, 4.2) Instantiated, Configuration Mode, Initialization Mode, Step Mode (M_STEP),
   Event Mode, Terminated (where fmi3Error leads) and the end after fmi3Fatal. */
typedef enum Machine {
    M_INSTANTIATED, M_CONFIGURATION, M_INITIALIZATION, M_STEP, M_STEP_FAILED, M_EVENT,
    M_TERMINATED, M_ERROR, M_FATAL, M_COUNT
} Machine;
#define IN(m) (1u << (m))
#define KEEP (-1) /* a row's next state: unchanged */

/* Variable types, by FMI 3.0's names (FMI 2.0's Real is T_FLOAT64, its Integer T_INT32). */
typedef enum Type {
    T_FLOAT32, T_FLOAT64, T_INT8, T_UINT8, T_INT16, T_UINT16, T_INT32, T_UINT32, T_INT64,
    T_UINT64, T_BOOLEAN, T_STRING, T_BINARY, T_CLOCK, T_NONE
} Type;

/* What a variable is, as far as the set rules go: a parameter with initial = "exact" (fixed
   or tunable), an input, an output (initial = "calculated") or FMI 3.0's independent
   variable. */
typedef enum Kind { K_FIXED, K_TUNABLE, K_INPUT, K_OUTPUT, K_INDEPENDENT } Kind;
#define KIND(k) (1u << (k))

typedef struct Variable {
    unsigned char type; /* Type */
    unsigned char kind; /* Kind */
} Variable;

/* A row of a layer's table: one FMI function. */
enum { NO_VALUES, GETS, SETS };
enum {
    A_VALUES = 1 << 0,     /* vr[nvr] and values: given when nvr > 0; each vr a variable of
                              the row's type that the call may read (GETS) or write (SETS)
                              in the current state */
    A_COUNT = 1 << 1,      /* nvalues == nvr (FMI 3.0: every variable is a scalar) */
    A_STRINGS = 1 << 2,    /* values[i] != NULL (a String set) */
    A_OUT = 1 << 3,        /* out[0..nout) != NULL */
    A_STEP = 1 << 4,       /* time finite, the FMU's time; step finite > 0; the end not past a
                              declared stopTime */
    A_EXPERIMENT = 1 << 5, /* start finite; tolerance finite > 0 and stop finite >= start
                              where defined */
    A_CATEGORIES = 1 << 6, /* categories[ncategories] given, none NULL */
};
typedef struct Rule {
    const char *name;        /* the FMI function */
    unsigned states;         /* IN(...) of the states the standard allows it in */
    signed char next;        /* the state after OK or Warning (KEEP: unchanged) */
    signed char discarded;   /* the state after Discard */
    unsigned char access;    /* NO_VALUES, GETS, SETS */
    unsigned char type;      /* the type of the values it gets or sets */
    unsigned short checks;   /* A_... */
    const char *unsupported; /* why these FMUs never provide it; NULL: they do */
} Rule;

/* A call's arguments, as far as its row's checks need them. */
typedef struct Args {
    const unsigned *vr;
    size_t nvr;
    const void *values;
    size_t nvalues;
    const void *out[4];
    int nout;
    double time, step;                           /* A_STEP */
    int tolerance_defined, stop_defined;         /* A_EXPERIMENT */
    double tolerance, start, stop;
    const char *const *categories;               /* A_CATEGORIES */
    size_t ncategories;
} Args;

/* An importer's logger, whatever its FMI version's signature (`emit` calls it). */
typedef struct Host {
    void (*emit)(const struct Host *host, const char *name, int status, const char *category,
                 const char *message);
    void *logger; /* the importer's callback; NULL: messages go to stderr */
    void *env;    /* its environment argument */
} Host;

/* pythonfmu's instance, kept across FreeInstance for reuse (the pool). */
typedef struct Slot {
    void *inner;           /* pythonfmu's instance */
    void *relay;           /* the layer's callbacks given to pythonfmu (malloc'ed), or NULL */
    char *key;             /* the resource location given to pythonfmu */
    struct Adapter *owner; /* the live instance using it, or NULL while pooled */
    struct Direct {        /* the Python slave's, for the direct path (direct.c), or NULLs */
        void *values;      /* its list of values by value reference */
        void *do_step;     /* its bound do_step */
        void *log_queue;   /* the list of messages pythonfmu drains after each call */
    } direct;
} Slot;

/* One instance as the importer sees it. */
typedef struct Adapter {
    Slot *slot;
    Host host;      /* the importer's logger */
    int logging_on; /* what the importer asked for */
    int refused;    /* the slave refused the call in progress */
    char *name;     /* the importer's instance name */
    Machine machine; /* where it is in the standard's state machine */
    double time;    /* the FMU's time: where the next step must start */
    double start, stop;
    int stop_defined;
    Args pending;   /* the call in progress: applied by finish when it succeeds */
} Adapter;

typedef struct Layer {
    const char *instantiate; /* the names of its FMI functions in messages */
    const char *free_instance;
    const Rule *rules;       /* the table, by the layer's function number */
    int error_state;         /* where an Error leads (FMI 2.0: M_ERROR, 3.0: M_TERMINATED) */
    unsigned settable[M_COUNT]; /* KIND(...) of the variables a set may write, per state */
    const char *state_names[M_COUNT]; /* the standard's names of its states */
    /* Resolve pythonfmu's functions from its library `lib`; the missing symbol, or NULL. */
    const char *(*resolve)(void *lib);
    int (*reset)(void *inner);
    void (*free_inner)(void *inner);
    /* pythonfmu's FMU-state calls; its states never leave the adapter (see core.c). */
    int (*get_state)(void *inner, void **state);
    int (*set_state)(void *inner, void *state);
    int (*free_state)(void *inner, void **state);
    int (*state_size)(void *inner, void *state, size_t *size);
    int (*serialize)(void *inner, void *state, char *bytes, size_t size);
    int (*deserialize)(void *inner, const char *bytes, size_t size, void **state);
} Layer;
extern const Layer LAYER;

/* The FMU's variables, compiled in from the contract: how many, and one by value reference
   (vr < n_variables()). */
size_t n_variables(void);
Variable variable_of(unsigned vr);

/* The direct path (direct.c). `bind` takes what it needs of the slave pythonfmu just created
   for `s` (after its instantiation or reset, on the same thread), `unbind` lets it go.
   direct_get / direct_set serve a Float64 get or set the gate passed: 1 when done, 0 when
   the call must go to pythonfmu. direct_step makes a doStep the gate passed: its status, or
   -1 when it must go to pythonfmu. */
void bind(Slot *s);
void unbind(Slot *s);
/* pythonfmu's reset of `s`'s instance (Reset, and FreeInstance's before pooling it), with the
   direct path bound to the new slave the reset made: the status of pythonfmu's reset. */
int reset_slot(Slot *s);
int direct_get(Adapter *a, const unsigned *vr, size_t n, double *out);
int direct_set(Adapter *a, const unsigned *vr, size_t n, const double *values);
int direct_step(Adapter *a, double t, double h);

/* A message to `host` (NULL: stderr), printf-formatted, category logStatusError. */
void host_log(const Host *host, const char *name, int status, const char *format, ...)
    __attribute__((format(printf, 4, 5)));
/* pythonfmu's message on its way from `slot` to its importer (see relay_message). */
void relay_message(Slot *slot, int status, const char *category, const char *message);

/* The folder of a file: URI, percent-decoded; NULL (and `why`) for anything else. */
char *uri_folder(const char *uri, const char **why);
/* `path` (without trailing slashes), if it is an existing folder; NULL (and `why`). */
char *existing_folder(const char *path, const char **why);

/* pythonfmu's library, loaded once after the runtime started: NULL, or why it cannot be. */
const char *load_inner(void);

/* A new instance for resources `key` (taken over): a pooled pythonfmu instance of the same
   resources, or a fresh slot (inner NULL) with `relay`, which is freed when unused. NULL
   when out of memory (key and relay freed). */
Adapter *attach(const char *name, const Host *host, int logging_on, char *key, void *relay);
/* The handle of `a` once the layer instantiated `a->slot->inner`; NULL (a freed) when
   pythonfmu failed or too many instances live. */
void *publish(Adapter *a);
/* FreeInstance: pooled after a reset, or freed, with its FMU states; a freed or unknown
   handle is logged. */
void release(void *handle);

/* The instance of `handle` if the layer's function `fn` may be called on it now with `args`
   (NULL: none to check); else NULL, logged, and the call answers Error. */
Adapter *gate(void *handle, int fn, const Args *args);
/* The answer to the importer for pythonfmu's `status` to `fn` (Error when the slave refused
   the call), and the state it leads to. */
int finish(Adapter *a, int fn, int status);
/* Refuse the call `fn` in progress on `a` with a logged reason: Error, and its state. */
int refuse(Adapter *a, int fn, const char *format, ...) __attribute__((format(printf, 3, 4)));

/* The FMU-state calls, whole (gate, checks, pythonfmu, finish), for the layer's `fn`. */
int state_get(void *handle, int fn, void **state);
int state_set(void *handle, int fn, void *state);
int state_free(void *handle, int fn, void **state);
int state_size(void *handle, int fn, void *state, size_t *size);
int state_serialize(void *handle, int fn, void *state, char *bytes, size_t size);
int state_deserialize(void *handle, int fn, const char *bytes, size_t size, void **state);

#endif
