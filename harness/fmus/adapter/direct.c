/* The direct path of an mrise FMU's adapter: in step mode, the Float64 gets and sets and the
 * doStep go to the Python slave itself, without pythonfmu's per-call wrapper.
 *
 * pythonfmu's library answers every call by building Python lists of the value references
 * and values (or the call's arguments), calling the slave's method by name, asking the
 * result for attributes it does not have, and draining the slave's log queue: about 1 us per
 * call, as much as the slave's own work. The slave keeps every variable's value in one list
 * indexed by value reference (CoreSlave._values in fmu_src/mrise_slave_base.py), and in step
 * mode its get_real and set_real on Float64 variables do nothing but read and write that
 * list. So, once the gate has passed a call (the handle, the state, every value reference a
 * Float64 variable the call may read or write, the step's time and size), the adapter does
 * what pythonfmu would: the same values read or stored as the same Python floats, the same
 * do_step(t, h) call, the messages it logged relayed in order. Anything else (another
 * state, another type, FMI 3.0's time variable, a slave that handed over nothing, a Python
 * error on the way) takes pythonfmu's path.
 *
 * The hand-over: each new slave leaves a weak reference to itself in its base module's
 * ADAPTER_HANDOFF under its thread's id, and `bind` takes it on that thread right after
 * pythonfmu's instantiation or reset (each of which creates a new slave object) returns.
 *
 * Python is reached through functions of the stable ABI only, looked up in the process at
 * run time (in a Python host the FMU runs on the host's interpreter, whatever its version):
 * no macro that knows an object's layout.
 *
 * Compiled with the core and a layer, and MRISE_BASE: the name of the FMU's slave base
 * module (harness.fmus.versions.bundle_names).
 */
#define _GNU_SOURCE
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>

#include "core.h"

/* Python's functions; `ready` once every one was found. */
static struct {
    int ready;
    __typeof__(&PyGILState_Ensure) gil_ensure;
    __typeof__(&PyGILState_Release) gil_release;
    __typeof__(&PyImport_ImportModule) import;
    __typeof__(&PyObject_GetAttrString) getattr;
    __typeof__(&PyDict_GetItemWithError) dict_get;
    __typeof__(&PyDict_DelItem) dict_del;
    __typeof__(&PyLong_FromUnsignedLong) from_ulong;
    __typeof__(&PyLong_AsLong) as_long;
    __typeof__(&PyThread_get_thread_ident) thread_id;
    __typeof__(&PyObject_CallObject) call;
    __typeof__(&PyObject_CallFunctionObjArgs) call_args;
    __typeof__(&PyObject_IsTrue) is_true;
    __typeof__(&PyObject_Str) str;
    __typeof__(&PyUnicode_AsUTF8AndSize) utf8;
    __typeof__(&PyList_Size) list_size;
    __typeof__(&PyList_GetItem) list_get;
    __typeof__(&PyList_SetItem) list_set;
    __typeof__(&PyList_SetSlice) list_set_slice;
    __typeof__(&PyList_Type) list_type;
    PyObject *none; /* Py_None: a macro of the object's symbol, which no library may link */
    __typeof__(&PyObject_IsInstance) is_instance;
    __typeof__(&PyFloat_AsDouble) as_double;
    __typeof__(&PyFloat_FromDouble) from_double;
    __typeof__(&PyErr_Occurred) err_occurred;
    __typeof__(&PyErr_Fetch) err_fetch;
    __typeof__(&PyErr_Clear) err_clear;
    __typeof__(&Py_DecRef) decref;
    __typeof__(&Py_IsInitialized) initialized;
} py;
static pthread_once_t py_once = PTHREAD_ONCE_INIT;

