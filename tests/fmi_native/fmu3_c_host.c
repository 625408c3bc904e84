/* A plain C host of an FMI 3.0 native flexfmu FMU (tests/fmi_native/test_native_fmu3_host.py,
 * benchmarks/native_fmi3_calls.py): dlopen, fmi3Instantiate*, initialization, a co-simulation
 * doStep loop or a model-exchange explicit Euler loop with the FMU's time events, an FMU state
 * round trip (get, serialize, deserialize, set, free), fmi3Terminate, fmi3FreeInstance, dlclose.
 * No Python, no environment.
 *
 *   fmu3_c_host <library.so> <token> cs|me <steps> <vr pitch0> <vr pitch> <number of states>
 *   fmu3_c_host <library.so> <token> bench <steps> <t_start> <vr output>...
 *
 * cs / me print the final pitch and exit 0 when every call returned fmi3OK and the values are
 * finite.  bench runs co-simulation steps of 1 s to t_start, then <steps> steps of 1 s, each
 * followed by one fmi3GetFloat64 of the given outputs, and prints the median wall time per
 * doStep and per fmi3GetFloat64 in microseconds (clock_gettime, CLOCK_MONOTONIC; the median:
 * robust to the preemptions of a shared machine), then the means. */
#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi3Functions.h"

#define DECLARE(name) static name##TYPE *p_##name
#define LOAD(name) \
    do { \
        p_##name = (name##TYPE *)dlsym(lib, #name); \
        if (!p_##name) { fprintf(stderr, "missing %s\n", #name); return 2; } \
    } while (0)

DECLARE(fmi3InstantiateCoSimulation);
DECLARE(fmi3InstantiateModelExchange);
DECLARE(fmi3FreeInstance);
DECLARE(fmi3EnterInitializationMode);
DECLARE(fmi3ExitInitializationMode);
DECLARE(fmi3Terminate);
DECLARE(fmi3SetFloat64);
DECLARE(fmi3GetFloat64);
DECLARE(fmi3DoStep);
DECLARE(fmi3GetFMUState);
DECLARE(fmi3SetFMUState);
DECLARE(fmi3FreeFMUState);
DECLARE(fmi3SerializedFMUStateSize);
DECLARE(fmi3SerializeFMUState);
DECLARE(fmi3DeserializeFMUState);
DECLARE(fmi3UpdateDiscreteStates);
DECLARE(fmi3EnterContinuousTimeMode);
DECLARE(fmi3EnterEventMode);
DECLARE(fmi3SetTime);
DECLARE(fmi3SetContinuousStates);
DECLARE(fmi3GetContinuousStates);
DECLARE(fmi3GetContinuousStateDerivatives);
DECLARE(fmi3CompletedIntegratorStep);

static int failures;

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    fprintf(stderr, "[%d %s] %s\n", (int)status, category, message);
}

