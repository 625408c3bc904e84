/* The FMI 3.0 interface (Model Exchange and Co-Simulation) of a native flexfmu spacecraft FMU.
 *
 * The instance logic is ffm_instance.c's, shared with the FMI 2.0 wrapper (../fmi2/fmi2_api.c);
 * this file maps FMI 3.0 calls, values, statuses and states onto it:
 *
 * - the ffm states (ffm_instance.h) stand for the FMI 3.0 ones: Instantiated, Initialization
 *   Mode, Event Mode and Continuous-Time Mode (model exchange), Step Mode (co-simulation),
 *   Terminated, Error; FFM_ST_STEP_FAILED is Step Mode after a doStep that asked the importer
 *   to end the run (terminateSimulation, the tumble limit): only gets, state functions,
 *   fmi3Terminate, fmi3Reset and fmi3FreeInstance remain allowed, as FMI 2.0's Step Failed;
 * - value references 0 .. n_vars - 1 are the FMI 2.0 FMU's (ffm.h); two more follow: the
 *   independent variable `time` (FMI 3.0 requires one) and `tumble_margin`, the event
 *   indicator's variable (FMI 3.0 declares event indicators as variables);
 * - doStep: an integration failure is fmi3Discard with lastSuccessfulTime the step's start
 *   (the state is unchanged: the importer may retry a smaller step); a step that ends beyond
 *   the tumble limit returns fmi3OK with terminateSimulation = true (the outputs show the
 *   state at the step's end; the message says why, whatever the logging settings).
 *
 * A call the instance's state does not allow is refused with fmi3Error and a logged "<call>
 * refused: not allowed in state <state> (FMI 3.0 <interface> allows it in: ...)", and changes
 * nothing.  Bad value references, types and values are refused with the variable's name; a
 * set with one bad entry sets none.  Clocks, structural parameters, intermediate updates,
 * scheduled execution and event mode in co-simulation are not provided: their functions
 * refuse with a message that says so (an empty call returns fmi3OK; fmi3_absent.h).  What every
 * wrapper does alike (logging, state names, FMU states) is ../fmi_common/fmi_common.c's, what
 * both spacecraft wrappers do alike ../fmi2/ffm_wrap.c's.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "ffm_instance.h"
#include "ffm_wrap.h"
#include "fmi_common.h"

/* ------------------------------------------------------------------ log categories */
static const char *const CATEGORY[] = {"logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError",
                                       "logStatusFatal", "logAll"};

typedef struct fmi3_inst {
    ffm_inst *s;
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment env;
    fmic_logger log;
} fmi3_inst;

static void emit(const void *host, int status, const char *category, const char *message) {
    const fmi3_inst *c = (const fmi3_inst *)host;
    c->logger(c->env, (fmi3Status)status, category, message);
}

#define say(c, status, message) ((fmi3Status)fmic_say(&(c)->log, (status), (message)))
#define sayf(c, status, ...) ((fmi3Status)fmic_sayf(&(c)->log, (status), __VA_ARGS__))

/* ------------------------------------------------------------------ the state machine */
#define STEP_MODE (FFM_ST_STEP_COMPLETE | FFM_ST_STEP_FAILED)
#define ALL_CS (FFM_ST_INSTANTIATED | FFM_ST_INIT | STEP_MODE | FFM_ST_TERMINATED | FFM_ST_ERROR)
#define ALL_ME (FFM_ST_INSTANTIATED | FFM_ST_INIT | FFM_ST_EVENT | FFM_ST_CONT | FFM_ST_TERMINATED | FFM_ST_ERROR)
#define GET_CS (FFM_ST_INIT | STEP_MODE | FFM_ST_TERMINATED | FFM_ST_ERROR)
#define GET_ME (FFM_ST_INIT | FFM_ST_EVENT | FFM_ST_CONT | FFM_ST_TERMINATED | FFM_ST_ERROR)
/* FMU states: every state with a model to save (FMI 3.0 excludes Instantiated only for the
 * functions that need a state, so do we) */
