/* The version-neutral core of an mrise FMU's adapter: the variable table, the handles, the
 * gate every call passes, the FMU states, the runtime's start, messages, resource locations,
 * the pool and the exit (see core.h for its interface and fmi2.c for what the adapter does).
 *
 * Compiled once per FMU with one FMI layer and
 *   MRISE_GUID, MRISE_MODEL, MRISE_INNER, MRISE_RUNTIME, MRISE_VARIABLES  (see fmi2.c)
 */
#define _GNU_SOURCE
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "core.h"

/* ---------------------------------------------------------------------------------------
 * The FMU's variables, compiled in from the contract: MRISE_VARIABLES holds two letters per
 * value reference, its type (R Real/Float64, I Integer/Int32, B Boolean, S String) and its
 * kind (p fixed parameter, t tunable parameter, i input, o output, x independent), and
 * MRISE_VARIABLE_NAMES their names, one a line.
 */

#define N_VARIABLES ((sizeof MRISE_VARIABLES - 1) / 2)
static Variable variables[N_VARIABLES + 1];
static const char *names[N_VARIABLES + 1];
static char name_text[] = MRISE_VARIABLE_NAMES;

static void read_variables(void) {
    static const char types[] = "RIBS", kinds[] = "ptiox";
    static const unsigned char type_of[] = {T_FLOAT64, T_INT32, T_BOOLEAN, T_STRING};
    for (size_t vr = 0; vr < N_VARIABLES; ++vr) {
        const char *t = strchr(types, MRISE_VARIABLES[2 * vr]);
        const char *k = strchr(kinds, MRISE_VARIABLES[2 * vr + 1]);
        variables[vr].type = t != NULL ? type_of[t - types] : T_NONE;
        variables[vr].kind = k != NULL ? (unsigned char)(k - kinds) : K_OUTPUT;
    }
    char *line = name_text;
    for (size_t vr = 0; vr < N_VARIABLES && line != NULL; ++vr) {
        names[vr] = line;
        line = strchr(line, '\n');
        if (line != NULL) *line++ = '\0';
    }
}

size_t n_variables(void) { return N_VARIABLES; }
Variable variable_of(unsigned vr) { return variables[vr]; }

static const char *KIND_NAMES[] = {"a fixed parameter", "a tunable parameter", "an input",
                                   "an output", "the independent variable"};

/* ---------------------------------------------------------------------------------------
 * Handles. An instance or an FMU state is named to the importer by a number it cannot make
 * up: this binary's tag (the address of a 64 KiB block of its own memory, so no other
 * library in the process, another copy of this FMU included, has it; the library is never
 * unloaded, so it is never given out again), a slot index (bits 0-15) and the slot's
 * generation (bits 47-63, never 0), which changes every time the slot is reused. A handle
 * is looked up, never dereferenced.
 */

#define INDEX_BITS 16
#define GEN_SHIFT 47
#define GEN_MAX 0x1FFFFu
#define TAG_FIELD ((((uint64_t)1 << GEN_SHIFT) - 1) & ~(((uint64_t)1 << INDEX_BITS) - 1))
enum { INSTANCE_TAG, STATE_TAG };
static char tag_block[3 << 16];

static uint64_t tag(int which) {
    uint64_t base = ((uint64_t)(uintptr_t)tag_block + 0xFFFF) & ~(uint64_t)0xFFFF;
    return base + ((uint64_t)which << INDEX_BITS);
}

static void *handle_of(int which, size_t index, unsigned generation) {
    return (void *)(uintptr_t)(tag(which) | (uint64_t)index
                               | ((uint64_t)generation << GEN_SHIFT));
}

/* The slot index and generation of `handle` if it carries this binary's tag `which`. */
static int decode(const void *handle, int which, size_t *index, unsigned *generation) {
    uint64_t h = (uint64_t)(uintptr_t)handle;
    if ((h & TAG_FIELD) != tag(which)) return 0;
    *index = (size_t)(h & (((uint64_t)1 << INDEX_BITS) - 1));
    *generation = (unsigned)(h >> GEN_SHIFT);
    return 1;
}

static unsigned next_generation(unsigned g) { return g >= GEN_MAX ? 1 : g + 1; }

/* ---------------------------------------------------------------------------------------
 * Instances
 */

/* Live instances; a freed slot is reused last (round robin), with the next generation. */
static struct {
    Adapter *items[MAX_INSTANCES];
    unsigned generation[MAX_INSTANCES];
    void *handles[MAX_INSTANCES];
    size_t next;
    Host last_host; /* for messages about unknown instances */
    int has_host;
    pthread_mutex_t lock;
} live = {.lock = PTHREAD_MUTEX_INITIALIZER};

static struct {
    Slot *items[POOL_SIZE];
    int n;
    pthread_mutex_t lock;
} pool = {.lock = PTHREAD_MUTEX_INITIALIZER};

void host_log(const Host *host, const char *name, int status, const char *format, ...) {
    char message[4096];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    if (host == NULL || host->logger == NULL) { /* nobody to tell but the process */
        fprintf(stderr, "%s: %s\n", name != NULL ? name : MRISE_MODEL, message);
        return;
    }
    /* Preformatted, as pythonfmu's messages are: no format directives left. */
    for (char *p = message; *p; ++p) if (*p == '%') *p = ' ';
    host->emit(host, name, status, "logStatusError", message);
}

