/* The FMI 2.0 interface (Model Exchange and Co-Simulation) of a native flexfmu spacecraft FMU.
 *
 * Every call on an instance checks the FMI 2.0 state machine (FMI 2.0.x sections 3.2.3 and
 * 4.2.4): a call the instance's state does not allow is refused with fmi2Error and a logged
 * "<call> refused: not allowed in state <state> (FMI 2.0 <interface> allows it in: ...)", and
 * changes nothing (the words of the pythonfmu FMUs' status shim, docs/fmu-status.md).  Bad
 * value references, types, causalities and values are refused with the variable's name, and
 * a set with one bad entry sets none.  The physics is ffm_instance.c's; this file maps
 * values, statuses and states.
 *
 * Logging (../fmi_common/fmi_common.c, as the state names, the wrong-state message and the FMU
 * states): errors and discards always reach the host's logger; other messages when loggingOn
 * and their category is enabled (fmi2SetDebugLogging; no categories = all).  Messages are
 * passed as "%s" arguments, never as format strings.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "ffm_instance.h"
#include "ffm_wrap.h"
#include "fmi_common.h"

/* ------------------------------------------------------------------ log categories */
static const char *const CATEGORY[] = {"logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError",
                                       "logStatusFatal", "logAll"};

typedef struct fmi2_inst {
    ffm_inst *s;
    char *name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    fmic_logger log;
} fmi2_inst;

static void emit(const void *host, int status, const char *category, const char *message) {
    const fmi2_inst *c = (const fmi2_inst *)host;
    c->logger(c->env, c->name, (fmi2Status)status, category, "%s", message);
}

#define say(c, status, message) ((fmi2Status)fmic_say(&(c)->log, (status), (message)))
#define sayf(c, status, ...) ((fmi2Status)fmic_sayf(&(c)->log, (status), __VA_ARGS__))

/* ------------------------------------------------------------------ the state machine */
#define ALL_CS (FFM_ST_INSTANTIATED | FFM_ST_INIT | FFM_ST_STEP_COMPLETE | FFM_ST_STEP_FAILED | FFM_ST_TERMINATED | \
                FFM_ST_ERROR)
#define ALL_ME (FFM_ST_INSTANTIATED | FFM_ST_INIT | FFM_ST_EVENT | FFM_ST_CONT | FFM_ST_TERMINATED | FFM_ST_ERROR)
#define GET_CS (FFM_ST_INIT | FFM_ST_STEP_COMPLETE | FFM_ST_STEP_FAILED | FFM_ST_TERMINATED | FFM_ST_ERROR)
#define GET_ME (FFM_ST_INIT | FFM_ST_EVENT | FFM_ST_CONT | FFM_ST_TERMINATED | FFM_ST_ERROR)

