/* flexfmu FMI 2.0 status shim (Linux x86_64), built by flexfmu/fmi/shim.py.

   Why: pythonfmu 0.7 (cppfmu) only returns fmi2OK, fmi2Discard (do_step returned False) or
   fmi2Fatal (a Python exception, whose clean-up path also releases the instance's Python
   objects twice and crashes the host later).  So the flexfmu slaves never raise: they log
   the reason at fmi2Error / fmi2Discard and return normally.  This library is the FMU's
   binaries/linux64/<modelIdentifier>.so; it loads pythonfmu's library, kept beside it as
   <modelIdentifier>_pythonfmu.so, forwards every FMI function to it, and returns
   max(inner status, worst status logged during the call) when that logged status is
   fmi2Discard or worse (a logged warning never changes the status).  With the environment
   variable FLEXFMU_STATUS_SHIM=off at fmi2Instantiate the statuses stay pythonfmu's (for
   hosts that cannot take an fmi2Error from fmi2ExitInitializationMode: libcosimpy 0.0.6
   aborts the process).

   The calling sequence (FMI 2.0.x co-simulation state machine, section 4.2.4; pythonfmu
   checks none of it): the shim keeps each instance's state (Instantiated, Initialization
   Mode, Step Complete, Step Failed, Terminated, Error) and refuses a call that the standard
   does not allow in that state with fmi2Error and a message naming the call and the state;
   a refused call changes nothing.  fmi2Instantiate refuses (NULL, with a logged message) a
   GUID that is not the one of the FMU's modelDescription.xml, model exchange, and a NULL
   name or resource location.  A serialized FMU state is checked before pythonfmu sees it:
   its header (written by the flexfmu slaves, flexfmu/fmi/slavebase.py) must name this FMU's
   GUID, and its length and CRC-32 must match (another model's, a truncated or a corrupted
   state is refused at fmi2DeSerializeFMUstate).  An in-memory state of another model is
   refused by the slave at fmi2SetFMUstate.  Calls on a freed instance are refused: a freed
   instance's shell is kept (the last 256 of them), so the pointer stays valid.

   Logging: cppfmu drops every message when loggingOn is false or the category is not
   enabled, so the shim would not see the error.  The inner instance therefore always runs
   with loggingOn = true and all categories, and the shim applies the host's loggingOn and
   categories (fmi2SetDebugLogging) itself to messages below fmi2Discard; discard, error
   and fatal messages reach the host whatever loggingOn was at instantiation (they explain
   a non-OK return) until the host calls fmi2SetDebugLogging(fmi2False).  Messages are
   forwarded unchanged (cppfmu passes no printf arguments).

   After the inner library returned fmi2Fatal (a Python exception: cppfmu has then already
   released the instance's Python objects), the instance is refused every further call and
   fmi2FreeInstance leaks it instead of freeing it a second time, so the host survives.

   The inner library is never unloaded (it embeds a Python interpreter), and it has a
   use-after-free at process exit: its global std::shared_ptr<PyState> is destroyed by its
   static destructor (an exit handler), and then its ELF destructor (onLibraryUnload, run
   later by _dl_fini) assigns nullptr to the destroyed pointer, which decrements and may
   delete the freed control block again (heap corruption: "corrupted double-linked list",
   SIGABRT at exit, in about 1 of 10 processes that loaded several FMUs).  The shim
   registers an exit handler right after loading it, which therefore runs before those
   static destructors, and calls the inner finalizePythonInterpreter() (pyState = nullptr)
   while the pointer is alive; the destructors then find it empty.  The shim pins itself
   (RTLD_NODELETE) so that its handler outlives the host's dlclose. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* FMI 2.0 types (fmi2TypesPlatform.h / fmi2FunctionTypes.h), written out to need no headers */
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
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal } fmi2Status;
typedef int fmi2Type;
typedef int fmi2StatusKind;
#define fmi2True 1
#define fmi2CoSimulation 1

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);
typedef struct {
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocateMemory;
    fmi2CallbackFreeMemory freeMemory;
    fmi2StepFinished stepFinished;
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define EXPORT __attribute__((visibility("default")))

/* the exported functions (also the types of the inner library's functions) */
EXPORT const char *fmi2GetTypesPlatform(void);
EXPORT const char *fmi2GetVersion(void);
EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component, fmi2Boolean, size_t, const fmi2String[]);
EXPORT fmi2Component fmi2Instantiate(fmi2String, fmi2Type, fmi2String, fmi2String, const fmi2CallbackFunctions *,
                                     fmi2Boolean, fmi2Boolean);