#define STATE_CS ALL_CS
#define STATE_ME ALL_ME

#define GUARD(inst, function, mask_cs, mask_me) \
    fmi3_inst *c = (fmi3_inst *)(inst); \
    ffm_inst *s; \
    if (!c) return fmi3Error; \
    s = c->s; \
    if (!(s->phase & (s->is_me ? (mask_me) : (mask_cs)))) \
        return (fmi3Status)ffm_wrong_state(&c->log, s, #function, 3, s->is_me ? (mask_me) : (mask_cs))

#define NOT_NULL(p, function, what) \
    if (!(p)) return sayf(c, fmi3Error, "%s refused: %s is a NULL pointer", function, what)

/* ------------------------------------------------------------------ the extra variables */
/* value references after the FMI 2.0 table (ffm.h) */
#define VR_TIME(d) ((fmi3ValueReference)(d)->n_vars)
#define VR_MARGIN(d) ((fmi3ValueReference)(d)->n_vars + 1u)
#define N_VR(d) ((fmi3ValueReference)(d)->n_vars + 2u)

/* ------------------------------------------------------------------ instances */
const char *fmi3GetVersion(void) { return fmi3Version; }

static void log_early(fmi3LogMessageCallback logger, fmi3InstanceEnvironment env, const char *message) {
    if (logger) logger(env, fmi3Error, "logStatusError", message);
}

static fmi3Instance instantiate(const char *function, fmi3String instanceName, fmi3String token, int is_me,
                                fmi3Boolean loggingOn, fmi3InstanceEnvironment env, fmi3LogMessageCallback logger) {
    char err[FFM_MESSAGE_SIZE], msg[FFM_MESSAGE_SIZE + 256];
    fmi3_inst *c;
    if (!instanceName) {
        snprintf(msg, sizeof msg, "%s refused: instanceName is NULL", function);
        log_early(logger, env, msg);
        return NULL;
    }
    if (fmic_token_problem(msg, sizeof msg, function, "instantiationToken", token, ffm_model.guid,
                           ffm_model.model_identifier)) {
        log_early(logger, env, msg);
        return NULL;
    }
    c = (fmi3_inst *)calloc(1, sizeof *c);
    if (!c) {
        snprintf(msg, sizeof msg, "%s failed: out of memory", function);
        log_early(logger, env, msg);
        return NULL;
    }
    c->logger = logger;
    c->env = env;
    fmic_logger_init(&c->log, logger ? emit : NULL, c, CATEGORY, 6, loggingOn);
    c->s = ffm_new(&ffm_model, is_me, fmic_log, &c->log, err, sizeof err);
    if (!c->s) {
        snprintf(msg, sizeof msg, "%s failed: %s", function, err);
        log_early(logger, env, msg);
        free(c);
        return NULL;
    }
    return c;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)resourcePath;                 /* the model's data is compiled in (ffm.h) */
    (void)visible;
    return instantiate("fmi3InstantiateModelExchange", instanceName, instantiationToken, 1, loggingOn,
                       instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed;           /* doStep never returns early: allowed or not, nothing changes */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    if (eventModeUsed) {
        log_early(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation refused: eventModeUsed = true, but "
                  "this FMU has no event mode in co-simulation (hasEventMode = false; its deployment events are "
                  "handled inside doStep)");
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        log_early(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation refused: requiredIntermediateVariables "
                  "given, but this FMU provides no intermediate update (providesIntermediateUpdate = false)");
        return NULL;
    }
    return instantiate("fmi3InstantiateCoSimulation", instanceName, instantiationToken, 0, loggingOn,
                       instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    log_early(logMessage, instanceEnvironment, "fmi3InstantiateScheduledExecution refused: this FMU supports Model "
              "Exchange and Co-Simulation, not Scheduled Execution");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    fmi3_inst *c = (fmi3_inst *)instance;
    if (!c) return;
    ffm_free(c->s);
    free(c);
}

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    GUARD(instance, fmi3SetDebugLogging, ALL_CS, ALL_ME);
    (void)s;
    return (fmi3Status)fmic_set_debug_logging(&c->log, "fmi3SetDebugLogging", loggingOn, nCategories, categories);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    GUARD(instance, fmi3EnterInitializationMode, FFM_ST_INSTANTIATED, FFM_ST_INSTANTIATED);
    (void)stopTimeDefined;
    (void)stopTime;
    if (!isfinite(startTime))
        return sayf(c, fmi3Error, "fmi3EnterInitializationMode refused: startTime = %g s is not finite", startTime);
    s->t0 = s->t = startTime;
    s->tol_defined = toleranceDefined;
    s->tol = tolerance;
    s->phase = FFM_ST_INIT;
    s->preview_ok = 0;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    GUARD(instance, fmi3ExitInitializationMode, FFM_ST_INIT, FFM_ST_INIT);
    return (fmi3Status)ffm_exit_initialization(&c->log, s, "fmi3ExitInitializationMode", 3);
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    GUARD(instance, fmi3EnterEventMode, 0, FFM_ST_EVENT | FFM_ST_CONT);
    s->phase = FFM_ST_EVENT;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    GUARD(instance, fmi3Terminate, STEP_MODE, FFM_ST_EVENT | FFM_ST_CONT);
    s->phase = FFM_ST_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    GUARD(instance, fmi3Reset, ALL_CS, ALL_ME);
    ffm_reset(s);
    s->phase = FFM_ST_INSTANTIATED;
    return fmi3OK;
}

/* ------------------------------------------------------------------ variables */
enum { T_FLOAT64 = 0, T_BOOLEAN = 1, T_OTHER = 2 };

static const char *var_name(const ffm_desc *d, fmi3ValueReference vr) {
    if (vr == VR_TIME(d)) return "time";
    if (vr == VR_MARGIN(d)) return "tumble_margin";
    return ffm_var_name(d, d->vars + vr);
}

static int var_type(const ffm_desc *d, fmi3ValueReference vr) {
    const ffm_var *v;
    if (vr >= (fmi3ValueReference)d->n_vars) return T_FLOAT64;
    v = d->vars + vr;
    return v->kind == FFM_VAR_PARAM && d->params[v->index].type == FFM_BOOLEAN ? T_BOOLEAN : T_FLOAT64;
}

static const char *type_name(int typ) { return typ == T_FLOAT64 ? "Float64" : typ == T_BOOLEAN ? "Boolean" : "?"; }

/* 0 when vr is a variable of type typ, else the reason in why */
static int lookup(const fmi3_inst *c, const char *function, fmi3ValueReference vr, int typ, const char *typ_name,
                  char *why, size_t cap) {
    const ffm_desc *d = c->s->d;
    if (vr >= N_VR(d)) {
        snprintf(why, cap, "%s: no variable has value reference %u", function, (unsigned)vr);
        return 1;
    }
    if (var_type(d, vr) != typ) {
        snprintf(why, cap, "%s: %s (value reference %u) is a %s variable, not %s", function, var_name(d, vr),
                 (unsigned)vr, type_name(var_type(d, vr)), typ_name);
        return 1;
    }
    return 0;
}

/* every variable is a scalar: nValues must be nValueReferences */
static fmi3Status check_values(const fmi3_inst *c, const char *function, size_t nvr, size_t nvalues) {
    if (nvr == nvalues) return fmi3OK;
    return sayf(c, fmi3Error, "%s refused: %zu values for %zu value references (every variable of this FMU is a "
                "scalar: one value each)", function, nvalues, nvr);
}

/* why vr cannot be set to value now, or NULL */
static const char *set_problem(fmi3_inst *c, const char *function, fmi3ValueReference vr, double value, char *why,
                               size_t cap) {
    const ffm_desc *d = c->s->d;
    if (vr < (fmi3ValueReference)d->n_vars) return ffm_set_problem(c->s, 3, function, d->vars + vr, value, why, cap);
    snprintf(why, cap, "%s: %s is %s: it cannot be set%s", function, var_name(d, vr),
             vr == VR_TIME(d) ? "the independent variable" : "a local variable (the event indicator)",
             vr == VR_TIME(d) ? " (model exchange: fmi3SetTime)" : "");
    return why;
}

static double value_at(const void *values, int typ, size_t i) {
    return typ == T_BOOLEAN ? (((const fmi3Boolean *)values)[i] ? 1.0 : 0.0) : ((const fmi3Float64 *)values)[i];
}

static fmi3Status set_values(fmi3_inst *c, const char *function, const fmi3ValueReference vr[], size_t nvr,
                             const void *values, int typ) {
    ffm_inst *s = c->s;
    char problems[FFM_MESSAGE_SIZE] = "", why[512];
    for (size_t i = 0; i < nvr; i++) {
        if (lookup(c, function, vr[i], typ, type_name(typ), why, sizeof why) == 0) {
            const char *p = set_problem(c, function, vr[i], value_at(values, typ, i), why, sizeof why);
            if (p) fmic_add(problems, sizeof problems, p);
        } else {
            fmic_add(problems, sizeof problems, why);
        }
    }
    if (problems[0]) return sayf(c, fmi3Error, "%s; nothing set", problems);
    for (size_t i = 0; i < nvr; i++)
        if (ffm_apply(&c->log, s, function, s->d->vars + vr[i], value_at(values, typ, i)) != FMIC_OK) return fmi3Error;
    ffm_values_changed(s);
    return fmi3OK;
}

/* FMI 3.0: Float64 inputs also in Continuous-Time Mode; parameters in Step Mode only before a
 * requested termination */
#define SET_CS (FFM_ST_INSTANTIATED | FFM_ST_INIT | FFM_ST_STEP_COMPLETE)
#define ME_SET_REAL (FFM_ST_INSTANTIATED | FFM_ST_INIT | FFM_ST_EVENT | FFM_ST_CONT)
#define ME_SET_OTHER (FFM_ST_INSTANTIATED | FFM_ST_INIT | FFM_ST_EVENT)

#define SET_GUARD(function, me_mask) \
    GUARD(instance, function, SET_CS, (me_mask)); \
    if (nValueReferences > 0) { \
        NOT_NULL(valueReferences, #function, "valueReferences"); \
        NOT_NULL(values, #function, "values"); \
    } \
    if (check_values(c, #function, nValueReferences, nValues) != fmi3OK) return fmi3Error

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues) {
    SET_GUARD(fmi3SetFloat64, ME_SET_REAL);
    return set_values(c, "fmi3SetFloat64", valueReferences, nValueReferences, values, T_FLOAT64);
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Boolean values[], size_t nValues) {
    SET_GUARD(fmi3SetBoolean, ME_SET_OTHER);
    return set_values(c, "fmi3SetBoolean", valueReferences, nValueReferences, values, T_BOOLEAN);
}

/* a type this FMU has no variables of: every value reference is a reason */
static fmi3Status refuse_all(fmi3_inst *c, const char *function, const fmi3ValueReference vr[], size_t nvr,
                             const char *typ_name, const char *tail) {
    char why[512], problems[FFM_MESSAGE_SIZE] = "";
    if (nvr == 0) return fmi3OK;
    if (!vr) return sayf(c, fmi3Error, "%s refused: valueReferences is a NULL pointer", function);
    for (size_t i = 0; i < nvr; i++) {
        lookup(c, function, vr[i], T_OTHER, typ_name, why, sizeof why);
        fmic_add(problems, sizeof problems, why);
    }
    return sayf(c, fmi3Error, "%s%s", problems, tail);
}

/* the setters and getters of the types without variables (fmi3_absent.h) */
#define FMI3_ABSENT_SET_GUARD(fn) GUARD(instance, fn, SET_CS, ME_SET_OTHER)
#define FMI3_ABSENT_GET_GUARD(fn) GUARD(instance, fn, GET_CS, GET_ME)
#define FMI3_ABSENT_REFUSE(fn, type_name, tail) refuse_all(c, fn, valueReferences, nValueReferences, type_name, tail)
#include "fmi3_absent.h"

FMI3_NO_COMMON_TYPES
FMI3_NO_SET_GET(Int32, fmi3Int32, 0)

/* the value of vr (its evaluation done by ffm_prepare_get) */
static double value_of(const ffm_inst *s, fmi3ValueReference vr) {
    if (vr == VR_TIME(s->d)) return s->t;
    if (vr == VR_MARGIN(s->d)) return ffm_event_indicator(s);
    return ffm_value_of(s, s->d->vars + vr);
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues) {
    char why[512], problems[FFM_MESSAGE_SIZE] = "";
    fmi3Status st;
    GUARD(instance, fmi3GetFloat64, GET_CS, GET_ME);
    if (check_values(c, "fmi3GetFloat64", nValueReferences, nValues) != fmi3OK) return fmi3Error;
    if (nValueReferences == 0) return fmi3OK;
    NOT_NULL(valueReferences, "fmi3GetFloat64", "valueReferences");
    NOT_NULL(values, "fmi3GetFloat64", "values");
    st = (fmi3Status)ffm_prepare_get(&c->log, s, valueReferences, nValueReferences);
    for (size_t i = 0; i < nValueReferences; i++) {
        if (lookup(c, "fmi3GetFloat64", valueReferences[i], T_FLOAT64, "Float64", why, sizeof why) == 0) {
            values[i] = value_of(s, valueReferences[i]);
        } else {
            values[i] = NAN;
            fmic_add(problems, sizeof problems, why);
        }
    }
    if (problems[0]) return say(c, fmi3Error, problems);
    return st;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Boolean values[], size_t nValues) {
    char why[512], problems[FFM_MESSAGE_SIZE] = "";
    GUARD(instance, fmi3GetBoolean, GET_CS, GET_ME);
    if (check_values(c, "fmi3GetBoolean", nValueReferences, nValues) != fmi3OK) return fmi3Error;
    if (nValueReferences == 0) return fmi3OK;
    NOT_NULL(valueReferences, "fmi3GetBoolean", "valueReferences");
    NOT_NULL(values, "fmi3GetBoolean", "values");
    for (size_t i = 0; i < nValueReferences; i++) {
        if (lookup(c, "fmi3GetBoolean", valueReferences[i], T_BOOLEAN, "Boolean", why, sizeof why) == 0) {
            values[i] = s->par[s->d->vars[valueReferences[i]].index] != 0.0;
        } else {
            values[i] = fmi3False;
            fmic_add(problems, sizeof problems, why);
        }
    }
    return problems[0] ? say(c, fmi3Error, problems) : fmi3OK;
}

/* ------------------------------------------------------------------ clocks, configuration */
/* fmi3_absent.h: no state allows fmi3GetClock and fmi3SetClock (there is no clock to tick) */
#define FMI3_ABSENT_CLOCK_GUARD(fn) GUARD(instance, fn, ALL_CS, ALL_ME)
#define FMI3_ABSENT_CLOCK_RW_GUARD(fn) GUARD(instance, fn, 0, 0)
#define FMI3_ABSENT_NO_CLOCKS(fn) (fmi3Status)fmic_not_provided(&c->log, fn, nValueReferences, "this FMU has no clocks")
FMI3_NO_CLOCKS

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    GUARD(instance, fmi3ActivateModelPartition, 0, 0);
    (void)clockReference;
    (void)activationTime;
    return fmi3Error;           /* unreachable: no state of an ME or CS instance allows it */
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    GUARD(instance, fmi3EnterConfigurationMode, FFM_ST_INSTANTIATED, FFM_ST_INSTANTIATED);
    return say(c, fmi3Error, "fmi3EnterConfigurationMode refused: this FMU has no structural parameters (stiffening "
               "is fixed at build time: rebuild the FMU to change it)");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    GUARD(instance, fmi3ExitConfigurationMode, 0, 0);
    return fmi3Error;           /* unreachable: configuration mode is never entered */
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    GUARD(instance, fmi3EvaluateDiscreteStates, 0, 0);
    return fmi3Error;           /* unreachable: providesEvaluateDiscreteStates = false */
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    GUARD(instance, fmi3GetNumberOfVariableDependencies, ALL_CS & ~FFM_ST_INSTANTIATED, ALL_ME & ~FFM_ST_INSTANTIATED);
    (void)valueReference;
    if (nDependencies) *nDependencies = 0;
    return say(c, fmi3Error, "fmi3GetNumberOfVariableDependencies refused: this FMU provides no per-element "
               "dependencies (providesPerElementDependencies = false; its variables are scalars: read the "
               "ModelStructure of modelDescription.xml)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    GUARD(instance, fmi3GetVariableDependencies, ALL_CS & ~FFM_ST_INSTANTIATED, ALL_ME & ~FFM_ST_INSTANTIATED);
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    return say(c, fmi3Error, "fmi3GetVariableDependencies refused: this FMU provides no per-element dependencies "
               "(providesPerElementDependencies = false)");
}

/* ------------------------------------------------------------------ FMU states (fmi_common.c) */
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    GUARD(instance, fmi3GetFMUState, STATE_CS, STATE_ME);
    return (fmi3Status)fmic_get_state(&c->log, 3, &ffm_state_ops, s, FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    GUARD(instance, fmi3SetFMUState, STATE_CS, STATE_ME);
    NOT_NULL(FMUState, "fmi3SetFMUState", "the FMU state");
    return (fmi3Status)fmic_set_state(&c->log, 3, &ffm_state_ops, s, FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    GUARD(instance, fmi3FreeFMUState, STATE_CS, STATE_ME);
    return (fmi3Status)fmic_free_state(&c->log, 3, &ffm_state_ops, s, FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    GUARD(instance, fmi3SerializedFMUStateSize, STATE_CS, STATE_ME);
    return (fmi3Status)fmic_state_size(&c->log, 3, &ffm_state_ops, s, FMUState, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    GUARD(instance, fmi3SerializeFMUState, STATE_CS, STATE_ME);
    return (fmi3Status)fmic_serialize_state(&c->log, 3, &ffm_state_ops, s, FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    GUARD(instance, fmi3DeserializeFMUState, STATE_CS, STATE_ME);
    return (fmi3Status)fmic_deserialize_state(&c->log, 3, &ffm_state_ops, s, serializedState, size, FMUState);
}

/* ------------------------------------------------------------------ directional derivatives */
#define MAX_DD 512

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    ffm_var unknown[MAX_DD], known[MAX_DD];
    char why[512];
    const char *fn = "fmi3GetDirectionalDerivative";
    GUARD(instance, fmi3GetDirectionalDerivative, GET_CS, GET_ME);
    if (nSeed != nKnowns || nSensitivity != nUnknowns)
        return sayf(c, fmi3Error, "%s refused: %zu seeds for %zu knowns and %zu sensitivities for %zu unknowns (every "
                    "variable is a scalar: one each)", fn, nSeed, nKnowns, nSensitivity, nUnknowns);
    if (nUnknowns == 0) return fmi3OK;
    NOT_NULL(unknowns, fn, "unknowns");
    NOT_NULL(sensitivity, fn, "sensitivity");
    if (nKnowns) {
        NOT_NULL(knowns, fn, "knowns");
        NOT_NULL(seed, fn, "seed");
    }
    if (nUnknowns > MAX_DD || nKnowns > MAX_DD)
        return sayf(c, fmi3Error, "%s refused: %zu unknowns and %zu knowns; at most %d each per call", fn, nUnknowns,
                    nKnowns, MAX_DD);
    for (size_t i = 0; i < nUnknowns; i++) {
        const ffm_var *v;
        if (lookup(c, fn, unknowns[i], T_FLOAT64, "Float64", why, sizeof why)) return sayf(c, fmi3Error, "%s", why);
        v = unknowns[i] < (fmi3ValueReference)s->d->n_vars ? s->d->vars + unknowns[i] : NULL;
        if (!v || (v->kind != FFM_VAR_DERIV && v->kind != FFM_VAR_OUTPUT && v->kind != FFM_VAR_STATE))
            return sayf(c, fmi3Error, "%s refused: unknown %s is not an output, a state derivative or a state", fn,
                        var_name(s->d, unknowns[i]));
        unknown[i] = *v;
    }
    for (size_t j = 0; j < nKnowns; j++) {
        const ffm_var *v;
        if (lookup(c, fn, knowns[j], T_FLOAT64, "Float64", why, sizeof why)) return sayf(c, fmi3Error, "%s", why);
        v = knowns[j] < (fmi3ValueReference)s->d->n_vars ? s->d->vars + knowns[j] : NULL;
        if (!v || (v->kind != FFM_VAR_STATE && v->kind != FFM_VAR_INPUT))
            return sayf(c, fmi3Error, "%s refused: known %s is not a state or an input (the knowns are the "
                        "continuous states and the inputs)", fn, var_name(s->d, knowns[j]));
        if (!isfinite(seed[j]))
            return sayf(c, fmi3Error, "%s refused: seed[%zu] (%s) = %g is not finite", fn, j,
                        var_name(s->d, knowns[j]), seed[j]);
        known[j] = *v;
    }
    if (s->phase == FFM_ST_INIT) ffm_preview(s);
    if (ffm_directional(s, unknown, nUnknowns, known, nKnowns, seed, sensitivity) != FFM_OK)
        return sayf(c, fmi3Error, "%s failed: %s", fn, s->msg);
    return fmi3OK;
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    GUARD(instance, fmi3GetAdjointDerivative, GET_CS, GET_ME);
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return say(c, fmi3Error, "fmi3GetAdjointDerivative refused: this FMU provides directional derivatives only "
               "(providesAdjointDerivatives = false)");
}

/* ------------------------------------------------------------------ co-simulation */
fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    GUARD(instance, fmi3EnterStepMode, 0, 0);
    return fmi3Error;           /* unreachable: event mode is refused at instantiation (hasEventMode = false) */
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    GUARD(instance, fmi3GetOutputDerivatives, STEP_MODE | FFM_ST_TERMINATED | FFM_ST_ERROR, 0);
    (void)valueReferences;
    (void)orders;
    for (size_t i = 0; values && i < nValues; i++) values[i] = 0.0;
    if (nValueReferences == 0) return fmi3OK;
    return say(c, fmi3Error, "fmi3GetOutputDerivatives refused: this FMU provides no output derivatives "
               "(maxOutputDerivativeOrder = 0)");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime) {
    int rc;
    GUARD(instance, fmi3DoStep, FFM_ST_STEP_COMPLETE, 0);
    (void)noSetFMUStatePriorToCurrentPoint;
    NOT_NULL(eventHandlingNeeded, "fmi3DoStep", "eventHandlingNeeded");
    NOT_NULL(terminateSimulation, "fmi3DoStep", "terminateSimulation");
    NOT_NULL(earlyReturn, "fmi3DoStep", "earlyReturn");
    NOT_NULL(lastSuccessfulTime, "fmi3DoStep", "lastSuccessfulTime");
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    rc = ffm_do_step(s, currentCommunicationPoint, communicationStepSize);
    *lastSuccessfulTime = s->t;
    if (rc == FFM_OK) return fmi3OK;
    if (rc == FFM_DISCARD && s->t > currentCommunicationPoint) {
        /* the step was taken and ended beyond the tumble limit: the run is over */
        s->phase = FFM_ST_STEP_FAILED;
        *terminateSimulation = fmi3True;
        fmic_log(&c->log, fmi3Warning, 1, "logStatusWarning", s->msg);
        return fmi3OK;
    }
    if (rc == FFM_DISCARD) return say(c, fmi3Discard, s->msg);     /* nothing advanced: retry a smaller step */
    /* a refused step changed nothing: the instance stays in Step Mode */
    return say(c, fmi3Error, s->msg);
}

/* ------------------------------------------------------------------ model exchange */
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    int changed, terminate, next_defined;
    double next = 0.0;
    GUARD(instance, fmi3UpdateDiscreteStates, 0, FFM_ST_EVENT);
    if (ffm_event_update(s, &changed, &terminate, &next_defined, &next) != FFM_OK) {
        fmic_join(s->error_cause, sizeof s->error_cause, "fmi3UpdateDiscreteStates returned fmi3Error: ", s->msg);
        s->phase = FFM_ST_ERROR;
        return say(c, fmi3Error, s->msg);
    }
    /* FMI 3.0: every output argument may be NULL (the importer does not want it) */
    if (discreteStatesNeedUpdate) *discreteStatesNeedUpdate = fmi3False;
    if (terminateSimulation) *terminateSimulation = terminate ? fmi3True : fmi3False;
    if (nominalsOfContinuousStatesChanged) *nominalsOfContinuousStatesChanged = fmi3False;
    if (valuesOfContinuousStatesChanged) *valuesOfContinuousStatesChanged = changed ? fmi3True : fmi3False;
    if (nextEventTimeDefined) *nextEventTimeDefined = next_defined ? fmi3True : fmi3False;
    if (nextEventTime) *nextEventTime = next_defined ? next : 0.0;
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    GUARD(instance, fmi3EnterContinuousTimeMode, 0, FFM_ST_EVENT);
    s->phase = FFM_ST_CONT;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    GUARD(instance, fmi3CompletedIntegratorStep, 0, FFM_ST_CONT);
    (void)noSetFMUStatePriorToCurrentPoint;
    NOT_NULL(enterEventMode, "fmi3CompletedIntegratorStep", "enterEventMode");
    NOT_NULL(terminateSimulation, "fmi3CompletedIntegratorStep", "terminateSimulation");
    *enterEventMode = fmi3False;        /* no step events: time events and the tumble indicator only */
    *terminateSimulation = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    GUARD(instance, fmi3SetTime, 0, FFM_ST_EVENT | FFM_ST_CONT);
    return (fmi3Status)ffm_set_time(&c->log, s, "fmi3SetTime", time);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    GUARD(instance, fmi3SetContinuousStates, 0, FFM_ST_CONT);
    return (fmi3Status)ffm_set_states(&c->log, s, "fmi3SetContinuousStates", "continuousStates", continuousStates,
                                      nContinuousStates);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    GUARD(instance, fmi3GetContinuousStateDerivatives, 0, GET_ME);
    return (fmi3Status)ffm_get_derivatives(&c->log, s, "fmi3GetContinuousStateDerivatives", "derivatives",
                                           derivatives, nContinuousStates);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    GUARD(instance, fmi3GetEventIndicators, 0, GET_ME);
    return (fmi3Status)ffm_get_indicators(&c->log, s, "fmi3GetEventIndicators", "eventIndicators", eventIndicators,
                                          nEventIndicators);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    GUARD(instance, fmi3GetContinuousStates, 0, GET_ME);
    return (fmi3Status)ffm_get_states(&c->log, s, "fmi3GetContinuousStates", "continuousStates", continuousStates,
                                      nContinuousStates);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates) {
    GUARD(instance, fmi3GetNominalsOfContinuousStates, 0, ALL_ME);
    return (fmi3Status)ffm_get_nominals(&c->log, s, "fmi3GetNominalsOfContinuousStates", "nominals", nominals,
                                        nContinuousStates);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    GUARD(instance, fmi3GetNumberOfEventIndicators, 0, ALL_ME);
    NOT_NULL(nEventIndicators, "fmi3GetNumberOfEventIndicators", "nEventIndicators");
    *nEventIndicators = 1;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    GUARD(instance, fmi3GetNumberOfContinuousStates, 0, ALL_ME);
    NOT_NULL(nContinuousStates, "fmi3GetNumberOfContinuousStates", "nContinuousStates");
    *nContinuousStates = (size_t)s->d->size;
    return fmi3OK;
}