static void *add_live(Adapter *a) {
    void *handle = NULL;
    pthread_mutex_lock(&live.lock);
    for (size_t k = 0; k < MAX_INSTANCES; ++k) {
        size_t i = (live.next + k) % MAX_INSTANCES;
        if (live.items[i] == NULL) {
            live.items[i] = a;
            live.generation[i] = next_generation(live.generation[i]);
            handle = live.handles[i] = handle_of(INSTANCE_TAG, i, live.generation[i]);
            live.next = (i + 1) % MAX_INSTANCES;
            break;
        }
    }
    live.last_host = a->host;
    live.has_host = 1;
    pthread_mutex_unlock(&live.lock);
    return handle;
}

/* What `c` is, when it is not a live instance of this FMU. */
static const char *not_an_instance(void *c) {
    size_t i;
    unsigned g;
    if (c == NULL) return "NULL is not an instance";
    if (decode(c, STATE_TAG, &i, &g)) return "an FMU state of this FMU, not an instance";
    if (!decode(c, INSTANCE_TAG, &i, &g))
        return "not an instance of this FMU (another FMU's, another copy's of this FMU, or "
               "none)";
    return "an instance of this FMU that was freed already";
}

/* The live instance of a handle; NULL (and a message) for a freed or unknown one. When
   `take`, the handle is released. */
static Adapter *find(void *c, const char *function, int take) {
    size_t i = 0;
    unsigned g = 0;
    Adapter *a = NULL;
    Host host;
    int has_host;
    pthread_mutex_lock(&live.lock);
    if (decode(c, INSTANCE_TAG, &i, &g) && i < MAX_INSTANCES && live.items[i] != NULL
        && live.generation[i] == g) {
        a = live.items[i];
        if (take) live.items[i] = NULL;
    }
    host = live.last_host;
    has_host = live.has_host;
    pthread_mutex_unlock(&live.lock);
    if (a == NULL) {
        host_log(has_host ? &host : NULL, MRISE_MODEL, STATUS_ERROR,
                 "%s: %p is %s: the call is ignored", function, c, not_an_instance(c));
    }
    return a;
}

int reset_slot(Slot *s) {
    int status = LAYER.reset(s->inner);
    bind(s); /* pythonfmu's reset made a new slave */
    return status;
}

static void free_slot(Slot *s) {
    unbind(s);
    free(s->key);
    free(s->relay);
    free(s);
}

Adapter *attach(const char *name, const Host *host, int logging_on, char *key, void *relay) {
    Adapter *a = calloc(1, sizeof *a);
    char *copy = strdup(name);
    if (a == NULL || copy == NULL) {
        free(a), free(copy), free(key), free(relay);
        return NULL;
    }
    a->name = copy;
    a->host = *host;
    a->logging_on = logging_on;
    a->machine = M_INSTANTIATED;
    Slot *s = NULL;
    pthread_mutex_lock(&pool.lock);
    for (int i = 0; i < pool.n; ++i) {
        if (strcmp(pool.items[i]->key, key) == 0) {
            s = pool.items[i];
            pool.items[i] = pool.items[--pool.n];
            break;
        }
    }
    pthread_mutex_unlock(&pool.lock);
    if (s != NULL) { /* reset when it was freed: as good as new */
        free(key), free(relay);
    } else if ((s = calloc(1, sizeof *s)) != NULL) {
        s->key = key;
        s->relay = relay;
    } else {
        free(key), free(relay), free(a->name), free(a);
        return NULL;
    }
    s->owner = a;
    a->slot = s;
    return a;
}

void *publish(Adapter *a) {
    Slot *s = a->slot;
    void *handle = s->inner != NULL ? add_live(a) : NULL;
    if (handle == NULL) {
        if (s->inner != NULL) {
            host_log(&a->host, a->name, STATUS_ERROR, "%s: more than %d live instances",
                     LAYER.instantiate, MAX_INSTANCES);
            LAYER.free_inner(s->inner);
        }
        free_slot(s), free(a->name), free(a);
        return NULL;
    }
    return handle;
}

static void free_states_of(Adapter *a);

void release(void *c) {
    if (c == NULL) return; /* what a failed instantiation returned: nothing to free */
    Adapter *a = find(c, LAYER.free_instance, 1);
    if (a == NULL) return;
    free_states_of(a);
    Slot *s = a->slot;
    int kept = 0;
    if (a->machine != M_FATAL && reset_slot(s) == STATUS_OK) {
        s->owner = NULL;
        pthread_mutex_lock(&pool.lock);
        kept = pool.n < POOL_SIZE;
        if (kept) pool.items[pool.n++] = s;
        pthread_mutex_unlock(&pool.lock);
    }
    if (!kept) {
        s->owner = a; /* messages while pythonfmu frees it still reach the importer */
        LAYER.free_inner(s->inner);
        free_slot(s);
    }
    free(a->name);
    free(a);
}

/* ---------------------------------------------------------------------------------------
 * The gate: every call on an instance, against its row of the layer's table
 */

/* `x` as the shortest text that reads back as `x` (as Python's repr). */
static const char *number(char *out, size_t size, double x) {
    for (int digits = 15; digits <= 17; ++digits) {
        snprintf(out, size, "%.*g", digits, x);
        if (strtod(out, NULL) == x || x != x) break;
    }
    return out;
}

static void vrefuse(Adapter *a, int fn, const char *format, va_list args) {
    char reason[3072];
    vsnprintf(reason, sizeof reason, format, args);
    host_log(&a->host, a->name, STATUS_ERROR, "%s: %s", LAYER.rules[fn].name, reason);
    if (a->machine != M_FATAL) a->machine = LAYER.error_state;
}

int refuse(Adapter *a, int fn, const char *format, ...) {
    va_list args;
    va_start(args, format);
    vrefuse(a, fn, format, args);
    va_end(args);
    return STATUS_ERROR;
}

#define REFUSE(...)                                                                          \
    do {                                                                                     \
        refuse(a, fn, __VA_ARGS__);                                                          \
        return 0;                                                                            \
    } while (0)