EXPORT void fmi2FreeInstance(fmi2Component);
EXPORT fmi2Status fmi2SetupExperiment(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component);
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component);
EXPORT fmi2Status fmi2Terminate(fmi2Component);
EXPORT fmi2Status fmi2Reset(fmi2Component);
EXPORT fmi2Status fmi2GetReal(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);
EXPORT fmi2Status fmi2GetInteger(fmi2Component, const fmi2ValueReference[], size_t, fmi2Integer[]);
EXPORT fmi2Status fmi2GetBoolean(fmi2Component, const fmi2ValueReference[], size_t, fmi2Boolean[]);
EXPORT fmi2Status fmi2GetString(fmi2Component, const fmi2ValueReference[], size_t, fmi2String[]);
EXPORT fmi2Status fmi2SetReal(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Real[]);
EXPORT fmi2Status fmi2SetInteger(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Integer[]);
EXPORT fmi2Status fmi2SetBoolean(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Boolean[]);
EXPORT fmi2Status fmi2SetString(fmi2Component, const fmi2ValueReference[], size_t, const fmi2String[]);
EXPORT fmi2Status fmi2GetFMUstate(fmi2Component, fmi2FMUstate *);
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component, fmi2FMUstate);
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component, fmi2FMUstate *);
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component, fmi2FMUstate, size_t *);
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component, fmi2FMUstate, fmi2Byte[], size_t);
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component, const fmi2Byte[], size_t, fmi2FMUstate *);
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component, const fmi2ValueReference[], size_t,
                                               const fmi2ValueReference[], size_t, const fmi2Real[], fmi2Real[]);
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Integer[],
                                              const fmi2Real[]);
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Integer[],
                                               fmi2Real[]);
EXPORT fmi2Status fmi2DoStep(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
EXPORT fmi2Status fmi2CancelStep(fmi2Component);
EXPORT fmi2Status fmi2GetStatus(fmi2Component, const fmi2StatusKind, fmi2Status *);
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component, const fmi2StatusKind, fmi2Real *);
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component, const fmi2StatusKind, fmi2Integer *);
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component, const fmi2StatusKind, fmi2Boolean *);
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component, const fmi2StatusKind, fmi2String *);

#define FMI2_FUNCTIONS(X) \
    X(fmi2GetTypesPlatform) X(fmi2GetVersion) X(fmi2SetDebugLogging) X(fmi2Instantiate) X(fmi2FreeInstance) \
    X(fmi2SetupExperiment) X(fmi2EnterInitializationMode) X(fmi2ExitInitializationMode) X(fmi2Terminate) \
    X(fmi2Reset) X(fmi2GetReal) X(fmi2GetInteger) X(fmi2GetBoolean) X(fmi2GetString) X(fmi2SetReal) \
    X(fmi2SetInteger) X(fmi2SetBoolean) X(fmi2SetString) X(fmi2GetFMUstate) X(fmi2SetFMUstate) \
    X(fmi2FreeFMUstate) X(fmi2SerializedFMUstateSize) X(fmi2SerializeFMUstate) X(fmi2DeSerializeFMUstate) \
    X(fmi2GetDirectionalDerivative) X(fmi2SetRealInputDerivatives) X(fmi2GetRealOutputDerivatives) \
    X(fmi2DoStep) X(fmi2CancelStep) X(fmi2GetStatus) X(fmi2GetRealStatus) X(fmi2GetIntegerStatus) \
    X(fmi2GetBooleanStatus) X(fmi2GetStringStatus)

/* the inner (pythonfmu) library's functions */
static struct {
#define MEMBER(name) __typeof__(name) *name;
    FMI2_FUNCTIONS(MEMBER)
#undef MEMBER
} inner;
static void *inner_handle;
static void (*inner_finalize)(void);   /* pythonfmu's finalizePythonInterpreter (pyState = nullptr) */
static char load_error[4352];
static char shim_path[4096];           /* this library's path: <fmu>/binaries/linux64/<modelIdentifier>.so */
static pthread_mutex_t load_lock = PTHREAD_MUTEX_INITIALIZER;

/* At process exit, before the inner library's static destructors (registered earlier, run
   later): release its PyState while the shared_ptr is alive (see the comment at the top). */
static void release_inner_at_exit(void) {
    if (inner_finalize) inner_finalize();
    inner_finalize = NULL;
}

/* dlopen <this library's path without .so>_pythonfmu.so; RTLD_DEEPBIND: the inner library
   binds its own fmi2* symbols, not ours */