#define CHECK(call) \
    do { \
        fmi3Status st_ = (call); \
        if (st_ != fmi3OK) { fprintf(stderr, "%s returned %d\n", #call, (int)st_); failures++; } \
    } while (0)

static void state_round_trip(fmi3Instance c) {
    fmi3FMUState s = NULL, r = NULL;
    size_t size = 0;
    fmi3Byte *buf;
    CHECK(p_fmi3GetFMUState(c, &s));
    CHECK(p_fmi3SerializedFMUStateSize(c, s, &size));
    buf = (fmi3Byte *)malloc(size);
    CHECK(p_fmi3SerializeFMUState(c, s, buf, size));
    CHECK(p_fmi3DeserializeFMUState(c, buf, size, &r));
    CHECK(p_fmi3SetFMUState(c, r));
    CHECK(p_fmi3FreeFMUState(c, &s));
    CHECK(p_fmi3FreeFMUState(c, &r));
    free(buf);
}

static fmi3Instance cs_instance(const char *token) {
    return p_fmi3InstantiateCoSimulation("host-cs", token, "/nonexistent/resources/", fmi3False, fmi3False, fmi3False,
                                         fmi3False, NULL, 0, NULL, logger, NULL);
}

static int step(fmi3Instance c, double t, double dt) {
    fmi3Boolean handling = fmi3False, terminate = fmi3False, early = fmi3False;
    double last = NAN;
    fmi3Status st = p_fmi3DoStep(c, t, dt, fmi3True, &handling, &terminate, &early, &last);
    if (st != fmi3OK || handling || terminate || early || last != t + dt) {
        fprintf(stderr, "fmi3DoStep(%g, %g) returned %d (terminate %d, last %g)\n", t, dt, (int)st, (int)terminate,
                last);
        failures++;
        return 1;
    }
    return 0;
}

static double run_cs(const char *token, int steps, fmi3ValueReference vr_pitch0, fmi3ValueReference vr_pitch) {
    const double pitch0 = 0.01;
    double pitch = NAN;
    fmi3Instance c = cs_instance(token);
    if (!c) { failures++; return NAN; }
    CHECK(p_fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0));
    CHECK(p_fmi3SetFloat64(c, &vr_pitch0, 1, &pitch0, 1));
    CHECK(p_fmi3ExitInitializationMode(c));
    for (int k = 0; k < steps; k++) {
        step(c, (double)k, 1.0);
        if (k == steps / 2) state_round_trip(c);
    }
    CHECK(p_fmi3GetFloat64(c, &vr_pitch, 1, &pitch, 1));
    CHECK(p_fmi3Terminate(c));
    p_fmi3FreeInstance(c);
    return pitch;
}

static void update(fmi3Instance c, fmi3Boolean *defined, double *next) {
    fmi3Boolean need = fmi3False, term = fmi3False, nom = fmi3False, values = fmi3False;
    CHECK(p_fmi3UpdateDiscreteStates(c, &need, &term, &nom, &values, defined, next));
    if (need || term) failures++;
}

static double run_me(const char *token, int steps, fmi3ValueReference vr_pitch0, fmi3ValueReference vr_pitch,
                     size_t nx) {
    const double pitch0 = 0.01, h = 0.01;
    double pitch = NAN, x[256], dx[256], t = 0.0, next = 0.0;
    fmi3Boolean enter = fmi3False, stop = fmi3False, defined = fmi3False;
    fmi3Instance c = p_fmi3InstantiateModelExchange("host-me", token, NULL, fmi3False, fmi3False, NULL, logger);
    if (!c) { failures++; return NAN; }
    if (nx > 256) { failures++; return NAN; }
    CHECK(p_fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0));
    CHECK(p_fmi3SetFloat64(c, &vr_pitch0, 1, &pitch0, 1));
    CHECK(p_fmi3ExitInitializationMode(c));
    update(c, &defined, &next);
    CHECK(p_fmi3EnterContinuousTimeMode(c));
    CHECK(p_fmi3GetContinuousStates(c, x, nx));
    for (int k = 0; k < steps; k++) {
        CHECK(p_fmi3GetContinuousStateDerivatives(c, dx, nx));
        for (size_t i = 0; i < nx; i++) x[i] += h * dx[i];
        t += h;
        CHECK(p_fmi3SetTime(c, t));
        CHECK(p_fmi3SetContinuousStates(c, x, nx));
        CHECK(p_fmi3CompletedIntegratorStep(c, fmi3True, &enter, &stop));
        if (enter || stop) failures++;          /* this FMU has no step events */
        if (defined && t >= next - 1e-12) {
            CHECK(p_fmi3EnterEventMode(c));
            update(c, &defined, &next);
            CHECK(p_fmi3EnterContinuousTimeMode(c));
            CHECK(p_fmi3GetContinuousStates(c, x, nx));
        }
        if (k == steps / 2) state_round_trip(c);
    }
    CHECK(p_fmi3GetFloat64(c, &vr_pitch, 1, &pitch, 1));
    CHECK(p_fmi3Terminate(c));
    p_fmi3FreeInstance(c);
    return pitch;
}

static double now_us(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e6 + (double)ts.tv_nsec * 1e-3;
}