/* The states of `mask`, by the standard's names, for a message. */
static const char *states_text(char *out, size_t size, unsigned mask) {
    out[0] = '\0';
    for (int m = 0; m < M_COUNT; ++m) {
        if ((mask & IN(m)) && LAYER.state_names[m] != NULL) {
            size_t n = strlen(out);
            snprintf(out + n, size - n, "%s%s", n ? ", " : "", LAYER.state_names[m]);
        }
    }
    if (out[0] == '\0') snprintf(out, size, "no state of these FMUs");
    return out;
}

static const char *variable(char *out, size_t size, unsigned vr) {
    snprintf(out, size, "value reference %u (%s, %s)", vr, names[vr] ? names[vr] : "?",
             KIND_NAMES[variables[vr].kind]);
    return out;
}

/* The values a call names: its references, the number of its values and their types. */
static int check_values(Adapter *a, int fn, const Rule *r, const Args *x) {
    char text[256];
    if (x->nvr > 0 && (x->vr == NULL || x->values == NULL))
        REFUSE("a NULL array for %zu value references", x->nvr);
    if ((r->checks & A_COUNT) && x->nvalues != x->nvr)
        REFUSE("%zu values for %zu value references (every variable of this FMU is a scalar: "
               "nValues must equal nValueReferences)", x->nvalues, x->nvr);
    unsigned writable = r->access == SETS ? LAYER.settable[a->machine] : ~0u;
    for (size_t i = 0; i < x->nvr; ++i) {
        unsigned vr = x->vr[i];
        if (vr >= N_VARIABLES) REFUSE("value reference %u is not a variable of this FMU", vr);
        if (variables[vr].type != r->type)
            REFUSE("%s is not of the type this function %s", variable(text, sizeof text, vr),
                   r->access == SETS ? "sets" : "gets");
        if (!(writable & KIND(variables[vr].kind)))
            REFUSE("%s cannot be set in %s (FMI: a set is allowed there only for %s)",
                   variable(text, sizeof text, vr), LAYER.state_names[a->machine],
                   LAYER.settable[a->machine] == 0 ? "no variable" :
                   LAYER.settable[a->machine] & KIND(K_FIXED) ?
                   (LAYER.settable[a->machine] & KIND(K_INPUT) ? "parameters and inputs"
                                                              : "parameters") :
                   "inputs and tunable parameters");
    }
    if (r->checks & A_STRINGS) {
        const char *const *strings = x->values;
        for (size_t i = 0; i < x->nvr; ++i)
            if (strings[i] == NULL) REFUSE("value %zu is NULL", i);
    }
    return 1;
}

/* The texts of the numbers are made only for a refusal: this is the hot path of DoStep. */
static int check_step(Adapter *a, int fn, const Args *x) {
    char t[32], h[32], now[32], end[32], stop[32];
#define T_TEXT number(t, sizeof t, x->time)
#define H_TEXT number(h, sizeof h, x->step)
    if (!isfinite(x->time))
        REFUSE("currentCommunicationPoint = %s: it must be a finite number; nothing advanced",
               T_TEXT);
    if (!(isfinite(x->step) && x->step > 0.0))
        REFUSE("communicationStepSize = %s: it must be a finite number > 0; nothing advanced",
               H_TEXT);
    if (fabs(x->time - a->time) > TIME_ROUND_OFF * fmax(1.0, fabs(a->time)))
        REFUSE("from currentCommunicationPoint = %s s, but the FMU is at t = %s s; nothing "
               "advanced", T_TEXT, number(now, sizeof now, a->time));
    double to = x->time + x->step;
    if (!isfinite(to))
        REFUSE("to t = %s + %s s, which is not finite; nothing advanced", T_TEXT, H_TEXT);
    if (a->stop_defined && to > a->stop + TIME_ROUND_OFF * fmax(1.0, fabs(a->stop)))
        REFUSE("to t = %s s, past the stopTime %s s the importer declared; nothing advanced",
               number(end, sizeof end, to), number(stop, sizeof stop, a->stop));
#undef T_TEXT
#undef H_TEXT
    return 1;
}

static int check_experiment(Adapter *a, int fn, const Args *x) {
    char v[32], w[32];
    if (!isfinite(x->start))
        REFUSE("startTime = %s: it must be a finite number", number(v, sizeof v, x->start));
    if (x->tolerance_defined && !(isfinite(x->tolerance) && x->tolerance > 0.0))
        REFUSE("tolerance = %s: it must be a finite number > 0 when it is defined",
               number(v, sizeof v, x->tolerance));
    if (x->stop_defined && !(isfinite(x->stop) && x->stop >= x->start))
        REFUSE("stopTime = %s: it must be a finite number >= startTime (%s) when it is defined",
               number(v, sizeof v, x->stop), number(w, sizeof w, x->start));
    return 1;
}

static int check_args(Adapter *a, int fn, const Rule *r, const Args *x) {
    if (r->checks & A_OUT)
        for (int i = 0; i < x->nout; ++i)
            if (x->out[i] == NULL) REFUSE("a NULL pointer where the call writes its answer");
    if ((r->checks & A_VALUES) && !check_values(a, fn, r, x)) return 0;
    if ((r->checks & A_STEP) && !check_step(a, fn, x)) return 0;
    if ((r->checks & A_EXPERIMENT) && !check_experiment(a, fn, x)) return 0;
    if (r->checks & A_CATEGORIES) {
        if (x->ncategories > 0 && x->categories == NULL)
            REFUSE("a NULL array for %zu log categories", x->ncategories);
        for (size_t i = 0; i < x->ncategories; ++i)
            if (x->categories[i] == NULL) REFUSE("log category %zu is NULL", i);
    }
    return 1;
}