static int load_inner(void) {
    Dl_info info;
    char path[4096];
    size_t n;
    void *h;
    pthread_mutex_lock(&load_lock);
    if (inner_handle) goto done;
    load_error[0] = '\0';
    if (!dladdr((void *)&load_inner, &info) || !info.dli_fname) {
        snprintf(load_error, sizeof load_error, "flexfmu status shim: dladdr cannot find the shim's own path");
        goto done;
    }
    n = strlen(info.dli_fname);
    if (n < 3 || strcmp(info.dli_fname + n - 3, ".so") != 0 || n + 11 > sizeof path) {
        snprintf(load_error, sizeof load_error, "flexfmu status shim: unexpected library path %s", info.dli_fname);
        goto done;
    }
    memcpy(shim_path, info.dli_fname, n + 1);
    memcpy(path, info.dli_fname, n - 3);
    strcpy(path + n - 3, "_pythonfmu.so");
    h = dlopen(path, RTLD_NOW | RTLD_LOCAL | RTLD_DEEPBIND);
    if (!h) {
        snprintf(load_error, sizeof load_error, "flexfmu status shim: cannot load the pythonfmu library: %s", dlerror());
        goto done;
    }
#define RESOLVE(name) \
    if (!(inner.name = (__typeof__(inner.name))dlsym(h, #name))) { \
        snprintf(load_error, sizeof load_error, "flexfmu status shim: %s has no %s", path, #name); \
        dlclose(h); \
        goto done; \
    }
    FMI2_FUNCTIONS(RESOLVE)
#undef RESOLVE
    inner_handle = h;
    /* the exit handler must still be mapped at exit: pin this library (the host's dlclose
       then leaves it loaded, as the inner library always stays) */
    inner_finalize = (void (*)(void))dlsym(h, "finalizePythonInterpreter");
    if (inner_finalize && dlopen(info.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE) != NULL) {
        if (atexit(release_inner_at_exit) != 0) inner_finalize = NULL;
    } else {
        inner_finalize = NULL;
    }
done:
    pthread_mutex_unlock(&load_lock);
    return inner_handle != NULL;
}

/* ------------------------------------------------------------------ the state machine */
enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INIT = 1 << 1,             /* Initialization Mode */
    ST_STEP_COMPLETE = 1 << 2,
    ST_STEP_FAILED = 1 << 3,      /* after fmi2DoStep returned fmi2Discard */
    ST_TERMINATED = 1 << 4,
    ST_ERROR = 1 << 5,
    ST_STEP_IN_PROGRESS = 1 << 6  /* never: fmi2DoStep is synchronous (only named in messages) */
};
#define ST_ALL (ST_INSTANTIATED | ST_INIT | ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR)
/* the calls' allowed states (FMI 2.0.x, table of section 4.2.4, co-simulation) */
#define MASK_GET (ST_INIT | ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR)
#define MASK_SET (ST_INSTANTIATED | ST_INIT | ST_STEP_COMPLETE)
#define MASK_TERMINATE (ST_STEP_COMPLETE | ST_STEP_FAILED)
#define MASK_OUTPUT_DERIVATIVES (ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR)
#define MASK_STATUS (ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED)

static const char *state_name(int st) {
    switch (st) {
    case ST_INSTANTIATED: return "Instantiated";
    case ST_INIT: return "Initialization Mode";
    case ST_STEP_COMPLETE: return "Step Complete";
    case ST_STEP_FAILED: return "Step Failed";
    case ST_TERMINATED: return "Terminated";
    case ST_ERROR: return "Error";
    case ST_STEP_IN_PROGRESS: return "Step In Progress";
    default: return "?";
    }
}

typedef struct {
    fmi2FMUstate state;             /* an FMU state this instance returned */
    int st;                         /* the instance's state machine state when it was taken */
} Saved;

/* one instance: the wrapper's fmi2Component */
typedef struct {
    fmi2Component inner;
    fmi2CallbackFunctions host;     /* the host's callbacks */
    fmi2CallbackFunctions mine;     /* given to the inner instance, which keeps the pointer */
    fmi2Status worst;               /* worst status logged during the current call */
    int dead;                       /* the inner library returned fmi2Fatal */
    int freed;                      /* fmi2FreeInstance was called: a shell that refuses every call */
    int map;                        /* logged discard/error -> status (FLEXFMU_STATUS_SHIM != off) */
    int st;                         /* state machine state (ST_*) */
    char *name;                     /* instance name */
    char *guid;                     /* the FMU's GUID (modelDescription.xml) */
    fmi2Boolean logging_on;         /* the host's debug logging settings */
    int errors_on;                  /* discard/error/fatal messages: off after fmi2SetDebugLogging(false) */
    size_t n_categories;
    char **categories;
    char last_error[400];           /* the first line of the last message logged at fmi2Error or worse */
    char error_cause[600];          /* why the instance is in state Error */
    Saved *saved;
    size_t n_saved, cap_saved;
} Shim;

static int host_wants(const Shim *s, fmi2String category) {
    size_t i;
    if (!s->logging_on) return 0;
    if (s->n_categories == 0) return 1;
    for (i = 0; category && i < s->n_categories; i++)
        if (strcmp(category, s->categories[i]) == 0) return 1;
    return 0;
}

static void first_line(char *dst, size_t n, const char *src) {
    size_t k = 0;
    if (!src) src = "";
    while (src[k] && src[k] != '\n' && k + 1 < n) {
        dst[k] = src[k];
        k++;
    }
    dst[k] = '\0';
}

static void shim_logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                        fmi2String message, ...) {
    Shim *s = (Shim *)env;
    if (status > s->worst) s->worst = status;
    if (status >= fmi2Error) first_line(s->last_error, sizeof s->last_error, message);
    if (s->host.logger && ((status >= fmi2Discard && s->errors_on) || host_wants(s, category)))
        s->host.logger(s->host.componentEnvironment, instance, status, category, message);
}

static void shim_step_finished(fmi2ComponentEnvironment env, fmi2Status status) {
    Shim *s = (Shim *)env;
    s->host.stepFinished(s->host.componentEnvironment, status);
}

static fmi2Status merged(Shim *s, fmi2Status status) {
    if (status == fmi2Fatal) s->dead = 1;
    return (s->map && s->worst >= fmi2Discard && s->worst > status) ? s->worst : status;
}

/* a message of the shim itself to the host (errors: as the inner instance's errors) */
static void say(const Shim *s, fmi2Status status, const char *msg) {
    const char *category = status >= fmi2Fatal ? "logStatusFatal" : status >= fmi2Error ? "logStatusError"
                                                                                          : "logStatusWarning";
    if (s->host.logger && ((status >= fmi2Discard && s->errors_on) || host_wants(s, category)))
        s->host.logger(s->host.componentEnvironment, s->name, status, category, msg);
}

static fmi2Status refuse(Shim *s, const char *msg) {
    say(s, fmi2Error, msg);
    return fmi2Error;
}

static fmi2Status refused_dead(const Shim *s, const char *function) {
    char msg[256];
    snprintf(msg, sizeof msg, "%s refused: the instance failed with fmi2Fatal before", function);
    say(s, fmi2Fatal, msg);
    return fmi2Fatal;
}

static fmi2Status refused_freed(const Shim *s, const char *function) {
    char msg[512];
    snprintf(msg, sizeof msg, "%s refused: instance '%s' was freed by fmi2FreeInstance", function, s->name);
    say(s, fmi2Error, msg);
    return fmi2Error;
}

static fmi2Status wrong_state(Shim *s, const char *function, int mask) {
    char allowed[200] = "";
    char msg[1200];
    int bit, first = 1;
    for (bit = 1; bit <= ST_STEP_IN_PROGRESS; bit <<= 1) {
        if (!(mask & bit)) continue;
        snprintf(allowed + strlen(allowed), sizeof allowed - strlen(allowed), "%s%s", first ? "" : ", ",
                 state_name(bit));
        first = 0;
    }
    snprintf(msg, sizeof msg, "%s refused: not allowed in state %s%s%s%s (FMI 2.0 co-simulation allows it in: %s)",
             function, state_name(s->st), s->st == ST_ERROR && s->error_cause[0] ? " (" : "",
             s->st == ST_ERROR ? s->error_cause : "", s->st == ST_ERROR && s->error_cause[0] ? ")" : "",
             first ? "no state of these FMUs" : allowed);
    return refuse(s, msg);
}

static void enter_error(Shim *s, const char *function, fmi2Status status) {
    snprintf(s->error_cause, sizeof s->error_cause, "%s returned %s%s%s", function,
             status == fmi2Discard ? "fmi2Discard" : "fmi2Error", s->last_error[0] ? ": " : "", s->last_error);
    s->st = ST_ERROR;
}

/* the FMU states this instance handed out, with the state machine state they restore */
static int remember(Shim *s, fmi2FMUstate state, int st) {
    size_t i;
    for (i = 0; i < s->n_saved; i++)
        if (s->saved[i].state == state) {
            s->saved[i].st = st;
            return 1;
        }
    if (s->n_saved == s->cap_saved) {
        size_t cap = s->cap_saved ? 2 * s->cap_saved : 8;
        Saved *p = (Saved *)realloc(s->saved, cap * sizeof(Saved));
        if (!p) return 0;
        s->saved = p;
        s->cap_saved = cap;
    }
    s->saved[s->n_saved].state = state;
    s->saved[s->n_saved].st = st;
    s->n_saved++;
    return 1;
}

static int lookup(const Shim *s, fmi2FMUstate state) {
    size_t i;
    for (i = 0; i < s->n_saved; i++)
        if (s->saved[i].state == state) return s->saved[i].st;
    return 0;
}

static int forget(Shim *s, fmi2FMUstate state) {
    size_t i;
    for (i = 0; i < s->n_saved; i++)
        if (s->saved[i].state == state) {
            s->saved[i] = s->saved[--s->n_saved];
            return 1;
        }
    return 0;
}

/* the common guard of every call on an instance: NULL, freed, dead, wrong state */
#define GUARD(c, function, mask) \
    Shim *s = (Shim *)(c); \
    if (!s) return fmi2Error; \
    if (s->freed) return refused_freed(s, #function); \
    if (s->dead) return refused_dead(s, #function); \
    if (!(s->st & (mask))) return wrong_state(s, #function, (mask)); \
    s->worst = fmi2OK

/* forward a call whose failure leaves the state machine where it was */
#define FORWARD(c, function, mask, ...) \
    do { \
        GUARD(c, function, mask); \
        return merged(s, inner.function(s->inner, ##__VA_ARGS__)); \
    } while (0)

const char *fmi2GetTypesPlatform(void) { return load_inner() ? inner.fmi2GetTypesPlatform() : "default"; }

const char *fmi2GetVersion(void) { return load_inner() ? inner.fmi2GetVersion() : "2.0"; }

static void free_categories(Shim *s) {
    size_t i;
    for (i = 0; i < s->n_categories; i++) free(s->categories[i]);
    free(s->categories);
    s->categories = NULL;
    s->n_categories = 0;
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    size_t i;
    GUARD(c, fmi2SetDebugLogging, ST_ALL);
    free_categories(s);
    s->logging_on = loggingOn;
    s->errors_on = loggingOn != 0;
    if (nCategories > 0 && categories) {
        s->categories = (char **)calloc(nCategories, sizeof(char *));
        if (!s->categories) return fmi2Error;
        for (; s->n_categories < nCategories; s->n_categories++) {
            i = s->n_categories;
            if (!(s->categories[i] = strdup(categories[i] ? categories[i] : ""))) return fmi2Error;
        }
    }
    return merged(s, inner.fmi2SetDebugLogging(s->inner, fmi2True, 0, NULL));  /* the inner instance logs all */
}

/* ------------------------------------------------------------------ instantiation */
static void host_log(const fmi2CallbackFunctions *f, fmi2String name, fmi2Status status, const char *msg) {
    if (f && f->logger)
        f->logger(f->componentEnvironment, name ? name : "", status,
                  status >= fmi2Fatal ? "logStatusFatal" : "logStatusError", msg);
}

/* the whole file at path (malloc'ed, NUL-terminated; at most 64 MB), or NULL */
static char *slurp(const char *path) {
    char *text = NULL;
    long size;
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    if (fseek(f, 0, SEEK_END) != 0 || (size = ftell(f)) < 0 || size > (64L << 20) || fseek(f, 0, SEEK_SET) != 0 ||
        !(text = (char *)malloc((size_t)size + 1)) || fread(text, 1, (size_t)size, f) != (size_t)size) {
        fclose(f);
        free(text);
        return NULL;
    }
    fclose(f);
    text[size] = '\0';
    return text;
}

static int is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

/* the value of the guid attribute of <fmiModelDescription> in an XML text, malloc'ed, or NULL */
static char *guid_attribute(const char *text) {
    const char *p = strstr(text, "<fmiModelDescription"), *end = p ? strchr(p, '>') : NULL;
    for (; p && end && p < end; p++) {    /* an attribute named guid: whitespace, guid, =, quote */
        const char *q = p + 5;
        char quote, *g;
        size_t len;
        if (!is_space(p[0]) || strncmp(p + 1, "guid", 4) != 0) continue;
        while (is_space(*q)) q++;
        if (*q++ != '=') continue;
        while (is_space(*q)) q++;
        if (*q != '"' && *q != '\'') continue;
        quote = *q++;
        for (len = 0; q[len] && q[len] != quote; len++) {}
        if (!q[len] || !(g = (char *)malloc(len + 1))) return NULL;
        memcpy(g, q, len);
        g[len] = '\0';
        return g;
    }
    return NULL;
}

/* The FMU's GUID (malloc'ed), or NULL with the reason in err.  This library is
   <fmu>/binaries/linux64/<id>.so; the GUID is <fmu>/resources/flexfmu_guid.txt (written by
   flexfmu build: hosts such as fmpy's simulate_fmu extract only binaries/ and resources/),
   else the guid attribute of <fmu>/modelDescription.xml. */
static char *read_guid(char *err, size_t n_err) {
    char root[4096], path[4096 + 64];
    char *text, *p, *g = NULL;
    int up;
    snprintf(root, sizeof root, "%s", shim_path);
    for (up = 0; up < 3; up++) {           /* strip /<id>.so, /linux64, /binaries */
        p = strrchr(root, '/');
        if (!p) break;
        *p = '\0';
    }
    if (up < 3) {
        snprintf(err, n_err, "cannot locate the FMU's folder from %s", shim_path);
        return NULL;
    }
    snprintf(path, sizeof path, "%s/resources/flexfmu_guid.txt", root);
    if ((text = slurp(path))) {
        for (p = text + strlen(text); p > text && is_space(p[-1]); p--) p[-1] = '\0';
        if (text[0]) return text;
        free(text);
        snprintf(err, n_err, "%s is empty", path);
        return NULL;
    }
    snprintf(path, sizeof path, "%s/modelDescription.xml", root);
    if (!(text = slurp(path))) {
        snprintf(err, n_err, "cannot read %s/resources/flexfmu_guid.txt nor %s/modelDescription.xml to check the "
                 "GUID", root, root);
        return NULL;
    }
    g = guid_attribute(text);
    free(text);
    if (!g) snprintf(err, n_err, "%s has no guid attribute", path);
    return g;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Shim *s;
    char err[4608], why[4352], *guid;
    const char *mode = getenv("FLEXFMU_STATUS_SHIM");
    if (!functions) return NULL;
    if (!load_inner()) {
        host_log(functions, instanceName, fmi2Fatal, load_error);
        return NULL;
    }
    if (!instanceName || !fmuResourceLocation) {
        host_log(functions, instanceName, fmi2Error, !instanceName ? "fmi2Instantiate refused: instanceName is NULL"
                                                                   : "fmi2Instantiate refused: fmuResourceLocation is NULL");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        snprintf(err, sizeof err, "fmi2Instantiate refused: fmuType %d is not fmi2CoSimulation (%d): this FMU "
                 "implements co-simulation only", (int)fmuType, fmi2CoSimulation);
        host_log(functions, instanceName, fmi2Error, err);
        return NULL;
    }
    if (!(guid = read_guid(why, sizeof why))) {
        snprintf(err, sizeof err, "fmi2Instantiate refused: %s", why);
        host_log(functions, instanceName, fmi2Error, err);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, guid) != 0) {
        snprintf(err, sizeof err, "fmi2Instantiate refused: GUID %s is not this FMU's %s (the host read the model "
                 "description of another FMU or of another build of it)", fmuGUID ? fmuGUID : "(NULL)", guid);
        host_log(functions, instanceName, fmi2Error, err);
        free(guid);
        return NULL;
    }
    if (!(s = (Shim *)calloc(1, sizeof(Shim))) || !(s->name = strdup(instanceName))) {
        host_log(functions, instanceName, fmi2Fatal, "flexfmu status shim: out of memory");
        free(s);
        free(guid);
        return NULL;
    }
    s->guid = guid;
    s->host = *functions;
    s->mine = *functions;           /* allocateMemory, freeMemory as they are */
    s->mine.logger = shim_logger;
    s->mine.stepFinished = functions->stepFinished ? shim_step_finished : NULL;
    s->mine.componentEnvironment = s;
    s->logging_on = loggingOn;
    s->errors_on = 1;
    s->map = !(mode && strcmp(mode, "off") == 0);
    s->worst = fmi2OK;
    s->st = ST_INSTANTIATED;
    s->inner = inner.fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, &s->mine, visible, fmi2True);
    if (!s->inner) {
        free(s->name);
        free(s->guid);
        free(s);
        return NULL;
    }
    return s;
}

/* freed instances stay as shells (a call with their pointer is refused, not undefined);
   the oldest of more than GRAVEYARD are released */
#define GRAVEYARD 256
static Shim *graveyard[GRAVEYARD];
static size_t grave_next;
static pthread_mutex_t grave_lock = PTHREAD_MUTEX_INITIALIZER;

void fmi2FreeInstance(fmi2Component c) {
    Shim *s = (Shim *)c, *old;
    if (!s) return;
    if (s->freed) {
        refused_freed(s, "fmi2FreeInstance");
        return;
    }
    if (!s->dead) inner.fmi2FreeInstance(s->inner);    /* dead: cppfmu would release its objects twice */
    s->freed = 1;
    s->inner = NULL;
    free_categories(s);
    free(s->saved);
    s->saved = NULL;
    s->n_saved = s->cap_saved = 0;
    pthread_mutex_lock(&grave_lock);
    old = graveyard[grave_next];
    graveyard[grave_next] = s;
    grave_next = (grave_next + 1) % GRAVEYARD;
    pthread_mutex_unlock(&grave_lock);
    if (old) {
        free(old->name);
        free(old->guid);
        free(old);
    }
}

/* ------------------------------------------------------------------ set-up, initialization, end */
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    fmi2Status r;
    GUARD(c, fmi2SetupExperiment, ST_INSTANTIATED);
    r = merged(s, inner.fmi2SetupExperiment(s->inner, toleranceDefined, tolerance, startTime, stopTimeDefined,
                                            stopTime));
    if (r >= fmi2Error) enter_error(s, "fmi2SetupExperiment", r);
    return r;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    fmi2Status r;
    GUARD(c, fmi2EnterInitializationMode, ST_INSTANTIATED);
    r = merged(s, inner.fmi2EnterInitializationMode(s->inner));
    if (r >= fmi2Error) enter_error(s, "fmi2EnterInitializationMode", r);
    else s->st = ST_INIT;
    return r;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    fmi2Status r;
    GUARD(c, fmi2ExitInitializationMode, ST_INIT);
    r = merged(s, inner.fmi2ExitInitializationMode(s->inner));
    if (r >= fmi2Discard) enter_error(s, "fmi2ExitInitializationMode", r);
    else s->st = ST_STEP_COMPLETE;
    return r;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    fmi2Status r;
    GUARD(c, fmi2Terminate, MASK_TERMINATE);
    r = merged(s, inner.fmi2Terminate(s->inner));
    if (r >= fmi2Error) enter_error(s, "fmi2Terminate", r);
    else s->st = ST_TERMINATED;
    return r;
}

fmi2Status fmi2Reset(fmi2Component c) {
    fmi2Status r;
    GUARD(c, fmi2Reset, ST_ALL);
    r = merged(s, inner.fmi2Reset(s->inner));
    if (r >= fmi2Error) {
        enter_error(s, "fmi2Reset", r);
    } else {
        s->st = ST_INSTANTIATED;
        s->error_cause[0] = '\0';
    }
    return r;
}

/* ------------------------------------------------------------------ values (the slaves check the
   variables: causality, variability, type and value reference) */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    FORWARD(c, fmi2GetReal, MASK_GET, vr, nvr, value);
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    FORWARD(c, fmi2GetInteger, MASK_GET, vr, nvr, value);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    FORWARD(c, fmi2GetBoolean, MASK_GET, vr, nvr, value);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    FORWARD(c, fmi2GetString, MASK_GET, vr, nvr, value);
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    FORWARD(c, fmi2SetReal, MASK_SET, vr, nvr, value);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    FORWARD(c, fmi2SetInteger, MASK_SET, vr, nvr, value);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    FORWARD(c, fmi2SetBoolean, MASK_SET, vr, nvr, value);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    size_t i;
    GUARD(c, fmi2SetString, MASK_SET);
    for (i = 0; value && i < nvr; i++)     /* pythonfmu would build a list holding NULL */
        if (!value[i]) return refuse(s, "fmi2SetString refused: a value is a NULL pointer");
    return merged(s, inner.fmi2SetString(s->inner, vr, nvr, value));
}

/* ------------------------------------------------------------------ FMU states */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    fmi2FMUstate fresh = NULL, old;
    fmi2Status r;
    GUARD(c, fmi2GetFMUstate, ST_ALL);
    if (!state) return refuse(s, "fmi2GetFMUstate refused: the FMUstate pointer is NULL");
    old = *state;
    r = merged(s, inner.fmi2GetFMUstate(s->inner, &fresh));
    if (r >= fmi2Error || !fresh) return r >= fmi2Error ? r : refuse(s, "fmi2GetFMUstate: no state returned");
    /* *state != NULL: a state this instance returned before, to be updated (pythonfmu makes a
       new one and would leak the old) */
    if (old && forget(s, old)) inner.fmi2FreeFMUstate(s->inner, &old);
    remember(s, fresh, s->st);
    *state = fresh;
    return r;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    fmi2Status r;
    int st;
    GUARD(c, fmi2SetFMUstate, ST_ALL);
    if (!state) return refuse(s, "fmi2SetFMUstate refused: the FMU state is NULL");
    r = merged(s, inner.fmi2SetFMUstate(s->inner, state));
    if (r < fmi2Error) {            /* a state of another instance of this model: as if stepped */
        st = lookup(s, state);
        s->st = st ? st : ST_STEP_COMPLETE;
        if (s->st != ST_ERROR) s->error_cause[0] = '\0';
    }
    return r;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    fmi2Status r;
    GUARD(c, fmi2FreeFMUstate, ST_ALL);
    if (!state || !*state) return fmi2OK;          /* FMI 2.0: a NULL state is ignored */
    forget(s, *state);
    r = merged(s, inner.fmi2FreeFMUstate(s->inner, state));
    *state = NULL;
    return r;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    GUARD(c, fmi2SerializedFMUstateSize, ST_ALL);
    if (!state || !size) return refuse(s, "fmi2SerializedFMUstateSize refused: the FMU state or size is NULL");
    return merged(s, inner.fmi2SerializedFMUstateSize(s->inner, state, size));
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    GUARD(c, fmi2SerializeFMUstate, ST_ALL);
    if (!state || (!bytes && size)) return refuse(s, "fmi2SerializeFMUstate refused: the FMU state or buffer is NULL");
    return merged(s, inner.fmi2SerializeFMUstate(s->inner, state, bytes, size));
}

static uint32_t crc32_of(const unsigned char *p, size_t n) {
    uint32_t crc = 0xFFFFFFFFu;
    size_t i;
    int k;
    for (i = 0; i < n; i++) {
        crc ^= p[i];
        for (k = 0; k < 8; k++) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    return ~crc;
}

/* A flexfmu serialized state: "FLEXFMU-STATE 1 <guid> <phase> <length> <crc32 hex>\n" and
   <length> payload bytes (flexfmu/fmi/slavebase.py); 0 and *st (ST_*), or -1 with why */
static int check_serialized(const Shim *s, const unsigned char *b, size_t size, int *st, char *why, size_t n_why) {
    static const char magic[] = "FLEXFMU-STATE 1 ";
    const size_t m = sizeof magic - 1;
    char guid[128], phase[32];
    size_t h, i, gl, pl;
    unsigned long long length;
    unsigned long crc;
    char *endp;
    char num[64];
    if (!b || size < m || memcmp(b, magic, m) != 0) {
        snprintf(why, n_why, "the %zu bytes are not a serialized flexfmu FMU state (no 'FLEXFMU-STATE 1' header)",
                 size);
        return -1;
    }
    for (h = m; h < size && h < 512 && b[h] != '\n'; h++) {}
    if (h >= size || b[h] != '\n') {
        snprintf(why, n_why, "the header of the serialized FMU state (%zu bytes) is not terminated", size);
        return -1;
    }
    i = m;
    for (gl = 0; i < h && b[i] != ' ' && gl + 1 < sizeof guid; i++) guid[gl++] = (char)b[i];
    guid[gl] = '\0';
    if (i < h) i++;
    for (pl = 0; i < h && b[i] != ' ' && pl + 1 < sizeof phase; i++) phase[pl++] = (char)b[i];
    phase[pl] = '\0';
    if (i < h) i++;
    if (h - i >= sizeof num) {
        snprintf(why, n_why, "malformed header of the serialized FMU state");
        return -1;
    }
    memcpy(num, b + i, h - i);
    num[h - i] = '\0';
    length = strtoull(num, &endp, 10);
    crc = (*endp == ' ') ? strtoul(endp + 1, &endp, 16) : 0;
    if (endp == num || *endp != '\0') {
        snprintf(why, n_why, "malformed header of the serialized FMU state");
        return -1;
    }
    if (strcmp(guid, s->guid) != 0) {
        snprintf(why, n_why, "the serialized FMU state was made by another FMU (GUID %s; this FMU's is %s)", guid,
                 s->guid);
        return -1;
    }
    if (length != size - h - 1) {
        snprintf(why, n_why, "the serialized FMU state has %zu payload bytes, its header says %llu (truncated or "
                 "padded)", size - h - 1, length);
        return -1;
    }
    if (crc32_of(b + h + 1, size - h - 1) != (uint32_t)crc) {
        snprintf(why, n_why, "the serialized FMU state is corrupted (CRC-32 mismatch)");
        return -1;
    }
    *st = strcmp(phase, "initialized") == 0 ? ST_STEP_COMPLETE : ST_INSTANTIATED;
    return 0;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    char why[700], msg[800];
    fmi2Status r;
    int st = 0;
    GUARD(c, fmi2DeSerializeFMUstate, ST_ALL);
    if (!state) return refuse(s, "fmi2DeSerializeFMUstate refused: the FMUstate pointer is NULL");
    if (check_serialized(s, (const unsigned char *)bytes, size, &st, why, sizeof why) != 0) {
        snprintf(msg, sizeof msg, "fmi2DeSerializeFMUstate refused: %s", why);
        return refuse(s, msg);
    }
    r = merged(s, inner.fmi2DeSerializeFMUstate(s->inner, bytes, size, state));
    if (r < fmi2Error && *state) remember(s, *state, st);
    return r;
}

/* ------------------------------------------------------------------ derivatives, stepping, status */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown[], size_t nUnknown,
                                        const fmi2ValueReference vKnown[], size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    FORWARD(c, fmi2GetDirectionalDerivative, MASK_GET, vUnknown, nUnknown, vKnown, nKnown, dvKnown, dvUnknown);
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    FORWARD(c, fmi2SetRealInputDerivatives, MASK_SET, vr, nvr, order, value);
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    FORWARD(c, fmi2GetRealOutputDerivatives, MASK_OUTPUT_DERIVATIVES, vr, nvr, order, value);
}

/* fmi2Discard: Step Failed (the outputs show why); fmi2Error: the slaves refuse the step before
   changing anything (non-finite input, invalid step, wrong time), so the instance stays in
   Step Complete and may step again once the input is valid (a flexfmu extension: FMI 2.0
   would enter Error) */
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    fmi2Status r;
    GUARD(c, fmi2DoStep, ST_STEP_COMPLETE);
    r = merged(s, inner.fmi2DoStep(s->inner, currentCommunicationPoint, communicationStepSize,
                                   noSetFMUStatePriorToCurrentPoint));
    if (r == fmi2Discard) s->st = ST_STEP_FAILED;
    return r;
}
fmi2Status fmi2CancelStep(fmi2Component c) {
    GUARD(c, fmi2CancelStep, ST_STEP_IN_PROGRESS);
    return fmi2Error;                  /* not reached: no state has a step in progress */
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *value) {
    FORWARD(c, fmi2GetStatus, MASK_STATUS, k, value);
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *value) {
    FORWARD(c, fmi2GetRealStatus, MASK_STATUS, k, value);
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *value) {
    FORWARD(c, fmi2GetIntegerStatus, MASK_STATUS, k, value);
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *value) {
    FORWARD(c, fmi2GetBooleanStatus, MASK_STATUS, k, value);
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *value) {
    FORWARD(c, fmi2GetStringStatus, MASK_STATUS, k, value);
}