static int by_value(const void *a, const void *b) {
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n) {
    qsort(v, (size_t)n, sizeof *v, by_value);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static int bench(const char *token, int steps, double t_start, const fmi3ValueReference *vr, size_t n) {
    double *y = (double *)calloc(n + 1, sizeof(double)), t = 0.0, t_step = 0.0, t_get = 0.0, a;
    double *d_step = (double *)calloc((size_t)steps + 1, sizeof(double));
    double *d_get = (double *)calloc((size_t)steps + 1, sizeof(double));
    fmi3Instance c = cs_instance(token);
    if (!c || !y || !d_step || !d_get || steps < 1) { free(y); free(d_step); free(d_get); return 1; }
    CHECK(p_fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0));
    CHECK(p_fmi3ExitInitializationMode(c));
    for (; t < t_start - 0.5; t += 1.0) step(c, t, 1.0);
    for (int k = 0; k < steps; k++, t += 1.0) {
        a = now_us();
        step(c, t, 1.0);
        d_step[k] = now_us() - a;
        t_step += d_step[k];
        a = now_us();
        CHECK(p_fmi3GetFloat64(c, vr, n, y, n));        /* the first get after a step: the outputs are computed */
        d_get[k] = now_us() - a;
        t_get += d_get[k];
        if (!isfinite(y[0])) failures++;
    }
    CHECK(p_fmi3Terminate(c));
    p_fmi3FreeInstance(c);
    printf("doStep_us %.3f getFloat64_us %.3f mean_doStep_us %.3f mean_getFloat64_us %.3f outputs %zu steps %d "
           "t_end %g\n", median(d_step, steps), median(d_get, steps), t_step / steps, t_get / steps, n, steps, t);
    free(y);
    free(d_step);
    free(d_get);
    return 0;
}

int main(int argc, char **argv) {
    double pitch;
    void *lib;
    if (argc < 7) {
        fprintf(stderr, "usage: %s <library> <token> cs|me <steps> <vr pitch0> <vr pitch> <number of states>\n"
                "       %s <library> <token> bench <steps> <t_start> <vr output>...\n", argv[0], argv[0]);
        return 2;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 2; }
    LOAD(fmi3InstantiateCoSimulation); LOAD(fmi3InstantiateModelExchange); LOAD(fmi3FreeInstance);
    LOAD(fmi3EnterInitializationMode); LOAD(fmi3ExitInitializationMode); LOAD(fmi3Terminate); LOAD(fmi3SetFloat64);
    LOAD(fmi3GetFloat64); LOAD(fmi3DoStep); LOAD(fmi3GetFMUState); LOAD(fmi3SetFMUState); LOAD(fmi3FreeFMUState);
    LOAD(fmi3SerializedFMUStateSize); LOAD(fmi3SerializeFMUState); LOAD(fmi3DeserializeFMUState);
    LOAD(fmi3UpdateDiscreteStates); LOAD(fmi3EnterContinuousTimeMode); LOAD(fmi3EnterEventMode); LOAD(fmi3SetTime);
    LOAD(fmi3SetContinuousStates); LOAD(fmi3GetContinuousStates); LOAD(fmi3GetContinuousStateDerivatives);
    LOAD(fmi3CompletedIntegratorStep);
    if (strcmp(argv[3], "bench") == 0) {
        const size_t n = (size_t)(argc - 6);
        fmi3ValueReference *vr = (fmi3ValueReference *)calloc(n + 1, sizeof *vr);
        int rc;
        for (size_t i = 0; i < n; i++) vr[i] = (fmi3ValueReference)atoi(argv[6 + i]);
        rc = bench(argv[2], atoi(argv[4]), atof(argv[5]), vr, n);
        free(vr);
        dlclose(lib);
        return rc || failures ? 1 : 0;
    }
    if (argc != 8) { fprintf(stderr, "cs|me need 7 arguments\n"); return 2; }
    if (strcmp(argv[3], "cs") == 0)
        pitch = run_cs(argv[2], atoi(argv[4]), (fmi3ValueReference)atoi(argv[5]), (fmi3ValueReference)atoi(argv[6]));
    else
        pitch = run_me(argv[2], atoi(argv[4]), (fmi3ValueReference)atoi(argv[5]), (fmi3ValueReference)atoi(argv[6]),
                       (size_t)atoi(argv[7]));
    dlclose(lib);
    printf("pitch %.17g\n", pitch);
    return failures == 0 && isfinite(pitch) ? 0 : 1;
}