Adapter *gate(void *c, int fn, const Args *args) {
    const Rule *r = &LAYER.rules[fn];
    Adapter *a = find(c, r->name, 0);
    if (a == NULL) return NULL;
    if (a->machine == M_FATAL) {
        host_log(&a->host, a->name, STATUS_ERROR,
                 "%s: the instance failed fatally before; only %s is accepted", r->name,
                 LAYER.free_instance);
        return NULL;
    }
    a->refused = 0;
    if (r->unsupported != NULL) {
        refuse(a, fn, "not provided by this FMU: %s", r->unsupported);
        return NULL;
    }
    if (!(r->states & IN(a->machine))) {
        char allowed[512];
        refuse(a, fn, "called in %s; the standard allows it only in %s",
               LAYER.state_names[a->machine], states_text(allowed, sizeof allowed, r->states));
        return NULL;
    }
    if (args != NULL) {
        if (!check_args(a, fn, r, args)) return NULL;
        if (r->checks & (A_STEP | A_EXPERIMENT)) a->pending = *args;
    }
    return a;
}

int finish(Adapter *a, int fn, int status) {
    const Rule *r = &LAYER.rules[fn];
    if (status < STATUS_OK || status > STATUS_FATAL) status = STATUS_ERROR; /* e.g. Pending */
    if (a->refused && status < STATUS_ERROR) status = STATUS_ERROR;
    if (status == STATUS_FATAL) { /* FMI: every instance of the FMU is corrupted */
        pthread_mutex_lock(&live.lock);
        for (size_t i = 0; i < MAX_INSTANCES; ++i)
            if (live.items[i] != NULL) live.items[i]->machine = M_FATAL;
        pthread_mutex_unlock(&live.lock);
        a->machine = M_FATAL;
    } else if (status == STATUS_ERROR) {
        if (a->machine != M_FATAL) a->machine = LAYER.error_state;
    } else if (status == STATUS_DISCARD) {
        if (r->discarded != KEEP) a->machine = r->discarded;
    } else {
        if (r->checks & A_STEP) a->time = a->pending.time + a->pending.step;
        if (r->checks & A_EXPERIMENT) {
            a->start = a->time = a->pending.start;
            a->stop_defined = a->pending.stop_defined;
            a->stop = a->pending.stop;
        }
        if (r->next == M_INSTANTIATED) { /* Reset: as if just instantiated */
            a->start = a->time = a->stop = 0.0;
            a->stop_defined = 0;
        }
        if (r->next != KEEP) a->machine = r->next;
    }
    return status;
}

/* ---------------------------------------------------------------------------------------
 * FMU states. pythonfmu's state is a Python object behind a raw pointer (a garbage pointer
 * crashes it) and its serialisation copies as many bytes as the importer's buffer holds, so
 * its states never leave the adapter: a state the importer gets is a handle of a copy of
 * the serialised bytes the adapter keeps, behind a header of its own (the magic, a format
 * number, the length, the state machine's state and time, the FMU's GUID, a checksum), and
 * setting it deserialises them into pythonfmu for the moment of the call. Deserialised bytes
 * are checked against that header before pythonfmu sees them.
 */

#define STATE_MAGIC "MRISEST\x01"
#define STATE_FORMAT 1
typedef struct StateHeader {
    char magic[8];
    uint32_t format, machine;
    uint64_t size; /* header and payload */
    double time, start, stop;
    uint32_t stop_defined, reserved;
    char guid[64];
    uint64_t checksum; /* FNV-1a 64 of the whole state, this field zero */
} StateHeader;
_Static_assert(sizeof MRISE_GUID <= sizeof ((StateHeader *)0)->guid, "GUID too long");

typedef struct Snapshot {
    Adapter *owner; /* NULL: the slot is free */
    unsigned generation;
    char *bytes;
    size_t size;
} Snapshot;

static struct {
    Snapshot *items;
    size_t capacity, next, count;
    pthread_mutex_t lock;
} states = {.lock = PTHREAD_MUTEX_INITIALIZER};

static uint64_t fnv1a(const char *bytes, size_t n, uint64_t h) {
    for (size_t i = 0; i < n; ++i) h = (h ^ (unsigned char)bytes[i]) * 1099511628211ull;
    return h;
}

static uint64_t checksum(const char *state, size_t size) {
    StateHeader zero;
    memcpy(&zero, state, sizeof zero);
    zero.checksum = 0;
    uint64_t h = fnv1a((const char *)&zero, sizeof zero, 14695981039346656037ull);
    return fnv1a(state + sizeof zero, size - sizeof zero, h);
}

/* A new handle for `bytes` (taken over), owned by `a`; NULL when the table is full. */
static void *add_state(Adapter *a, char *bytes, size_t size) {
    void *handle = NULL;
    pthread_mutex_lock(&states.lock);
    if (states.count == states.capacity && states.capacity < MAX_STATES) {
        size_t grown = states.capacity ? 2 * states.capacity : 64;
        Snapshot *items = realloc(states.items, grown * sizeof *items);
        if (items != NULL) {
            memset(items + states.capacity, 0, (grown - states.capacity) * sizeof *items);
            states.next = states.capacity;
            states.items = items;
            states.capacity = grown;
        }
    }
    for (size_t k = 0; k < states.capacity; ++k) {
        size_t i = (states.next + k) % states.capacity;
        Snapshot *s = &states.items[i];
        if (s->owner == NULL) {
            s->owner = a, s->bytes = bytes, s->size = size;
            s->generation = next_generation(s->generation);
            states.next = (i + 1) % states.capacity;
            states.count++;
            handle = handle_of(STATE_TAG, i, s->generation);
            break;
        }
    }
    pthread_mutex_unlock(&states.lock);
    return handle;
}

