/* fmi2_cosim.h: the FMI 2.0 co-simulation functions that both FMI 2.0 wrappers (fmi2_api.c, the
 * spacecraft; ../simple_fmu/sfm_fmi2.c, orbit and controller) answer alike: input and output
 * derivatives refused (canInterpolateInputs = false, maxOutputDerivativeOrder = 0; an empty call
 * returns fmi2OK), fmi2CancelStep (no state allows it: doStep is synchronous) and the status
 * functions (fmi2LastSuccessfulTime and fmi2Terminated only).
 *
 * The includer defines, before invoking FMI2_COSIM_FUNCTIONS:
 *   FMI2_COSIM_GUARD(fn, which)  the state check of fmi2Status fn(fmi2Component comp, ...), which
 *       one of INPUT_DERIVATIVES, OUTPUT_DERIVATIVES, NEVER, STATUS;
 *   FMI2_COSIM_LOG  the instance's fmic_logger * (after the guard);
 *   FMI2_COSIM_TIME, FMI2_COSIM_TERMINATED  the fmi2LastSuccessfulTime and fmi2Terminated values. */
#ifndef FMI2_COSIM_H
#define FMI2_COSIM_H

#define FMI2_COSIM_NO_STATUS(fn, ctype) \
    fmi2Status fn(fmi2Component comp, const fmi2StatusKind kind, ctype *value) { \
        FMI2_COSIM_GUARD(fn, STATUS); \
        (void)value; \
        return (fmi2Status)fmic_sayf(FMI2_COSIM_LOG, FMIC_DISCARD, #fn ": status kind %d is not provided%s", \
                                     (int)kind, FMI2_COSIM_WHY_##ctype); \
    }
#define FMI2_COSIM_WHY_fmi2Status " (doStep is synchronous: fmi2DoStepStatus has no pending step)"
#define FMI2_COSIM_WHY_fmi2Integer ""
#define FMI2_COSIM_WHY_fmi2String ""

/* the one kind of the Real and Boolean status functions */
#define FMI2_COSIM_STATUS(fn, ctype, type_word, provided, value_expr) \
    fmi2Status fn(fmi2Component comp, const fmi2StatusKind kind, ctype *value) { \
        FMI2_COSIM_GUARD(fn, STATUS); \
        if (!value) return (fmi2Status)fmic_sayf(FMI2_COSIM_LOG, FMIC_ERROR, #fn " refused: value is a NULL pointer"); \
        if (kind != provided) \
            return (fmi2Status)fmic_sayf(FMI2_COSIM_LOG, FMIC_DISCARD, #fn ": status kind %d is not a " type_word \
                                         " status (" #provided " is)", (int)kind); \
        *value = (value_expr); \
        return fmi2OK; \
    }

#define FMI2_COSIM_FUNCTIONS \
    fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, \
                                           const fmi2Integer order[], const fmi2Real value[]) { \
        FMI2_COSIM_GUARD(fmi2SetRealInputDerivatives, INPUT_DERIVATIVES); \
        (void)vr, (void)order, (void)value; \
        return (fmi2Status)fmic_not_provided(FMI2_COSIM_LOG, "fmi2SetRealInputDerivatives", nvr, "this FMU holds " \
                                             "its inputs constant over a step (canInterpolateInputs = false)"); \
    } \
    fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, \
                                            const fmi2Integer order[], fmi2Real value[]) { \
        FMI2_COSIM_GUARD(fmi2GetRealOutputDerivatives, OUTPUT_DERIVATIVES); \
        (void)vr, (void)order; \
        for (size_t i = 0; value && i < nvr; i++) value[i] = 0.0; \
        return (fmi2Status)fmic_not_provided(FMI2_COSIM_LOG, "fmi2GetRealOutputDerivatives", nvr, "this FMU " \
                                             "provides no output derivatives (maxOutputDerivativeOrder = 0)"); \
    } \
    fmi2Status fmi2CancelStep(fmi2Component comp) { \
        FMI2_COSIM_GUARD(fmi2CancelStep, NEVER); \
        return fmi2Error;       /* unreachable: no state allows it */ \
    } \
    FMI2_COSIM_NO_STATUS(fmi2GetStatus, fmi2Status) \
    FMI2_COSIM_STATUS(fmi2GetRealStatus, fmi2Real, "Real", fmi2LastSuccessfulTime, FMI2_COSIM_TIME) \
    FMI2_COSIM_NO_STATUS(fmi2GetIntegerStatus, fmi2Integer) \
    FMI2_COSIM_STATUS(fmi2GetBooleanStatus, fmi2Boolean, "Boolean", fmi2Terminated, FMI2_COSIM_TERMINATED) \
    FMI2_COSIM_NO_STATUS(fmi2GetStringStatus, fmi2String)

#endif
