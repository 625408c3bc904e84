/* ffm_wrap: what both FMI wrappers of the spacecraft FMU (fmi2_api.c, ../fmi3/fmi3_api.c) do with
 * an ffm instance (ffm_instance.h) the same way, whatever the FMI version: the wrong-state
 * refusal, the initialization failure and its message, the FMU-state operations (for
 * fmi_common.h's state functions), and the arrays of model exchange.  The int statuses are
 * FMI's; fmi_version (2 or 3) selects the words. */
#ifndef FFM_WRAP_H
#define FFM_WRAP_H

#include <stddef.h>
#include <stdint.h>

#include "ffm_instance.h"
#include "fmi_common.h"

/* the refusal of function in s's state (mask: the states that allow it) */
int ffm_wrong_state(const fmic_logger *log, const ffm_inst *s, const char *function, int fmi_version, int mask);
/* fmiXExitInitializationMode: Event Mode (model exchange) or Step Complete / Step Mode, or Error
 * with the failure and the parameters set that differ from their start values */
int ffm_exit_initialization(const fmic_logger *log, ffm_inst *s, const char *function, int fmi_version);
/* the FMU states of the spacecraft FMUs: ffm_snapshot .. ffm_restore */
extern const fmic_state_ops ffm_state_ops;

/* ---- the variables of the FMI 2.0 table (ffm.h; value references 0 .. n_vars - 1) */
const char *ffm_var_name(const ffm_desc *d, const ffm_var *v);
/* the value of v (its evaluation done by ffm_prepare_get) */
double ffm_value_of(const ffm_inst *s, const ffm_var *v);
/* why v cannot be set to value now, or NULL (the reason in why) */
const char *ffm_set_problem(ffm_inst *s, int fmi_version, const char *function, const ffm_var *v, double value,
                            char *why, size_t cap);
/* set v to x (checked by ffm_set_problem): FMIC_OK, or FMIC_ERROR logged */
int ffm_apply(const fmic_logger *log, ffm_inst *s, const char *function, const ffm_var *v, double x);
/* after the values of a set are applied: the caches that depend on them */
void ffm_values_changed(ffm_inst *s);
/* evaluate what reading the variables vr[] needs (once per call: the caches keep it); other
 * value references are skipped */
int ffm_prepare_get(const fmic_logger *log, ffm_inst *s, const uint32_t vr[], size_t nvr);

/* model exchange: fmiXSetTime, and the state arrays of n elements (what: the argument's name) */
int ffm_set_time(const fmic_logger *log, ffm_inst *s, const char *function, double time);
int ffm_set_states(const fmic_logger *log, ffm_inst *s, const char *function, const char *what, const double x[],
                   size_t n);
int ffm_get_derivatives(const fmic_logger *log, ffm_inst *s, const char *function, const char *what, double xdot[],
                        size_t n);
int ffm_get_indicators(const fmic_logger *log, ffm_inst *s, const char *function, const char *what, double z[],
                       size_t n);
int ffm_get_states(const fmic_logger *log, ffm_inst *s, const char *function, const char *what, double x[], size_t n);
int ffm_get_nominals(const fmic_logger *log, ffm_inst *s, const char *function, const char *what, double x[],
                     size_t n);

#endif