/* The slot of `handle` if it is a live state of `a` (call with states.lock held); else
   NULL and why not. */
static Snapshot *snapshot(Adapter *a, void *handle, const char **why) {
    size_t i;
    unsigned g;
    if (handle == NULL) {
        *why = "NULL is not an FMU state";
    } else if (decode(handle, INSTANCE_TAG, &i, &g)) {
        *why = "an instance of this FMU, not an FMU state";
    } else if (!decode(handle, STATE_TAG, &i, &g)) {
        *why = "not an FMU state of this FMU (another FMU's, another copy's of this FMU, or "
               "none)";
    } else if (i >= states.capacity || states.items[i].owner == NULL
               || states.items[i].generation != g) {
        *why = "an FMU state of this FMU that was freed already";
    } else if (states.items[i].owner != a) {
        *why = "an FMU state of another instance (a state belongs to the instance that got "
               "it; deserialise its bytes to move it)";
    } else {
        return &states.items[i];
    }
    return NULL;
}

static void free_states_of(Adapter *a) {
    pthread_mutex_lock(&states.lock);
    for (size_t i = 0; i < states.capacity && states.count > 0; ++i) {
        if (states.items[i].owner == a) {
            free(states.items[i].bytes);
            states.items[i].owner = NULL;
            states.items[i].bytes = NULL;
            states.count--;
        }
    }
    pthread_mutex_unlock(&states.lock);
}

/* pythonfmu's state of `a` now, serialised behind our header: the bytes (malloc'ed) and
   their number, or NULL (and the status). */
static char *take_state(Adapter *a, size_t *size, int *status) {
    void *inner = a->slot->inner, *py = NULL;
    size_t n = 0;
    char *bytes = NULL;
    *status = LAYER.get_state(inner, &py);
    if (*status > STATUS_WARNING || a->refused || py == NULL) return NULL;
    *status = LAYER.state_size(inner, py, &n);
    if (*status <= STATUS_WARNING && !a->refused
        && (bytes = malloc(sizeof(StateHeader) + n)) != NULL) {
        *status = LAYER.serialize(inner, py, bytes + sizeof(StateHeader), n);
    }
    int freed = LAYER.free_state(inner, &py);
    if (bytes == NULL || *status > STATUS_WARNING || a->refused || freed > STATUS_WARNING) {
        if (*status <= STATUS_WARNING) *status = bytes == NULL ? STATUS_ERROR : freed;
        free(bytes);
        return NULL;
    }
    StateHeader h = {.format = STATE_FORMAT, .machine = (uint32_t)a->machine,
                     .size = sizeof h + n, .time = a->time, .start = a->start,
                     .stop = a->stop, .stop_defined = (uint32_t)a->stop_defined};
    memcpy(h.magic, STATE_MAGIC, sizeof h.magic);
    snprintf(h.guid, sizeof h.guid, "%s", MRISE_GUID);
    memcpy(bytes, &h, sizeof h);
    h.checksum = checksum(bytes, sizeof h + n);
    memcpy(bytes, &h, sizeof h);
    *size = sizeof h + n;
    return bytes;
}

int state_get(void *c, int fn, void **state) {
    Args args = {.out = {state}, .nout = 1};
    Adapter *a = gate(c, fn, &args);
    if (a == NULL) return STATUS_ERROR;
    const char *why = NULL;
    if (*state != NULL) { /* FMI: a state got before, to be overwritten */
        pthread_mutex_lock(&states.lock);
        Snapshot *s = snapshot(a, *state, &why);
        pthread_mutex_unlock(&states.lock);
        if (s == NULL)
            return refuse(a, fn, "*FMUstate is %s; pass NULL for a new state, or a state got "
                          "before to overwrite", why);
    }
    size_t size = 0;
    int status;
    char *bytes = take_state(a, &size, &status);
    if (bytes == NULL) return finish(a, fn, status > STATUS_WARNING ? status : STATUS_ERROR);
    if (*state != NULL) {
        pthread_mutex_lock(&states.lock);
        Snapshot *s = snapshot(a, *state, &why);
        if (s != NULL) {
            free(s->bytes);
            s->bytes = bytes, s->size = size;
            bytes = NULL;
        }
        pthread_mutex_unlock(&states.lock);
        if (s == NULL) {
            free(bytes);
            return refuse(a, fn, "*FMUstate is %s", why);
        }
    } else if ((*state = add_state(a, bytes, size)) == NULL) {
        free(bytes);
        return refuse(a, fn, "more than %d FMU states live: free some (FreeFMUstate)",
                      MAX_STATES);
    }
    return finish(a, fn, status);
}

/* A copy of the bytes of live state `state` of `a`, or NULL (and why). */
static char *copy_state(Adapter *a, void *state, size_t *size, const char **why) {
    char *copy = NULL;
    pthread_mutex_lock(&states.lock);
    Snapshot *s = snapshot(a, state, why);
    if (s != NULL && (copy = malloc(s->size)) != NULL) {
        memcpy(copy, s->bytes, s->size);
        *size = s->size;
    } else if (s != NULL) {
        *why = "too large to copy (out of memory)";
    }
    pthread_mutex_unlock(&states.lock);
    return copy;
}