/* the guard of every call on an instance: NULL, wrong state (masks for CS and ME) */
#define GUARD(comp, function, mask_cs, mask_me) \
    fmi2_inst *c = (fmi2_inst *)(comp); \
    ffm_inst *s; \
    if (!c) return fmi2Error; \
    s = c->s; \
    if (!(s->phase & (s->is_me ? (mask_me) : (mask_cs)))) \
        return (fmi2Status)ffm_wrong_state(&c->log, s, #function, 2, s->is_me ? (mask_me) : (mask_cs))

#define NOT_NULL(p, function, what) \
    if (!(p)) return sayf(c, fmi2Error, "%s refused: %s is a NULL pointer", function, what)

/* ------------------------------------------------------------------ instances */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

static void log_early(const fmi2CallbackFunctions *f, fmi2String name, const char *message) {
    if (f && f->logger)
        f->logger(f->componentEnvironment, name ? name : "?", fmi2Error, "logStatusError", "%s", message);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    char err[FFM_MESSAGE_SIZE], msg[FFM_MESSAGE_SIZE + 256];
    fmi2_inst *c;
    (void)visible;
    (void)fmuResourceLocation;              /* the model's data is compiled in (ffm.h) */
    if (!functions) return NULL;
    if (!instanceName) {
        log_early(functions, instanceName, "fmi2Instantiate refused: instanceName is NULL");
        return NULL;
    }
    if (fmic_token_problem(msg, sizeof msg, "fmi2Instantiate", "GUID", fmuGUID, ffm_model.guid,
                           ffm_model.model_identifier)) {
        log_early(functions, instanceName, msg);
        return NULL;
    }
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        snprintf(msg, sizeof msg, "fmi2Instantiate refused: fmuType %d is neither fmi2ModelExchange (%d) nor "
                 "fmi2CoSimulation (%d)", (int)fmuType, (int)fmi2ModelExchange, (int)fmi2CoSimulation);
        log_early(functions, instanceName, msg);
        return NULL;
    }
    c = (fmi2_inst *)calloc(1, sizeof *c);
    if (c) c->name = (char *)malloc(strlen(instanceName) + 1);
    if (!c || !c->name) {
        if (c) free(c);
        log_early(functions, instanceName, "fmi2Instantiate failed: out of memory");
        return NULL;
    }
    strcpy(c->name, instanceName);
    c->logger = functions->logger;
    c->env = functions->componentEnvironment;
    fmic_logger_init(&c->log, c->logger ? emit : NULL, c, CATEGORY, 6, loggingOn != fmi2False);
    c->s = ffm_new(&ffm_model, fmuType == fmi2ModelExchange, fmic_log, &c->log, err, sizeof err);
    if (!c->s) {
        snprintf(msg, sizeof msg, "fmi2Instantiate failed: %s", err);
        log_early(functions, instanceName, msg);
        free(c->name);
        free(c);
        return NULL;
    }
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    fmi2_inst *c = (fmi2_inst *)comp;
    if (!c) return;
    ffm_free(c->s);
    free(c->name);
    free(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    GUARD(comp, fmi2SetDebugLogging, ALL_CS, ALL_ME);
    (void)s;
    return (fmi2Status)fmic_set_debug_logging(&c->log, "fmi2SetDebugLogging", loggingOn != fmi2False, nCategories,
                                              categories);
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    GUARD(comp, fmi2SetupExperiment, FFM_ST_INSTANTIATED, FFM_ST_INSTANTIATED);
    (void)stopTimeDefined;
    (void)stopTime;
    if (!isfinite(startTime))
        return sayf(c, fmi2Error, "fmi2SetupExperiment refused: startTime = %g s is not finite", startTime);
    s->t0 = s->t = startTime;
    s->tol_defined = toleranceDefined != fmi2False;
    s->tol = tolerance;
    s->preview_ok = 0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    GUARD(comp, fmi2EnterInitializationMode, FFM_ST_INSTANTIATED, FFM_ST_INSTANTIATED);
    s->phase = FFM_ST_INIT;
    s->preview_ok = 0;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    GUARD(comp, fmi2ExitInitializationMode, FFM_ST_INIT, FFM_ST_INIT);
    return (fmi2Status)ffm_exit_initialization(&c->log, s, "fmi2ExitInitializationMode", 2);
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    GUARD(comp, fmi2Terminate, FFM_ST_STEP_COMPLETE | FFM_ST_STEP_FAILED, FFM_ST_EVENT | FFM_ST_CONT);
    s->phase = FFM_ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    GUARD(comp, fmi2Reset, ALL_CS, ALL_ME);
    ffm_reset(s);
    s->phase = FFM_ST_INSTANTIATED;
    return fmi2OK;
}

/* ------------------------------------------------------------------ variables */
static const char *const TYPE_NAME[] = {"Real", "Boolean", "Integer", "String"};
enum { T_REAL = 0, T_BOOLEAN = 1, T_INTEGER = 2, T_STRING = 3 };

/* the core reads value references as uint32_t */
typedef char vr_is_uint32[sizeof(fmi2ValueReference) == sizeof(uint32_t) ? 1 : -1];

static int var_type(const ffm_desc *d, const ffm_var *v) {
    return v->kind == FFM_VAR_PARAM && d->params[v->index].type == FFM_BOOLEAN ? T_BOOLEAN : T_REAL;
}

/* the variable of vr as type typ, or NULL with the reason in why */
static const ffm_var *lookup(const fmi2_inst *c, const char *function, fmi2ValueReference vr, int typ, char *why,
                             size_t cap) {
    const ffm_desc *d = c->s->d;
    const ffm_var *v;
    if (vr >= (fmi2ValueReference)d->n_vars) {
        snprintf(why, cap, "%s: no variable has value reference %u", function, (unsigned)vr);
        return NULL;
    }
    v = d->vars + vr;
    if (var_type(d, v) != typ) {
        const char *t = TYPE_NAME[var_type(d, v)];
        snprintf(why, cap, "%s: %s (value reference %u) is %s %s variable, not %s", function, ffm_var_name(d, v),
                 (unsigned)vr, fmic_article(t), t, TYPE_NAME[typ]);
        return NULL;
    }
    return v;
}

/* value i of a host array of fmi2Real (T_REAL) or fmi2Boolean (T_BOOLEAN) */
static double value_at(const void *values, int typ, size_t i) {
    return typ == T_BOOLEAN ? (((const fmi2Boolean *)values)[i] != fmi2False ? 1.0 : 0.0)
                            : ((const fmi2Real *)values)[i];
}

/* set nvr values of type typ; none if one is refused */
static fmi2Status set_values(fmi2_inst *c, const char *function, const fmi2ValueReference vr[], size_t nvr,
                             const void *values, int typ) {
    ffm_inst *s = c->s;
    char problems[FFM_MESSAGE_SIZE] = "", why[512];
    for (size_t i = 0; i < nvr; i++) {
        const ffm_var *v = lookup(c, function, vr[i], typ, why, sizeof why);
        if (v) {
            const char *p = ffm_set_problem(s, 2, function, v, value_at(values, typ, i), why, sizeof why);
            if (p) fmic_add(problems, sizeof problems, p);
        } else {
            fmic_add(problems, sizeof problems, why);
        }
    }
    if (problems[0]) return sayf(c, fmi2Error, "%s; nothing set", problems);
    for (size_t i = 0; i < nvr; i++)
        if (ffm_apply(&c->log, s, function, s->d->vars + vr[i], value_at(values, typ, i)) != FMIC_OK) return fmi2Error;
    ffm_values_changed(s);
    return fmi2OK;
}

#define SET_GUARD(function, me_mask) \
    GUARD(comp, function, FFM_ST_INSTANTIATED | FFM_ST_INIT | FFM_ST_STEP_COMPLETE, (me_mask)); \
    if (nvr > 0) { \
        NOT_NULL(vr, #function, "vr"); \
        NOT_NULL(value, #function, "value"); \
    }

/* FMI 2.0 model exchange: Real inputs also in Continuous-Time Mode, the other types not */
#define ME_SET_REAL (FFM_ST_INSTANTIATED | FFM_ST_INIT | FFM_ST_EVENT | FFM_ST_CONT)
#define ME_SET_OTHER (FFM_ST_INSTANTIATED | FFM_ST_INIT | FFM_ST_EVENT)

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    SET_GUARD(fmi2SetReal, ME_SET_REAL);
    return set_values(c, "fmi2SetReal", vr, nvr, value, T_REAL);
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    SET_GUARD(fmi2SetBoolean, ME_SET_OTHER);
    return set_values(c, "fmi2SetBoolean", vr, nvr, value, T_BOOLEAN);
}

static fmi2Status refuse_all(fmi2_inst *c, const char *function, const fmi2ValueReference vr[], size_t nvr, int typ,
                             const char *tail) {
    char why[512], problems[FFM_MESSAGE_SIZE] = "";
    for (size_t i = 0; i < nvr; i++) {
        lookup(c, function, vr[i], typ, why, sizeof why);     /* no Integer or String variables: always a reason */
        fmic_add(problems, sizeof problems, why);
    }
    return nvr ? sayf(c, fmi2Error, "%s%s", problems, tail) : fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    SET_GUARD(fmi2SetInteger, ME_SET_OTHER);
    return refuse_all(c, "fmi2SetInteger", vr, nvr, T_INTEGER, "; nothing set");
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    SET_GUARD(fmi2SetString, ME_SET_OTHER);
    return refuse_all(c, "fmi2SetString", vr, nvr, T_STRING, "; nothing set");
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    char why[512], problems[FFM_MESSAGE_SIZE] = "";
    fmi2Status st;
    GUARD(comp, fmi2GetReal, GET_CS, GET_ME);
    if (nvr == 0) return fmi2OK;
    NOT_NULL(vr, "fmi2GetReal", "vr");
    NOT_NULL(value, "fmi2GetReal", "value");
    st = (fmi2Status)ffm_prepare_get(&c->log, s, (const uint32_t *)vr, nvr);
    for (size_t i = 0; i < nvr; i++) {
        const ffm_var *v = lookup(c, "fmi2GetReal", vr[i], T_REAL, why, sizeof why);
        if (v) {
            value[i] = ffm_value_of(s, v);
        } else {
            value[i] = NAN;
            fmic_add(problems, sizeof problems, why);
        }
    }
    if (problems[0]) return say(c, fmi2Error, problems);
    return st;
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    char why[512], problems[FFM_MESSAGE_SIZE] = "";
    GUARD(comp, fmi2GetBoolean, GET_CS, GET_ME);
    if (nvr == 0) return fmi2OK;
    NOT_NULL(vr, "fmi2GetBoolean", "vr");
    NOT_NULL(value, "fmi2GetBoolean", "value");
    for (size_t i = 0; i < nvr; i++) {
        const ffm_var *v = lookup(c, "fmi2GetBoolean", vr[i], T_BOOLEAN, why, sizeof why);
        if (v) {
            value[i] = s->par[v->index] != 0.0 ? fmi2True : fmi2False;
        } else {
            value[i] = fmi2False;
            fmic_add(problems, sizeof problems, why);
        }
    }
    return problems[0] ? say(c, fmi2Error, problems) : fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    GUARD(comp, fmi2GetInteger, GET_CS, GET_ME);
    if (nvr) {
        NOT_NULL(value, "fmi2GetInteger", "value");
        NOT_NULL(vr, "fmi2GetInteger", "vr");
    }
    for (size_t i = 0; i < nvr; i++) value[i] = 0;
    return refuse_all(c, "fmi2GetInteger", vr, nvr, T_INTEGER, "");
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    GUARD(comp, fmi2GetString, GET_CS, GET_ME);
    if (nvr) {
        NOT_NULL(value, "fmi2GetString", "value");
        NOT_NULL(vr, "fmi2GetString", "vr");
    }
    for (size_t i = 0; i < nvr; i++) value[i] = "";
    return refuse_all(c, "fmi2GetString", vr, nvr, T_STRING, "");
}

/* ------------------------------------------------------------------ FMU states (fmi_common.c) */
fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    GUARD(comp, fmi2GetFMUstate, ALL_CS, ALL_ME);
    return (fmi2Status)fmic_get_state(&c->log, 2, &ffm_state_ops, s, FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate) {
    GUARD(comp, fmi2SetFMUstate, ALL_CS, ALL_ME);
    NOT_NULL(FMUstate, "fmi2SetFMUstate", "the FMU state");
    return (fmi2Status)fmic_set_state(&c->log, 2, &ffm_state_ops, s, FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    GUARD(comp, fmi2FreeFMUstate, ALL_CS, ALL_ME);
    return (fmi2Status)fmic_free_state(&c->log, 2, &ffm_state_ops, s, FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate, size_t *size) {
    GUARD(comp, fmi2SerializedFMUstateSize, ALL_CS, ALL_ME);
    return (fmi2Status)fmic_state_size(&c->log, 2, &ffm_state_ops, s, FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    GUARD(comp, fmi2SerializeFMUstate, ALL_CS, ALL_ME);
    return (fmi2Status)fmic_serialize_state(&c->log, 2, &ffm_state_ops, s, FMUstate, serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    GUARD(comp, fmi2DeSerializeFMUstate, ALL_CS, ALL_ME);
    return (fmi2Status)fmic_deserialize_state(&c->log, 2, &ffm_state_ops, s, serializedState, size, FMUstate);
}

/* ------------------------------------------------------------------ directional derivatives */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    ffm_var unknown[512], known[512];
    char why[512];
    GUARD(comp, fmi2GetDirectionalDerivative, GET_CS, GET_ME);
    if (nUnknown == 0) return fmi2OK;
    NOT_NULL(vUnknown_ref, "fmi2GetDirectionalDerivative", "vUnknown_ref");
    NOT_NULL(dvUnknown, "fmi2GetDirectionalDerivative", "dvUnknown");
    if (nKnown) {
        NOT_NULL(vKnown_ref, "fmi2GetDirectionalDerivative", "vKnown_ref");
        NOT_NULL(dvKnown, "fmi2GetDirectionalDerivative", "dvKnown");
    }
    if (nUnknown > 512 || nKnown > 512)
        return sayf(c, fmi2Error, "fmi2GetDirectionalDerivative refused: %zu unknowns and %zu knowns; at most 512 each "
                    "per call", nUnknown, nKnown);
    for (size_t i = 0; i < nUnknown; i++) {
        const ffm_var *v = lookup(c, "fmi2GetDirectionalDerivative", vUnknown_ref[i], T_REAL, why, sizeof why);
        if (!v) return sayf(c, fmi2Error, "%s", why);
        if (v->kind != FFM_VAR_DERIV && v->kind != FFM_VAR_OUTPUT && v->kind != FFM_VAR_STATE)
            return sayf(c, fmi2Error, "fmi2GetDirectionalDerivative refused: unknown %s is %s; the unknowns are "
                        "outputs, state derivatives and states", ffm_var_name(s->d, v),
                        v->kind == FFM_VAR_INPUT ? "an input" : "a parameter");
        unknown[i] = *v;
    }
    for (size_t j = 0; j < nKnown; j++) {
        const ffm_var *v = lookup(c, "fmi2GetDirectionalDerivative", vKnown_ref[j], T_REAL, why, sizeof why);
        if (!v) return sayf(c, fmi2Error, "%s", why);
        if (v->kind != FFM_VAR_STATE && v->kind != FFM_VAR_INPUT)
            return sayf(c, fmi2Error, "fmi2GetDirectionalDerivative refused: known %s is not a state or an input (the "
                        "knowns are the continuous states and the inputs)", ffm_var_name(s->d, v));
        if (!isfinite(dvKnown[j]))
            return sayf(c, fmi2Error, "fmi2GetDirectionalDerivative refused: dvKnown[%zu] (%s) = %g is not finite", j,
                        ffm_var_name(s->d, v), dvKnown[j]);
        known[j] = *v;
    }
    if (s->phase == FFM_ST_INIT) ffm_preview(s);
    if (ffm_directional(s, unknown, nUnknown, known, nKnown, dvKnown, dvUnknown) != FFM_OK)
        return sayf(c, fmi2Error, "fmi2GetDirectionalDerivative failed: %s", s->msg);
    return fmi2OK;
}

/* ------------------------------------------------------------------ co-simulation */
fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    int rc;
    GUARD(comp, fmi2DoStep, FFM_ST_STEP_COMPLETE, 0);
    (void)noSetFMUStatePriorToCurrentPoint;
    rc = ffm_do_step(s, currentCommunicationPoint, communicationStepSize);
    if (rc == FFM_OK) return fmi2OK;
    if (rc == FFM_DISCARD) {
        s->phase = FFM_ST_STEP_FAILED;
        return say(c, fmi2Discard, s->msg);
    }
    /* a refused step changed nothing: the instance stays in Step Complete (docs/fmu-status.md) */
    return say(c, fmi2Error, s->msg);
}

/* derivatives, fmi2CancelStep and the status functions (fmi2_cosim.h) */
#define FMI2_COSIM_MASK_INPUT_DERIVATIVES (FFM_ST_INSTANTIATED | FFM_ST_INIT | FFM_ST_STEP_COMPLETE)
#define FMI2_COSIM_MASK_OUTPUT_DERIVATIVES (FFM_ST_STEP_COMPLETE | FFM_ST_STEP_FAILED | FFM_ST_TERMINATED | FFM_ST_ERROR)
#define FMI2_COSIM_MASK_NEVER 0
#define FMI2_COSIM_MASK_STATUS (FFM_ST_STEP_COMPLETE | FFM_ST_STEP_FAILED | FFM_ST_TERMINATED)
#define FMI2_COSIM_GUARD(fn, which) GUARD(comp, fn, FMI2_COSIM_MASK_##which, 0)
#define FMI2_COSIM_LOG (&c->log)
/* after a tumble: the step's end (the state the outputs show); a discarded step ends the run */
#define FMI2_COSIM_TIME (s->t)
#define FMI2_COSIM_TERMINATED (s->phase == FFM_ST_STEP_FAILED ? fmi2True : fmi2False)
#include "fmi2_cosim.h"
FMI2_COSIM_FUNCTIONS

/* ------------------------------------------------------------------ model exchange */
fmi2Status fmi2EnterEventMode(fmi2Component comp) {
    GUARD(comp, fmi2EnterEventMode, 0, FFM_ST_EVENT | FFM_ST_CONT);
    s->phase = FFM_ST_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component comp, fmi2EventInfo *eventInfo) {
    int changed, terminate, next_defined;
    double next = 0.0;
    GUARD(comp, fmi2NewDiscreteStates, 0, FFM_ST_EVENT);
    NOT_NULL(eventInfo, "fmi2NewDiscreteStates", "eventInfo");
    if (ffm_event_update(s, &changed, &terminate, &next_defined, &next) != FFM_OK) {
        fmic_join(s->error_cause, sizeof s->error_cause, "fmi2NewDiscreteStates returned fmi2Error: ", s->msg);
        s->phase = FFM_ST_ERROR;
        return say(c, fmi2Error, s->msg);
    }
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = terminate ? fmi2True : fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = changed ? fmi2True : fmi2False;
    eventInfo->nextEventTimeDefined = next_defined ? fmi2True : fmi2False;
    eventInfo->nextEventTime = next_defined ? next : 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component comp) {
    GUARD(comp, fmi2EnterContinuousTimeMode, 0, FFM_ST_EVENT);
    s->phase = FFM_ST_CONT;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component comp, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    GUARD(comp, fmi2CompletedIntegratorStep, 0, FFM_ST_CONT);
    (void)noSetFMUStatePriorToCurrentPoint;
    NOT_NULL(enterEventMode, "fmi2CompletedIntegratorStep", "enterEventMode");
    NOT_NULL(terminateSimulation, "fmi2CompletedIntegratorStep", "terminateSimulation");
    *enterEventMode = fmi2False;        /* no step events: time events and the tumble indicator only */
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component comp, fmi2Real time) {
    GUARD(comp, fmi2SetTime, 0, FFM_ST_EVENT | FFM_ST_CONT);
    return (fmi2Status)ffm_set_time(&c->log, s, "fmi2SetTime", time);
}

fmi2Status fmi2SetContinuousStates(fmi2Component comp, const fmi2Real x[], size_t nx) {
    GUARD(comp, fmi2SetContinuousStates, 0, FFM_ST_CONT);
    return (fmi2Status)ffm_set_states(&c->log, s, "fmi2SetContinuousStates", "x", x, nx);
}

fmi2Status fmi2GetDerivatives(fmi2Component comp, fmi2Real derivatives[], size_t nx) {
    GUARD(comp, fmi2GetDerivatives, 0, FFM_ST_EVENT | FFM_ST_CONT | FFM_ST_TERMINATED | FFM_ST_ERROR);
    return (fmi2Status)ffm_get_derivatives(&c->log, s, "fmi2GetDerivatives", "derivatives", derivatives, nx);
}

fmi2Status fmi2GetEventIndicators(fmi2Component comp, fmi2Real eventIndicators[], size_t ni) {
    GUARD(comp, fmi2GetEventIndicators, 0, GET_ME);
    return (fmi2Status)ffm_get_indicators(&c->log, s, "fmi2GetEventIndicators", "eventIndicators", eventIndicators,
                                          ni);
}

fmi2Status fmi2GetContinuousStates(fmi2Component comp, fmi2Real x[], size_t nx) {
    GUARD(comp, fmi2GetContinuousStates, 0, GET_ME);
    return (fmi2Status)ffm_get_states(&c->log, s, "fmi2GetContinuousStates", "x", x, nx);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component comp, fmi2Real x_nominal[], size_t nx) {
    GUARD(comp, fmi2GetNominalsOfContinuousStates, 0,
          FFM_ST_INSTANTIATED | FFM_ST_EVENT | FFM_ST_CONT | FFM_ST_TERMINATED | FFM_ST_ERROR);
    return (fmi2Status)ffm_get_nominals(&c->log, s, "fmi2GetNominalsOfContinuousStates", "x_nominal", x_nominal, nx);
}
