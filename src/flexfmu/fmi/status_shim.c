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
   The inner library is never unloaded (it embeds a Python interpreter). */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stddef.h>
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
static char load_error[4352];
static pthread_mutex_t load_lock = PTHREAD_MUTEX_INITIALIZER;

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
done:
    pthread_mutex_unlock(&load_lock);
    return inner_handle != NULL;
}

/* one instance: the wrapper's fmi2Component */
typedef struct {
    fmi2Component inner;
    fmi2CallbackFunctions host;     /* the host's callbacks */
    fmi2CallbackFunctions mine;     /* given to the inner instance, which keeps the pointer */
    fmi2Status worst;               /* worst status logged during the current call */
    int dead;                       /* the inner library returned fmi2Fatal */
    int map;                        /* logged discard/error -> status (FLEXFMU_STATUS_SHIM != off) */
    char *name;                     /* instance name */
    fmi2Boolean logging_on;         /* the host's debug logging settings */
    int errors_on;                  /* discard/error/fatal messages: off after fmi2SetDebugLogging(false) */
    size_t n_categories;
    char **categories;
} Shim;

static int host_wants(const Shim *s, fmi2String category) {
    size_t i;
    if (!s->logging_on) return 0;
    if (s->n_categories == 0) return 1;
    for (i = 0; category && i < s->n_categories; i++)
        if (strcmp(category, s->categories[i]) == 0) return 1;
    return 0;
}

static void shim_logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                        fmi2String message, ...) {
    Shim *s = (Shim *)env;
    if (status > s->worst) s->worst = status;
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

static fmi2Status refused(const Shim *s, const char *function) {
    char msg[256];
    snprintf(msg, sizeof msg, "%s refused: the instance failed with fmi2Fatal before", function);
    if (s->host.logger) s->host.logger(s->host.componentEnvironment, s->name, fmi2Fatal, "logStatusFatal", msg);
    return fmi2Fatal;
}

#define FORWARD(c, function, ...) \
    do { \
        Shim *s_ = (Shim *)(c); \
        if (!s_) return fmi2Error; \
        if (s_->dead) return refused(s_, #function); \
        s_->worst = fmi2OK; \
        return merged(s_, inner.function(s_->inner, ##__VA_ARGS__)); \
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
    Shim *s = (Shim *)c;
    size_t i;
    if (!s) return fmi2Error;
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
    FORWARD(c, fmi2SetDebugLogging, fmi2True, 0, NULL);   /* the inner instance keeps logging everything */
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Shim *s;
    const char *mode = getenv("FLEXFMU_STATUS_SHIM");
    if (!functions) return NULL;
    if (!load_inner()) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Fatal, "logStatusFatal", load_error);
        return NULL;
    }
    if (!(s = (Shim *)calloc(1, sizeof(Shim)))) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Fatal, "logStatusFatal",
                              "flexfmu status shim: out of memory");
        return NULL;
    }
    if (!(s->name = strdup(instanceName ? instanceName : ""))) {
        free(s);
        return NULL;
    }
    s->host = *functions;
    s->mine = *functions;           /* allocateMemory, freeMemory as they are */
    s->mine.logger = shim_logger;
    s->mine.stepFinished = functions->stepFinished ? shim_step_finished : NULL;
    s->mine.componentEnvironment = s;
    s->logging_on = loggingOn;
    s->errors_on = 1;
    s->map = !(mode && strcmp(mode, "off") == 0);
    s->worst = fmi2OK;
    s->inner = inner.fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, &s->mine, visible, fmi2True);
    if (!s->inner) {
        free(s->name);
        free(s);
        return NULL;
    }
    return s;
}

void fmi2FreeInstance(fmi2Component c) {
    Shim *s = (Shim *)c;
    if (!s) return;
    if (!s->dead) inner.fmi2FreeInstance(s->inner);    /* dead: cppfmu would release its objects twice */
    free_categories(s);
    free(s->name);
    free(s);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    FORWARD(c, fmi2SetupExperiment, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime);
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { FORWARD(c, fmi2EnterInitializationMode); }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { FORWARD(c, fmi2ExitInitializationMode); }
fmi2Status fmi2Terminate(fmi2Component c) { FORWARD(c, fmi2Terminate); }
fmi2Status fmi2Reset(fmi2Component c) { FORWARD(c, fmi2Reset); }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    FORWARD(c, fmi2GetReal, vr, nvr, value);
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    FORWARD(c, fmi2GetInteger, vr, nvr, value);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    FORWARD(c, fmi2GetBoolean, vr, nvr, value);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    FORWARD(c, fmi2GetString, vr, nvr, value);
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    FORWARD(c, fmi2SetReal, vr, nvr, value);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    FORWARD(c, fmi2SetInteger, vr, nvr, value);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    FORWARD(c, fmi2SetBoolean, vr, nvr, value);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    FORWARD(c, fmi2SetString, vr, nvr, value);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) { FORWARD(c, fmi2GetFMUstate, state); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) { FORWARD(c, fmi2SetFMUstate, state); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) { FORWARD(c, fmi2FreeFMUstate, state); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    FORWARD(c, fmi2SerializedFMUstateSize, state, size);
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    FORWARD(c, fmi2SerializeFMUstate, state, bytes, size);
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    FORWARD(c, fmi2DeSerializeFMUstate, bytes, size, state);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown[], size_t nUnknown,
                                        const fmi2ValueReference vKnown[], size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    FORWARD(c, fmi2GetDirectionalDerivative, vUnknown, nUnknown, vKnown, nKnown, dvKnown, dvUnknown);
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    FORWARD(c, fmi2SetRealInputDerivatives, vr, nvr, order, value);
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    FORWARD(c, fmi2GetRealOutputDerivatives, vr, nvr, order, value);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    FORWARD(c, fmi2DoStep, currentCommunicationPoint, communicationStepSize, noSetFMUStatePriorToCurrentPoint);
}
fmi2Status fmi2CancelStep(fmi2Component c) { FORWARD(c, fmi2CancelStep); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    FORWARD(c, fmi2GetStatus, s, value);
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    FORWARD(c, fmi2GetRealStatus, s, value);
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    FORWARD(c, fmi2GetIntegerStatus, s, value);
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    FORWARD(c, fmi2GetBooleanStatus, s, value);
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    FORWARD(c, fmi2GetStringStatus, s, value);
}