int state_set(void *c, int fn, void *state) {
    Adapter *a = gate(c, fn, NULL);
    if (a == NULL) return STATUS_ERROR;
    const char *why = NULL;
    size_t size = 0;
    char *bytes = copy_state(a, state, &size, &why);
    if (bytes == NULL) return refuse(a, fn, "%p is %s; nothing changed", state, why);
    StateHeader h;
    memcpy(&h, bytes, sizeof h);
    if (h.machine == M_ERROR) {
        free(bytes);
        return refuse(a, fn, "the state was got in the error state: only a state got before "
                      "the error can restart the simulation (FMI 2.0.4, sec. 2.1.3)");
    }
    void *py = NULL;
    void *inner = a->slot->inner;
    int status = LAYER.deserialize(inner, bytes + sizeof h, size - sizeof h, &py);
    if (status <= STATUS_WARNING && !a->refused && py != NULL) {
        status = LAYER.set_state(inner, py);
        int freed = LAYER.free_state(inner, &py);
        if (freed > status) status = freed;
    } else if (status <= STATUS_WARNING) {
        status = STATUS_ERROR;
    }
    free(bytes);
    status = finish(a, fn, status);
    if (status <= STATUS_WARNING) {
        a->machine = (Machine)h.machine;
        a->time = h.time, a->start = h.start, a->stop = h.stop;
        a->stop_defined = (int)h.stop_defined;
    }
    return status;
}

int state_free(void *c, int fn, void **state) {
    Adapter *a = gate(c, fn, NULL);
    if (a == NULL) return STATUS_ERROR;
    if (state == NULL || *state == NULL) return finish(a, fn, STATUS_OK); /* FMI: ignored */
    const char *why = NULL;
    char *bytes = NULL;
    pthread_mutex_lock(&states.lock);
    Snapshot *s = snapshot(a, *state, &why);
    if (s != NULL) {
        bytes = s->bytes;
        s->owner = NULL, s->bytes = NULL;
        states.count--;
    }
    pthread_mutex_unlock(&states.lock);
    if (s == NULL) return refuse(a, fn, "%p is %s; nothing freed", *state, why);
    free(bytes);
    *state = NULL;
    return finish(a, fn, STATUS_OK);
}

int state_size(void *c, int fn, void *state, size_t *size) {
    Args args = {.out = {size}, .nout = 1};
    Adapter *a = gate(c, fn, &args);
    if (a == NULL) return STATUS_ERROR;
    const char *why = NULL;
    pthread_mutex_lock(&states.lock);
    Snapshot *s = snapshot(a, state, &why);
    if (s != NULL) *size = s->size;
    pthread_mutex_unlock(&states.lock);
    if (s == NULL) return refuse(a, fn, "%p is %s", state, why);
    return finish(a, fn, STATUS_OK);
}

int state_serialize(void *c, int fn, void *state, char *bytes, size_t size) {
    Args args = {.out = {bytes}, .nout = 1};
    Adapter *a = gate(c, fn, &args);
    if (a == NULL) return STATUS_ERROR;
    const char *why = NULL;
    size_t needed = 0;
    pthread_mutex_lock(&states.lock);
    Snapshot *s = snapshot(a, state, &why);
    if (s != NULL && s->size <= size) memcpy(bytes, s->bytes, s->size);
    if (s != NULL) needed = s->size;
    pthread_mutex_unlock(&states.lock);
    if (s == NULL) return refuse(a, fn, "%p is %s", state, why);
    if (needed > size)
        return refuse(a, fn, "a buffer of %zu bytes for a state of %zu bytes "
                      "(SerializedFMUstateSize); nothing written", size, needed);
    return finish(a, fn, STATUS_OK);
}

int state_deserialize(void *c, int fn, const char *bytes, size_t size, void **state) {
    Args args = {.out = {bytes, state}, .nout = 2};
    Adapter *a = gate(c, fn, &args);
    if (a == NULL) return STATUS_ERROR;
    StateHeader h;
    if (size < sizeof h)
        return refuse(a, fn, "%zu bytes are not a serialised state of this FMU (its states "
                      "have more than %zu)", size, sizeof h);
    memcpy(&h, bytes, sizeof h);
    if (memcmp(h.magic, STATE_MAGIC, sizeof h.magic) != 0)
        return refuse(a, fn, "the bytes are not a serialised state of an mrise FMU");
    if (h.format != STATE_FORMAT)
        return refuse(a, fn, "a serialised state of format %u; this FMU reads format %d",
                      (unsigned)h.format, STATE_FORMAT);
    if (h.size < sizeof h || h.size > size)
        return refuse(a, fn, "the bytes say the state has %llu bytes, but %zu were given",
                      (unsigned long long)h.size, size);
    if (checksum(bytes, (size_t)h.size) != h.checksum)
        return refuse(a, fn, "the checksum of the bytes does not match: they were changed "
                      "after SerializeFMUstate");
    h.guid[sizeof h.guid - 1] = '\0';
    if (strcmp(h.guid, MRISE_GUID) != 0)
        return refuse(a, fn, "a state of another FMU (%s), not of this one (%s)", h.guid,
                      MRISE_GUID);
    unsigned known = IN(M_INSTANTIATED) | IN(M_INITIALIZATION) | IN(M_STEP)
                     | IN(M_STEP_FAILED) | IN(M_TERMINATED) | IN(M_ERROR);
    if (h.machine >= M_COUNT || !(known & IN(h.machine)))
        return refuse(a, fn, "the state records an unknown state of the state machine");
    char *copy = malloc((size_t)h.size);
    if (copy == NULL) return refuse(a, fn, "out of memory");
    memcpy(copy, bytes, (size_t)h.size);
    if ((*state = add_state(a, copy, (size_t)h.size)) == NULL) {
        free(copy);
        return refuse(a, fn, "more than %d FMU states live: free some (FreeFMUstate)",
                      MAX_STATES);
    }
    return finish(a, fn, STATUS_OK);
}

/* ---------------------------------------------------------------------------------------
 * The interpreter and pythonfmu's library
 */

