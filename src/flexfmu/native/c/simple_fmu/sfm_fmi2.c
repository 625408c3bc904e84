/* The FMI 2.0 co-simulation layer of the small native flexfmu FMUs (sfm.h): the FMI 2.0 functions
 * over the version-independent core (sfm_common.c, ../fmi_common/fmi_common.c), with the words of
 * the spacecraft FMUs (fmi2/fmi2_api.c, docs/fmu-status.md): a call the state does not allow is
 * refused with fmi2Error and "<call> refused: not allowed in state <state> (FMI 2.0
 * co-simulation allows it in: ...)"; bad value references, types and causalities are refused
 * with the variable's name, and a set with one bad entry sets none.  The physics is the
 * model's (sfm_setup .. sfm_step). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "sfm.h"

/* the core reads value references as uint32_t */
typedef char vr_is_uint32[sizeof(fmi2ValueReference) == sizeof(uint32_t) ? 1 : -1];
#define VR(vr) ((const uint32_t *)(vr))

static const char *const CATEGORY[] = {"logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal",
                                       "logAll"};

typedef struct sfm_comp {
    sfm_inst s;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
} sfm_comp;

static void emit(const void *host, int status, const char *category, const char *message) {
    const sfm_comp *c = (const sfm_comp *)host;
    c->logger(c->env, c->s.name, (fmi2Status)status, category, "%s", message);
}

static double at(const void *values, int type, size_t i) {
    return type == SFM_REAL ? ((const fmi2Real *)values)[i] : (double)((const fmi2Integer *)values)[i];
}

static void put(void *values, int type, size_t i, double x) {
    if (type == SFM_REAL)
        ((fmi2Real *)values)[i] = x;
    else
        ((fmi2Integer *)values)[i] = isnan(x) ? 0 : (fmi2Integer)x;
}

static const sfm_layer LAYER = {2, {"Real", "Integer"}, 0, "vr", "value", 0x3154534d46584c46ULL /* "FLXFMST1" */,
                                "native flexfmu FMU", "FLXFMST1", at, put};

#define say(status, message) ((fmi2Status)fmic_say(&s->log, (status), (message)))
#define sayf(status, ...) ((fmi2Status)fmic_sayf(&s->log, (status), __VA_ARGS__))

