/* The FMI 3.0 co-simulation layer of the small native flexfmu FMUs (sfm.h), the FMI 3.0 twin of
 * sfm_fmi2.c over the same core (sfm_common.c, ../fmi_common/fmi_common.c) and models
 * (orbit_model.c, controller_model.c), with the same words:
 *
 * - value references 0 .. n_vars - 1 are the FMI 2.0 FMU's; one more follows, the independent
 *   variable `time` (FMI 3.0 requires one); Real variables are Float64, Integer ones Int32;
 * - the states are Instantiated, Initialization Mode, Step Mode, Terminated and Error; a call the
 *   state does not allow is refused with fmi3Error and "<call> refused: not allowed in state
 *   <state> (FMI 3.0 co-simulation allows it in: ...)", changing nothing;
 * - co-simulation only, without event mode (hasEventMode = false): model exchange, scheduled
 *   execution and eventModeUsed = true are refused at instantiation; doStep never returns
 *   early, asks for no event handling and never ends the run (these models cannot fail in a
 *   step but by a non-finite input, an fmi3Error naming it);
 * - clocks, structural parameters, directional and adjoint derivatives, output derivatives and
 *   per-element dependencies are not provided: their functions refuse with a message that says
 *   so (an empty call returns fmi3OK; fmi3_absent.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "sfm.h"

static const char *const CATEGORY[] = {"logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal",
                                       "logAll"};

typedef struct sfm_comp3 {
    sfm_inst s;
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment env;
} sfm_comp3;

static void emit(const void *host, int status, const char *category, const char *message) {
    const sfm_comp3 *c = (const sfm_comp3 *)host;
    c->logger(c->env, (fmi3Status)status, category, message);
}

static double at(const void *values, int type, size_t i) {
    return type == SFM_REAL ? ((const fmi3Float64 *)values)[i] : (double)((const fmi3Int32 *)values)[i];
}

static void put(void *values, int type, size_t i, double x) {
    if (type == SFM_REAL)
        ((fmi3Float64 *)values)[i] = x;
    else
        ((fmi3Int32 *)values)[i] = isnan(x) ? 0 : (fmi3Int32)x;
}

static const sfm_layer LAYER = {3, {"Float64", "Int32"}, 1, "valueReferences", "values",
                                0x3354534d46584c46ULL /* "FLXFMST3" */, "native flexfmu FMI 3.0 FMU", "FLXFMST3", at,
                                put};

#define say(status, message) ((fmi3Status)fmic_say(&s->log, (status), (message)))
#define sayf(status, ...) ((fmi3Status)fmic_sayf(&s->log, (status), __VA_ARGS__))