static void (*finalize)(void); /* pythonfmu's finalizePythonInterpreter */
static char boot_error[8192]; /* why no interpreter could be had; empty when there is one */
static char load_error[8192]; /* empty when pythonfmu's library is loaded */
static pthread_once_t load_once = PTHREAD_ONCE_INIT;
static char folder[4096];     /* the FMU's folder: binaries/<platform>/.. /.. */
static char binaries[4096];   /* the folder of this library */

/* `path` of a runtime line: absolute, or relative to the FMU's folder. */
static void runtime_path(const char *path, size_t n, char *out, size_t size) {
    if (n > 0 && path[0] == '/') snprintf(out, size, "%.*s", (int)n, path);
    else snprintf(out, size, "%s/%.*s", folder, (int)n, path);
}

typedef int (*IsInitialized)(void);

/* A Python already in the process (the host's, or another FMU's). */
static int python_running(void) {
    IsInitialized running = (IsInitialized)dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    return running != NULL && running();
}

/* The file of a libpython already loaded (its symbols visible to the process) but not
   started, when it is not `ours`; NULL when there is none, or it is ours. */
static const char *foreign_python(const char *ours) {
    static char found[4096];
    void *running = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    Dl_info info;
    if (running == NULL || dladdr(running, &info) == 0) return NULL;
    const char *file = info.dli_fname != NULL && info.dli_fname[0] ? info.dli_fname
                                                                   : "the host program";
    struct stat a, b;
    if (info.dli_fname != NULL && stat(info.dli_fname, &a) == 0 && stat(ours, &b) == 0
        && a.st_dev == b.st_dev && a.st_ino == b.st_ino)
        return NULL;
    snprintf(found, sizeof found, "%s", file);
    return found;
}

#define FAIL(...)                                                                            \
    do {                                                                                     \
        snprintf(boot_error, sizeof boot_error, __VA_ARGS__);                                \
        return;                                                                              \
    } while (0)