#define GUARD(comp, function, mask) \
    sfm_comp *c = (sfm_comp *)(comp); \
    sfm_inst *s; \
    if (!c) return fmi2Error; \
    s = &c->s; \
    (void)s; \
    if (!(s->phase & (mask))) return (fmi2Status)sfm_wrong_state(s, #function, (mask))

#define NOT_NULL(p, function, what) \
    if (!(p)) return sayf(fmi2Error, "%s refused: %s is a NULL pointer", function, what)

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
    char msg[SFM_MESSAGE_SIZE + 512], err[SFM_MESSAGE_SIZE + 64];
    sfm_comp *c;
    (void)visible;
    (void)fmuResourceLocation;              /* the model's data is compiled in */
    if (!functions) return NULL;
    if (!instanceName) {
        log_early(functions, instanceName, "fmi2Instantiate refused: instanceName is NULL");
        return NULL;
    }
    if (fmic_token_problem(msg, sizeof msg, "fmi2Instantiate", "GUID", fmuGUID, sfm_model.guid,
                           sfm_model.model_identifier)) {
        log_early(functions, instanceName, msg);
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        snprintf(msg, sizeof msg, "fmi2Instantiate refused: fmuType %d is not fmi2CoSimulation (%d): this FMU is "
                 "co-simulation only", (int)fmuType, (int)fmi2CoSimulation);
        log_early(functions, instanceName, msg);
        return NULL;
    }
    c = (sfm_comp *)calloc(1, sizeof *c);
    if (!c) {
        log_early(functions, instanceName, "fmi2Instantiate failed: out of memory");
        return NULL;
    }
    c->logger = functions->logger;
    c->env = functions->componentEnvironment;
    fmic_logger_init(&c->s.log, c->logger ? emit : NULL, c, CATEGORY, 5, loggingOn != fmi2False);
    if (sfm_init(&c->s, &LAYER, instanceName, err, sizeof err) != SFM_OK) {
        snprintf(msg, sizeof msg, "fmi2Instantiate failed: %s", err);
        log_early(functions, instanceName, msg);
        free(c);
        return NULL;
    }
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    sfm_comp *c = (sfm_comp *)comp;
    if (!c) return;
    sfm_release(&c->s);
    free(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    GUARD(comp, fmi2SetDebugLogging, SFM_ST_ALL);
    return (fmi2Status)fmic_set_debug_logging(&s->log, "fmi2SetDebugLogging", loggingOn != fmi2False, nCategories,
                                              categories);
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    GUARD(comp, fmi2SetupExperiment, SFM_ST_INSTANTIATED);
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    return (fmi2Status)sfm_set_start(s, "fmi2SetupExperiment", startTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    GUARD(comp, fmi2EnterInitializationMode, SFM_ST_INSTANTIATED);
    s->phase = SFM_ST_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    GUARD(comp, fmi2ExitInitializationMode, SFM_ST_INIT);
    return (fmi2Status)sfm_exit_initialization(s, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    GUARD(comp, fmi2Terminate, SFM_ST_STEP_COMPLETE);
    s->phase = SFM_ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    GUARD(comp, fmi2Reset, SFM_ST_ALL);
    sfm_reset(s);
    return fmi2OK;
}

/* ------------------------------------------------------------------ variables */
fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    GUARD(comp, fmi2SetReal, SFM_ST_SET);
    return (fmi2Status)sfm_set(s, "fmi2SetReal", VR(vr), nvr, value, SFM_REAL);
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    GUARD(comp, fmi2SetInteger, SFM_ST_SET);
    return (fmi2Status)sfm_set(s, "fmi2SetInteger", VR(vr), nvr, value, SFM_INTEGER);
}

/* Boolean and String: no variables of these types */
fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    GUARD(comp, fmi2SetBoolean, SFM_ST_SET);
    (void)value;
    return (fmi2Status)sfm_refuse_all(s, "fmi2SetBoolean", VR(vr), nvr, "Boolean", "; nothing set");
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    GUARD(comp, fmi2SetString, SFM_ST_SET);
    (void)value;
    return (fmi2Status)sfm_refuse_all(s, "fmi2SetString", VR(vr), nvr, "String", "; nothing set");
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    GUARD(comp, fmi2GetReal, SFM_ST_GET);
    return (fmi2Status)sfm_get(s, "fmi2GetReal", VR(vr), nvr, value, SFM_REAL);
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    GUARD(comp, fmi2GetInteger, SFM_ST_GET);
    return (fmi2Status)sfm_get(s, "fmi2GetInteger", VR(vr), nvr, value, SFM_INTEGER);
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    GUARD(comp, fmi2GetBoolean, SFM_ST_GET);
    for (size_t i = 0; value && i < nvr; i++) value[i] = fmi2False;
    return (fmi2Status)sfm_refuse_all(s, "fmi2GetBoolean", VR(vr), nvr, "Boolean", "");
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    GUARD(comp, fmi2GetString, SFM_ST_GET);
    for (size_t i = 0; value && i < nvr; i++) value[i] = "";
    return (fmi2Status)sfm_refuse_all(s, "fmi2GetString", VR(vr), nvr, "String", "");
}

/* ------------------------------------------------------------------ FMU states (fmi_common.c) */
fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    GUARD(comp, fmi2GetFMUstate, SFM_ST_ALL);
    return (fmi2Status)fmic_get_state(&s->log, 2, &sfm_state_ops, s, FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate) {
    GUARD(comp, fmi2SetFMUstate, SFM_ST_ALL);
    return (fmi2Status)fmic_set_state(&s->log, 2, &sfm_state_ops, s, FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    GUARD(comp, fmi2FreeFMUstate, SFM_ST_ALL);
    return (fmi2Status)fmic_free_state(&s->log, 2, &sfm_state_ops, s, FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate, size_t *size) {
    GUARD(comp, fmi2SerializedFMUstateSize, SFM_ST_ALL);
    return (fmi2Status)fmic_state_size(&s->log, 2, &sfm_state_ops, s, FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    GUARD(comp, fmi2SerializeFMUstate, SFM_ST_ALL);
    return (fmi2Status)fmic_serialize_state(&s->log, 2, &sfm_state_ops, s, FMUstate, serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    GUARD(comp, fmi2DeSerializeFMUstate, SFM_ST_ALL);
    return (fmi2Status)fmic_deserialize_state(&s->log, 2, &sfm_state_ops, s, serializedState, size, FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    GUARD(comp, fmi2GetDirectionalDerivative, SFM_ST_GET);
    (void)vUnknown_ref, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    return (fmi2Status)fmic_not_provided(&s->log, "fmi2GetDirectionalDerivative", nUnknown, "this FMU provides no "
                                         "directional derivatives (providesDirectionalDerivative = false)");
}

/* ------------------------------------------------------------------ co-simulation */
fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    GUARD(comp, fmi2DoStep, SFM_ST_STEP_COMPLETE);
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)sfm_do_step(s, currentCommunicationPoint, communicationStepSize);
}

/* derivatives, fmi2CancelStep and the status functions (fmi2_cosim.h) */
#define FMI2_COSIM_MASK_INPUT_DERIVATIVES SFM_ST_SET
#define FMI2_COSIM_MASK_OUTPUT_DERIVATIVES (SFM_ST_STEP_COMPLETE | SFM_ST_TERMINATED | SFM_ST_ERROR)
#define FMI2_COSIM_MASK_NEVER 0
#define FMI2_COSIM_MASK_STATUS (SFM_ST_STEP_COMPLETE | SFM_ST_TERMINATED)
#define FMI2_COSIM_GUARD(fn, which) GUARD(comp, fn, FMI2_COSIM_MASK_##which)
#define FMI2_COSIM_LOG (&s->log)
#define FMI2_COSIM_TIME (s->t)
#define FMI2_COSIM_TERMINATED fmi2False
#include "fmi2_cosim.h"
FMI2_COSIM_FUNCTIONS