static void find_python(void) {
#define FIND(field, symbol)                                                                  \
    if ((*(void **)&py.field = dlsym(RTLD_DEFAULT, #symbol)) == NULL) return;
    FIND(gil_ensure, PyGILState_Ensure)
    FIND(gil_release, PyGILState_Release)
    FIND(import, PyImport_ImportModule)
    FIND(getattr, PyObject_GetAttrString)
    FIND(dict_get, PyDict_GetItemWithError)
    FIND(dict_del, PyDict_DelItem)
    FIND(from_ulong, PyLong_FromUnsignedLong)
    FIND(as_long, PyLong_AsLong)
    FIND(thread_id, PyThread_get_thread_ident)
    FIND(call, PyObject_CallObject)
    FIND(call_args, PyObject_CallFunctionObjArgs)
    FIND(is_true, PyObject_IsTrue)
    FIND(str, PyObject_Str)
    FIND(utf8, PyUnicode_AsUTF8AndSize)
    FIND(list_size, PyList_Size)
    FIND(list_get, PyList_GetItem)
    FIND(list_set, PyList_SetItem)
    FIND(list_set_slice, PyList_SetSlice)
    FIND(list_type, PyList_Type)
    FIND(none, _Py_NoneStruct)
    FIND(is_instance, PyObject_IsInstance)
    FIND(as_double, PyFloat_AsDouble)
    FIND(from_double, PyFloat_FromDouble)
    FIND(err_occurred, PyErr_Occurred)
    FIND(err_fetch, PyErr_Fetch)
    FIND(err_clear, PyErr_Clear)
    FIND(decref, Py_DecRef)
    FIND(initialized, Py_IsInitialized)
#undef FIND
    py.ready = 1;
}

/* Python can be called: found, and running (not yet, or no longer, finalised). */
static int python_ready(void) {
    pthread_once(&py_once, find_python);
    return py.ready && py.initialized();
}

static void drop(struct Direct *d) {
    void **all[] = {&d->values, &d->do_step, &d->log_queue};
    for (size_t i = 0; i < sizeof all / sizeof *all; ++i) {
        if (*all[i] != NULL) py.decref(*all[i]);
        *all[i] = NULL;
    }
}

static PyObject *a_list(PyObject *o) {
    if (o != NULL && py.is_instance(o, (PyObject *)py.list_type) != 1) {
        py.decref(o);
        return NULL;
    }
    return o;
}

/* What the slave this thread just created handed over; all NULL when anything is amiss. */
static void take_handoff(struct Direct *d) {
    PyObject *module = py.import(MRISE_BASE);
    PyObject *handoff = module != NULL ? py.getattr(module, "ADAPTER_HANDOFF") : NULL;
    PyObject *key = handoff != NULL ? py.from_ulong(py.thread_id()) : NULL;
    PyObject *ref = key != NULL ? py.dict_get(handoff, key) : NULL; /* borrowed */
    PyObject *slave = ref != NULL ? py.call(ref, NULL) : NULL;      /* a weak reference */
    if (ref != NULL) py.dict_del(handoff, key);
    if (slave != NULL) {
        d->values = a_list(py.getattr(slave, "_values"));
        d->do_step = py.getattr(slave, "do_step");
        d->log_queue = a_list(py.getattr(slave, "log_queue"));
        if (d->values == NULL || d->do_step == NULL || d->log_queue == NULL) drop(d);
    }
    PyObject *done[] = {slave, key, handoff, module};
    for (size_t i = 0; i < sizeof done / sizeof *done; ++i)
        if (done[i] != NULL) py.decref(done[i]);
}

void bind(Slot *s) {
    if (!python_ready()) return;
    PyGILState_STATE gil = py.gil_ensure();
    drop(&s->direct);
    if (s->inner != NULL) take_handoff(&s->direct);
    if (py.err_occurred()) py.err_clear();
    py.gil_release(gil);
}

void unbind(Slot *s) {
    if (s->direct.values == NULL || !python_ready()) return;
    PyGILState_STATE gil = py.gil_ensure();
    drop(&s->direct);
    py.gil_release(gil);
}

/* Every vr one the list holds and the slave's fast path serves: a Float64 variable other
   than FMI 3.0's time (after the list's end), for a set an input. */
static int served(PyObject *values, const unsigned *vr, size_t n, int set) {
    Py_ssize_t size = py.list_size(values);
    for (size_t i = 0; i < n; ++i) {
        if ((Py_ssize_t)vr[i] >= size || vr[i] >= n_variables()) return 0;
        Variable v = variable_of(vr[i]);
        if (v.type != T_FLOAT64 || v.kind == K_INDEPENDENT || (set && v.kind != K_INPUT))
            return 0;
    }
    return 1;
}

int direct_get(Adapter *a, const unsigned *vr, size_t n, double *out) {
    PyObject *values = a->slot->direct.values;
    if (values == NULL || a->machine != M_STEP) return 0;
    PyGILState_STATE gil = py.gil_ensure();
    int done = served(values, vr, n, 0);
    for (size_t i = 0; done && i < n; ++i) {
        out[i] = py.as_double(py.list_get(values, (Py_ssize_t)vr[i]));
        if (out[i] == -1.0 && py.err_occurred()) py.err_clear(), done = 0;
    }
    py.gil_release(gil);
    return done;
}

#define MAX_DIRECT 256 /* values per set call on this path; more take pythonfmu's */

int direct_set(Adapter *a, const unsigned *vr, size_t n, const double *v) {
    PyObject *values = a->slot->direct.values;
    if (values == NULL || a->machine != M_STEP || n > MAX_DIRECT) return 0;
    PyGILState_STATE gil = py.gil_ensure();
    int done = served(values, vr, n, 1);
    PyObject *made[MAX_DIRECT];
    size_t k = 0;
    for (; done && k < n; ++k) /* every float first: a set is all or nothing */
        if ((made[k] = py.from_double(v[k])) == NULL) done = 0;
    if (done) {
        for (size_t i = 0; i < n; ++i) py.list_set(values, (Py_ssize_t)vr[i], made[i]);
    } else {
        for (size_t i = 0; i + 1 < k; ++i) py.decref(made[i]);
        if (py.err_occurred()) py.err_clear();
    }
    py.gil_release(gil);
    return done;
}

/* `o`'s text as UTF-8 into `out` (str(o); None and failures as ""). */
static const char *text_of(PyObject *o, char *out, size_t size) {
    out[0] = '\0';
    PyObject *s = o != NULL ? py.str(o) : NULL;
    const char *utf8 = s != NULL ? py.utf8(s, NULL) : NULL;
    if (utf8 != NULL) snprintf(out, size, "%s", utf8);
    if (s != NULL) py.decref(s);
    if (py.err_occurred()) py.err_clear();
    return out;
}

/* The messages the slave logged, to the importer in order (as pythonfmu's drain of the
   queue after each call: status, category, text), and the queue emptied. */
static void relay_queue(Slot *s) {
    PyObject *queue = s->direct.log_queue;
    Py_ssize_t n = py.list_size(queue);
    for (Py_ssize_t i = 0; i < n; ++i) {
        PyObject *m = py.list_get(queue, i);
        PyObject *status = py.getattr(m, "status"), *category = py.getattr(m, "category");
        PyObject *msg = py.getattr(m, "msg");
        long level = status != NULL ? py.as_long(status) : STATUS_ERROR;
        char category_text[256], message[8192];
        int none = category == NULL || category == py.none;
        text_of(none ? NULL : category, category_text, sizeof category_text);
        text_of(msg, message, sizeof message);
        if (py.err_occurred()) py.err_clear(), level = STATUS_ERROR;
        relay_message(s, (int)level, none ? NULL : category_text, message);
        PyObject *done[] = {status, category, msg};
        for (size_t k = 0; k < 3; ++k)
            if (done[k] != NULL) py.decref(done[k]);
    }
    if (n > 0) py.list_set_slice(queue, 0, n, NULL);
}

int direct_step(Adapter *a, double t, double h) {
    Slot *s = a->slot;
    if (s->direct.do_step == NULL || a->machine != M_STEP) return -1;
    PyGILState_STATE gil = py.gil_ensure();
    PyObject *time = py.from_double(t), *step = py.from_double(h);
    PyObject *result = time != NULL && step != NULL
                           ? py.call_args(s->direct.do_step, time, step, NULL) : NULL;
    int status = STATUS_OK;
    if (result == NULL) {
        /* pythonfmu answers an exception out of do_step with Fatal (the slave catches every
           Exception, so this is a BaseException or no memory): the same, with its text. */
        PyObject *type = NULL, *value = NULL, *trace = NULL;
        py.err_fetch(&type, &value, &trace);
        char text[1024];
        text_of(value != NULL ? value : type, text, sizeof text);
        PyObject *done[] = {type, value, trace};
        for (size_t k = 0; k < 3; ++k)
            if (done[k] != NULL) py.decref(done[k]);
        relay_queue(s);
        relay_message(s, STATUS_FATAL, "logStatusFatal", text);
        status = STATUS_FATAL;
    } else {
        int ok = py.is_true(result);
        py.decref(result);
        status = ok == 1 ? STATUS_OK : STATUS_DISCARD;
        relay_queue(s);
    }
    if (time != NULL) py.decref(time);
    if (step != NULL) py.decref(step);
    if (py.err_occurred()) py.err_clear();
    py.gil_release(gil);
    return status;
}