#define PY(name, handle)                                                                     \
    __typeof__(&name) p_##name = (__typeof__(&name))dlsym(handle, #name);                    \
    if (p_##name == NULL) FAIL("%s lacks %s", libpython, #name);

/* Start the runtime's interpreter, isolated (see the header). Runs under the loader's lock. */
static void start_python(void) {
    const char *spec = MRISE_RUNTIME;
    char home[4096] = "", libpython[4096] = "", path[4096];
    char search[16][4096];
    int n_search = 0;
    for (const char *line = spec; *line;) {
        const char *end = strchr(line, '\n');
        size_t n = end ? (size_t)(end - line) : strlen(line);
        const char *space = memchr(line, ' ', n);
        if (space != NULL) {
            size_t key = (size_t)(space - line), rest = n - key - 1;
            if (key == 4 && strncmp(line, "home", 4) == 0) {
                runtime_path(space + 1, rest, home, sizeof home);
            } else if (key == 9 && strncmp(line, "libpython", 9) == 0) {
                runtime_path(space + 1, rest, libpython, sizeof libpython);
            } else if (key == 4 && strncmp(line, "path", 4) == 0 && n_search < 16) {
                runtime_path(space + 1, rest, search[n_search++], sizeof search[0]);
            } else if (key == 7 && strncmp(line, "preload", 7) == 0) {
                runtime_path(space + 1, rest, path, sizeof path);
                if (dlopen(path, RTLD_NOW | RTLD_GLOBAL) == NULL)
                    FAIL("cannot load %s: %s", path, dlerror());
            }
        }
        line += n + (end != NULL);
    }
    const char *other = foreign_python(libpython);
    if (other != NULL)
        FAIL("a libpython that is not this FMU's is loaded in this process and not started "
             "(%s, e.g. by LD_PRELOAD): the FMU's own Python (%s) cannot run beside it, two "
             "libpythons in one process crash it. This FMU starts its own Python and needs "
             "nothing set up: run the host without LD_PRELOAD", other, libpython);
    void *py = dlopen(libpython, RTLD_NOW | RTLD_GLOBAL);
    if (py == NULL) FAIL("cannot load the FMU's Python, %s: %s", libpython, dlerror());

    PY(PyPreConfig_InitIsolatedConfig, py)
    PY(Py_PreInitialize, py)
    PY(PyConfig_InitIsolatedConfig, py)
    PY(PyConfig_SetBytesString, py)
    PY(PyWideStringList_Append, py)
    PY(Py_DecodeLocale, py)
    PY(PyMem_RawFree, py)
    PY(Py_InitializeFromConfig, py)
    PY(PyConfig_Clear, py)
    PY(PyStatus_Exception, py)
    PY(PyEval_SaveThread, py)

    PyPreConfig pre;
    p_PyPreConfig_InitIsolatedConfig(&pre);
    pre.utf8_mode = 1;
    PyStatus status = p_Py_PreInitialize(&pre);
    if (p_PyStatus_Exception(status))
        FAIL("Python's pre-initialisation failed: %s", status.err_msg ? status.err_msg : "?");

    PyConfig config;
    p_PyConfig_InitIsolatedConfig(&config);
    config.install_signal_handlers = 0; /* the host's signals stay the host's */
    config.site_import = 0;
    config.user_site_directory = 0;
    config.write_bytecode = 0;           /* never write into the FMU's folder */
    config.pathconfig_warnings = 0;
    config.module_search_paths_set = 1;
    int failed = 0;
    for (int i = 0; i < n_search && !failed; ++i) {
        wchar_t *wide = p_Py_DecodeLocale(search[i], NULL);
        failed = wide == NULL || p_PyStatus_Exception(
            p_PyWideStringList_Append(&config.module_search_paths, wide));
        if (wide != NULL) p_PyMem_RawFree(wide);
    }
    /* An explicit home and executable: Python derives neither from the PATH. */
    snprintf(path, sizeof path, "%s/bin/python3", home);
    failed = failed
        || p_PyStatus_Exception(p_PyConfig_SetBytesString(&config, &config.home, home))
        || p_PyStatus_Exception(p_PyConfig_SetBytesString(&config, &config.executable, path))
        || p_PyStatus_Exception(p_PyConfig_SetBytesString(&config, &config.program_name,
                                                          path));
    if (failed) {
        p_PyConfig_Clear(&config);
        FAIL("cannot configure the FMU's Python (home %s)", home);
    }
    status = p_Py_InitializeFromConfig(&config);
    p_PyConfig_Clear(&config);
    if (p_PyStatus_Exception(status))
        FAIL("the FMU's Python (home %s) did not start: %s", home,
             status.err_msg ? status.err_msg : "?");
    p_PyEval_SaveThread(); /* pythonfmu takes the GIL per call, on any thread */
}

/* Where this library is, then a Python for the process: at load, under the loader's lock, so
   two FMUs loaded on two threads never start two interpreters. */
__attribute__((constructor)) static void on_load(void) {
    Dl_info self;
    if (dladdr((void *)&on_load, &self) == 0 || self.dli_fname == NULL) {
        snprintf(boot_error, sizeof boot_error, "cannot locate the FMU's binary folder");
        return;
    }
    snprintf(binaries, sizeof binaries, "%s", self.dli_fname);
    char *slash = strrchr(binaries, '/');
    if (slash != NULL) *slash = '\0';
    else snprintf(binaries, sizeof binaries, ".");
    char parent[sizeof binaries + 8];
    snprintf(parent, sizeof parent, "%s/../..", binaries);
    if (realpath(parent, folder) == NULL) snprintf(folder, sizeof folder, "%s", parent);
    /* Stay loaded when the importer closes this library (the pool lives here). */
    dlopen(self.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE);
    read_variables();
    if (!python_running()) start_python();
}

/* Before any static destructor of pythonfmu's library runs (atexit handlers run in the
   reverse order of their registration, and this one is registered after that library's
   constructors): pythonfmu's global state, released here once, is not released twice. */
static void before_exit(void) {
    if (finalize != NULL) finalize();
}

static char load_path[8192];

static void load(void) {
    if (boot_error[0] != '\0') {
        snprintf(load_error, sizeof load_error, "%s", boot_error);
        return;
    }
    snprintf(load_path, sizeof load_path, "%s/%s", binaries, MRISE_INNER);
    void *lib = dlopen(load_path, RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (lib == NULL) {
        snprintf(load_error, sizeof load_error, "cannot load %s: %s", load_path, dlerror());
        return;
    }
    const char *missing = LAYER.resolve(lib);
    if (missing != NULL) {
        snprintf(load_error, sizeof load_error, "%s lacks %s", load_path, missing);
        return;
    }
    *(void **)&finalize = dlsym(lib, "finalizePythonInterpreter");
    atexit(before_exit);
}

const char *load_inner(void) {
    pthread_once(&load_once, load);
    return load_error[0] != '\0' ? load_error : NULL;
}

/* ---------------------------------------------------------------------------------------
 * Messages and the resource location
 */

void relay_message(Slot *slot, int status, const char *category, const char *message) {
    Adapter *a = slot->owner;
    if (a == NULL) return; /* a pooled instance being reset */
    if (category != NULL && strcmp(category, MRISE_REFUSED) == 0) {
        a->refused = 1;
        category = "logStatusError";
    }
    /* pythonfmu is always asked to log, so that refusals are seen; the
       importer gets what it asked for, and warnings and errors always. */
    if (a->host.logger != NULL && (a->logging_on || status >= STATUS_WARNING)) {
        a->host.emit(&a->host, a->name, status, category != NULL ? category : "", message);
    }
}

static int hex(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* The folder of a file: URI ("file:///a/%C3%BC", "file:/a", "file://localhost/a"),
   percent-decoded; NULL (and `why`) for anything else. */
char *uri_folder(const char *uri, const char **why) {
    const char *path = uri;
    if (strncmp(path, "file:", 5) != 0) {
        *why = "is not a file: URI";
        return NULL;
    }
    path += 5;
    if (strncmp(path, "//", 2) == 0) {
        path += 2;
        if (strncmp(path, "localhost", 9) == 0) path += 9;
        if (*path != '/') {
            *why = "names a host other than localhost";
            return NULL;
        }
    }
    size_t n = strlen(path);
    char *out = malloc(n + 1);
    if (out == NULL) {
        *why = "cannot be decoded (out of memory)";
        return NULL;
    }
    char *o = out;
    for (size_t i = 0; i < n; ++i) {
        int hi, lo;
        if (path[i] == '%' && i + 2 < n + 1 && (hi = hex(path[i + 1])) >= 0
            && (lo = hex(path[i + 2])) >= 0) {
            *o++ = (char)(hi * 16 + lo);
            i += 2;
        } else {
            *o++ = path[i];
        }
    }
    *o = '\0';
    struct stat st;
    if (stat(out, &st) != 0 || !S_ISDIR(st.st_mode)) {
        free(out);
        *why = "is not an existing folder";
        return NULL;
    }
    return out;
}

char *existing_folder(const char *path, const char **why) {
    size_t n = strlen(path);
    while (n > 1 && path[n - 1] == '/') --n;
    char *out = strndup(path, n);
    struct stat st;
    if (out == NULL) {
        *why = "cannot be read (out of memory)";
        return NULL;
    }
    if (stat(out, &st) != 0 || !S_ISDIR(st.st_mode)) {
        free(out);
        *why = "is not an existing folder";
        return NULL;
    }
    return out;
}