#define GUARD(inst, function, mask) \
    sfm_comp3 *c = (sfm_comp3 *)(inst); \
    sfm_inst *s; \
    if (!c) return fmi3Error; \
    s = &c->s; \
    (void)s; \
    if (!(s->phase & (mask))) return (fmi3Status)sfm_wrong_state(s, #function, (mask))

#define NOT_NULL(p, function, what) \
    if (!(p)) return sayf(fmi3Error, "%s refused: %s is a NULL pointer", function, what)

/* ------------------------------------------------------------------ instances */
const char *fmi3GetVersion(void) { return fmi3Version; }

static void log_early(fmi3LogMessageCallback logger, fmi3InstanceEnvironment env, const char *message) {
    if (logger) logger(env, fmi3Error, "logStatusError", message);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    char msg[SFM_MESSAGE_SIZE + 512], err[SFM_MESSAGE_SIZE + 64];
    sfm_comp3 *c;
    (void)visible;
    (void)resourcePath;                 /* the model's data is compiled in */
    (void)earlyReturnAllowed;           /* doStep never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;           /* no intermediate updates (providesIntermediateUpdate = false) */
    if (!instanceName) {
        log_early(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation refused: instanceName is NULL");
        return NULL;
    }
    if (fmic_token_problem(msg, sizeof msg, "fmi3InstantiateCoSimulation", "instantiationToken", instantiationToken,
                           sfm_model.guid, sfm_model.model_identifier)) {
        log_early(logMessage, instanceEnvironment, msg);
        return NULL;
    }
    if (eventModeUsed) {
        log_early(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation refused: eventModeUsed = true, and "
                  "this FMU has no event mode in co-simulation (hasEventMode = false)");
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        log_early(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation refused: intermediate variables "
                  "were required, and this FMU provides no intermediate updates");
        return NULL;
    }
    c = (sfm_comp3 *)calloc(1, sizeof *c);
    if (!c) {
        log_early(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation failed: out of memory");
        return NULL;
    }
    c->logger = logMessage;
    c->env = instanceEnvironment;
    fmic_logger_init(&c->s.log, logMessage ? emit : NULL, c, CATEGORY, 5, loggingOn != fmi3False);
    if (sfm_init(&c->s, &LAYER, instanceName, err, sizeof err) != SFM_OK) {
        snprintf(msg, sizeof msg, "fmi3InstantiateCoSimulation failed: %s", err);
        log_early(logMessage, instanceEnvironment, msg);
        free(c);
        return NULL;
    }
    return c;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    log_early(logMessage, instanceEnvironment, "fmi3InstantiateModelExchange refused: this FMU is co-simulation "
              "only (it has no continuous states)");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    log_early(logMessage, instanceEnvironment, "fmi3InstantiateScheduledExecution refused: this FMU is "
              "co-simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    sfm_comp3 *c = (sfm_comp3 *)instance;
    if (!c) return;
    sfm_release(&c->s);
    free(c);
}

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    GUARD(instance, fmi3SetDebugLogging, SFM_ST_ALL);
    return (fmi3Status)fmic_set_debug_logging(&s->log, "fmi3SetDebugLogging", loggingOn != fmi3False, nCategories,
                                              categories);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    GUARD(instance, fmi3EnterInitializationMode, SFM_ST_INSTANTIATED);
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    if (sfm_set_start(s, "fmi3EnterInitializationMode", startTime) != FMIC_OK) return fmi3Error;
    s->phase = SFM_ST_INIT;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    GUARD(instance, fmi3ExitInitializationMode, SFM_ST_INIT);
    return (fmi3Status)sfm_exit_initialization(s, "fmi3ExitInitializationMode");
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    GUARD(instance, fmi3EnterEventMode, 0);
    return fmi3Error;           /* unreachable: no state allows it (no event mode) */
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    GUARD(instance, fmi3Terminate, SFM_ST_STEP_COMPLETE);
    s->phase = SFM_ST_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    GUARD(instance, fmi3Reset, SFM_ST_ALL);
    sfm_reset(s);
    return fmi3OK;
}

/* ------------------------------------------------------------------ variables */
/* every variable is a scalar: nValues must be nValueReferences */
static int count_problem(sfm_inst *s, const char *function, size_t nvr, size_t nvalues) {
    if (nvr == nvalues) return FMIC_OK;
    return fmic_sayf(&s->log, FMIC_ERROR, "%s refused: %zu value references and %zu values (every variable is a "
                     "scalar)", function, nvr, nvalues);
}

/* Float64 and Int32, the types of the variables */
#define SET_GET(fn, core, qual, ctype, type, mask) \
    fmi3Status fn(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                  qual ctype values[], size_t nValues) { \
        GUARD(instance, fn, mask); \
        if (count_problem(s, #fn, nValueReferences, nValues) != FMIC_OK) return fmi3Error; \
        return (fmi3Status)core(s, #fn, valueReferences, nValueReferences, values, type); \
    }

SET_GET(fmi3SetFloat64, sfm_set, const, fmi3Float64, SFM_REAL, SFM_ST_SET)
SET_GET(fmi3SetInt32, sfm_set, const, fmi3Int32, SFM_INTEGER, SFM_ST_SET)
SET_GET(fmi3GetFloat64, sfm_get, , fmi3Float64, SFM_REAL, SFM_ST_GET)
SET_GET(fmi3GetInt32, sfm_get, , fmi3Int32, SFM_INTEGER, SFM_ST_GET)

/* the types without variables (fmi3_absent.h) */
#define FMI3_ABSENT_SET_GUARD(fn) GUARD(instance, fn, SFM_ST_SET)
#define FMI3_ABSENT_GET_GUARD(fn) GUARD(instance, fn, SFM_ST_GET)
#define FMI3_ABSENT_REFUSE(fn, type_name, tail) \
    (fmi3Status)sfm_refuse_all(s, fn, valueReferences, nValueReferences, type_name, tail)
#include "fmi3_absent.h"

FMI3_NO_COMMON_TYPES
FMI3_NO_SET_GET(Boolean, fmi3Boolean, fmi3False)

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    GUARD(instance, fmi3GetNumberOfVariableDependencies, SFM_ST_ALL);
    (void)valueReference;
    if (nDependencies) *nDependencies = 0;
    return say(fmi3Error, "fmi3GetNumberOfVariableDependencies refused: this FMU provides no per-element "
               "dependencies (providesPerElementDependencies = false; the modelDescription.xml has them)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    GUARD(instance, fmi3GetVariableDependencies, SFM_ST_ALL);
    (void)dependent, (void)elementIndicesOfDependent, (void)independents, (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    return (fmi3Status)fmic_not_provided(&s->log, "fmi3GetVariableDependencies", nDependencies, "this FMU provides "
                                         "no per-element dependencies (providesPerElementDependencies = false)");
}

/* ------------------------------------------------------------------ FMU states (fmi_common.c) */
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    GUARD(instance, fmi3GetFMUState, SFM_ST_ALL);
    return (fmi3Status)fmic_get_state(&s->log, 3, &sfm_state_ops, s, FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    GUARD(instance, fmi3SetFMUState, SFM_ST_ALL);
    return (fmi3Status)fmic_set_state(&s->log, 3, &sfm_state_ops, s, FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    GUARD(instance, fmi3FreeFMUState, SFM_ST_ALL);
    return (fmi3Status)fmic_free_state(&s->log, 3, &sfm_state_ops, s, FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    GUARD(instance, fmi3SerializedFMUStateSize, SFM_ST_ALL);
    return (fmi3Status)fmic_state_size(&s->log, 3, &sfm_state_ops, s, FMUState, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    GUARD(instance, fmi3SerializeFMUState, SFM_ST_ALL);
    return (fmi3Status)fmic_serialize_state(&s->log, 3, &sfm_state_ops, s, FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    GUARD(instance, fmi3DeserializeFMUState, SFM_ST_ALL);
    return (fmi3Status)fmic_deserialize_state(&s->log, 3, &sfm_state_ops, s, serializedState, size, FMUState);
}

/* ------------------------------------------------------------------ what this FMU does not provide */
#define NO_DERIVATIVE(fn, why) \
    fmi3Status fn(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns, \
                  const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, \
                  fmi3Float64 sensitivity[], size_t nSensitivity) { \
        GUARD(instance, fn, SFM_ST_GET); \
        (void)unknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity, (void)nSensitivity; \
        return (fmi3Status)fmic_not_provided(&s->log, #fn, nUnknowns, why); \
    }

NO_DERIVATIVE(fmi3GetDirectionalDerivative,
              "this FMU provides no directional derivatives (providesDirectionalDerivatives = false)")
NO_DERIVATIVE(fmi3GetAdjointDerivative, "this FMU provides no adjoint derivatives (providesAdjointDerivatives = false)")

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    GUARD(instance, fmi3EnterConfigurationMode, SFM_ST_INSTANTIATED);
    return say(fmi3Error, "fmi3EnterConfigurationMode refused: this FMU has no structural parameters");
}

/* clocks (fmi3_absent.h) */
#define FMI3_ABSENT_CLOCK_GUARD(fn) GUARD(instance, fn, SFM_ST_ALL)
#define FMI3_ABSENT_CLOCK_RW_GUARD(fn) GUARD(instance, fn, SFM_ST_ALL)
#define FMI3_ABSENT_NO_CLOCKS(fn) (fmi3Status)fmic_not_provided(&s->log, fn, nValueReferences, "this FMU has no clocks")
FMI3_NO_CLOCKS

/* what no state of a co-simulation instance without event mode allows: refused (the state
 * message); the arguments are not looked at */
static fmi3Status never(fmi3Instance instance, const char *function) {
    sfm_comp3 *c = (sfm_comp3 *)instance;
    return c ? (fmi3Status)sfm_wrong_state(&c->s, function, 0) : fmi3Error;
}
#define NEVER(fn) return never(instance, #fn)

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) { NEVER(fmi3ExitConfigurationMode); }

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference, (void)activationTime;
    NEVER(fmi3ActivateModelPartition);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) { NEVER(fmi3EvaluateDiscreteStates); }

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate, (void)terminateSimulation, (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged, (void)nextEventTimeDefined, (void)nextEventTime;
    NEVER(fmi3UpdateDiscreteStates);
}

/* model exchange */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) { NEVER(fmi3EnterContinuousTimeMode); }

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    NEVER(fmi3CompletedIntegratorStep);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    NEVER(fmi3SetTime);
}

/* the continuous-state arrays of model exchange: (instance, array, n) */
#define NEVER_ARRAY(fn, qual) \
    fmi3Status fn(fmi3Instance instance, qual fmi3Float64 array[], size_t n) { \
        (void)array, (void)n; \
        NEVER(fn); \
    }

NEVER_ARRAY(fmi3SetContinuousStates, const)
NEVER_ARRAY(fmi3GetContinuousStateDerivatives, )
NEVER_ARRAY(fmi3GetEventIndicators, )
NEVER_ARRAY(fmi3GetContinuousStates, )
NEVER_ARRAY(fmi3GetNominalsOfContinuousStates, )

/* ------------------------------------------------------------------ co-simulation */
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    GUARD(instance, fmi3GetNumberOfEventIndicators, SFM_ST_ALL);
    NOT_NULL(nEventIndicators, "fmi3GetNumberOfEventIndicators", "nEventIndicators");
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    GUARD(instance, fmi3GetNumberOfContinuousStates, SFM_ST_ALL);
    NOT_NULL(nContinuousStates, "fmi3GetNumberOfContinuousStates", "nContinuousStates");
    *nContinuousStates = 0;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) { NEVER(fmi3EnterStepMode); }

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    GUARD(instance, fmi3GetOutputDerivatives, SFM_ST_STEP_COMPLETE | SFM_ST_TERMINATED | SFM_ST_ERROR);
    (void)valueReferences, (void)orders;
    for (size_t i = 0; values && i < nValues; i++) values[i] = 0.0;
    return (fmi3Status)fmic_not_provided(&s->log, "fmi3GetOutputDerivatives", nValueReferences, "this FMU provides "
                                         "no output derivatives (maxOutputDerivativeOrder = 0)");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime) {
    fmi3Status st;
    GUARD(instance, fmi3DoStep, SFM_ST_STEP_COMPLETE);
    (void)noSetFMUStatePriorToCurrentPoint;
    NOT_NULL(eventHandlingNeeded, "fmi3DoStep", "eventHandlingNeeded");
    NOT_NULL(terminateSimulation, "fmi3DoStep", "terminateSimulation");
    NOT_NULL(earlyReturn, "fmi3DoStep", "earlyReturn");
    NOT_NULL(lastSuccessfulTime, "fmi3DoStep", "lastSuccessfulTime");
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    st = (fmi3Status)sfm_do_step(s, currentCommunicationPoint, communicationStepSize);
    *lastSuccessfulTime = s->t;
    return st;
}
