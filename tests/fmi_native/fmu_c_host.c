/* A plain C host of a native flexfmu FMU (tests/fmi_native/test_native_fmu_host.py): dlopen,
 * fmi2Instantiate, initialization, a co-simulation doStep loop or a model-exchange explicit
 * Euler loop with the FMU's time events, an FMU state round trip (get, serialize, deserialize,
 * set, free), fmi2Terminate, fmi2FreeInstance, dlclose.  No Python, no environment.
 *
 *   fmu_c_host <library.so> <guid> cs|me <steps> <vr pitch0> <vr pitch> <number of states>
 *
 * Prints the final pitch (stdout unbuffered: a host that dies at exit, as with the pythonfmu FMUs,
 * has printed it); exits 0 when every call returned fmi2OK and the values are finite.  The
 * fmuResourceLocation passed is the file:// URI of the resources/ folder beside binaries/ (the
 * native FMUs ignore it; pythonfmu loads its slave from there); the model-exchange functions are
 * looked up only in me mode (a co-simulation-only FMU has none).
 * Built with -DFMU_STATIC (the FMU's sources compiled in), it calls the functions directly:
 * the sanitizer build. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifndef FMU_STATIC
#include <dlfcn.h>
#define DECLARE(name) static name##TYPE *p_##name
#define LOAD(name) \
    do { \
        p_##name = (name##TYPE *)dlsym(lib, #name); \
        if (!p_##name) { fprintf(stderr, "missing %s\n", #name); return 2; } \
    } while (0)
#else
#define DECLARE(name) static name##TYPE *p_##name = name
#define LOAD(name) (void)0
#endif

DECLARE(fmi2Instantiate);
DECLARE(fmi2FreeInstance);
DECLARE(fmi2SetupExperiment);
DECLARE(fmi2EnterInitializationMode);
DECLARE(fmi2ExitInitializationMode);
DECLARE(fmi2Terminate);
DECLARE(fmi2SetReal);
DECLARE(fmi2GetReal);
DECLARE(fmi2DoStep);
DECLARE(fmi2GetFMUstate);
DECLARE(fmi2SetFMUstate);
DECLARE(fmi2FreeFMUstate);
DECLARE(fmi2SerializedFMUstateSize);
DECLARE(fmi2SerializeFMUstate);
DECLARE(fmi2DeSerializeFMUstate);
DECLARE(fmi2NewDiscreteStates);
DECLARE(fmi2EnterContinuousTimeMode);
DECLARE(fmi2EnterEventMode);
DECLARE(fmi2SetTime);
DECLARE(fmi2SetContinuousStates);
DECLARE(fmi2GetContinuousStates);
DECLARE(fmi2GetDerivatives);
DECLARE(fmi2CompletedIntegratorStep);

static int failures;
static char resource_uri[4096] = "file:///nonexistent/resources";

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    va_list ap;
    (void)env;
    va_start(ap, message);
    fprintf(stderr, "[%s %d %s] ", name, (int)status, category);
    vfprintf(stderr, message, ap);
    fputc('\n', stderr);
    va_end(ap);
}

#define CHECK(call) \
    do { \
        fmi2Status st_ = (call); \
        if (st_ != fmi2OK) { fprintf(stderr, "%s returned %d\n", #call, (int)st_); failures++; } \
    } while (0)

static void state_round_trip(fmi2Component c) {
    fmi2FMUstate s = NULL, r = NULL;
    size_t size = 0;
    fmi2Byte *buf;
    CHECK(p_fmi2GetFMUstate(c, &s));
    CHECK(p_fmi2SerializedFMUstateSize(c, s, &size));
    buf = (fmi2Byte *)malloc(size);
    CHECK(p_fmi2SerializeFMUstate(c, s, buf, size));
    CHECK(p_fmi2DeSerializeFMUstate(c, buf, size, &r));
    CHECK(p_fmi2SetFMUstate(c, r));
    CHECK(p_fmi2FreeFMUstate(c, &s));
    CHECK(p_fmi2FreeFMUstate(c, &r));
    free(buf);
}

static double run_cs(const char *guid, int steps, fmi2ValueReference vr_pitch0, fmi2ValueReference vr_pitch) {
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    const double pitch0 = 0.01;
    double pitch = NAN;
    fmi2Component c = p_fmi2Instantiate("host-cs", fmi2CoSimulation, guid, resource_uri, &cb,
                                        fmi2False, fmi2False);
    if (!c) { failures++; return NAN; }
    CHECK(p_fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    CHECK(p_fmi2EnterInitializationMode(c));
    CHECK(p_fmi2SetReal(c, &vr_pitch0, 1, &pitch0));
    CHECK(p_fmi2ExitInitializationMode(c));
    for (int k = 0; k < steps; k++) {
        CHECK(p_fmi2DoStep(c, (double)k, 1.0, fmi2True));
        if (k == steps / 2) state_round_trip(c);
    }
    CHECK(p_fmi2GetReal(c, &vr_pitch, 1, &pitch));
    CHECK(p_fmi2Terminate(c));
    p_fmi2FreeInstance(c);
    return pitch;
}

static double run_me(const char *guid, int steps, fmi2ValueReference vr_pitch0, fmi2ValueReference vr_pitch,
                     size_t nx) {
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    const double pitch0 = 0.01, h = 0.01;
    double pitch = NAN, x[256], dx[256], t = 0.0;
    fmi2Boolean enter = fmi2False, stop = fmi2False;
    fmi2EventInfo ev;
    fmi2Component c = p_fmi2Instantiate("host-me", fmi2ModelExchange, guid, NULL, &cb, fmi2False, fmi2False);
    if (!c) { failures++; return NAN; }
    CHECK(p_fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    CHECK(p_fmi2EnterInitializationMode(c));
    CHECK(p_fmi2SetReal(c, &vr_pitch0, 1, &pitch0));
    CHECK(p_fmi2ExitInitializationMode(c));
    CHECK(p_fmi2NewDiscreteStates(c, &ev));
    CHECK(p_fmi2EnterContinuousTimeMode(c));
    if (nx > 256) { failures++; return NAN; }
    CHECK(p_fmi2GetContinuousStates(c, x, nx));
    for (int k = 0; k < steps; k++) {
        CHECK(p_fmi2GetDerivatives(c, dx, nx));
        for (size_t i = 0; i < nx; i++) x[i] += h * dx[i];
        t += h;
        CHECK(p_fmi2SetTime(c, t));
        CHECK(p_fmi2SetContinuousStates(c, x, nx));
        CHECK(p_fmi2CompletedIntegratorStep(c, fmi2True, &enter, &stop));
        if (enter || stop) failures++;          /* this FMU has no step events */
        if (ev.nextEventTimeDefined && t >= ev.nextEventTime - 1e-12) {
            CHECK(p_fmi2EnterEventMode(c));
            CHECK(p_fmi2NewDiscreteStates(c, &ev));
            CHECK(p_fmi2EnterContinuousTimeMode(c));
            CHECK(p_fmi2GetContinuousStates(c, x, nx));
        }
        if (k == steps / 2) state_round_trip(c);
    }
    CHECK(p_fmi2GetReal(c, &vr_pitch, 1, &pitch));
    CHECK(p_fmi2Terminate(c));
    p_fmi2FreeInstance(c);
    return pitch;
}

int main(int argc, char **argv) {
    double pitch;
    if (argc != 8) {
        fprintf(stderr, "usage: %s <library> <guid> cs|me <steps> <vr pitch0> <vr pitch> <number of states>\n",
                argv[0]);
        return 2;
    }
#ifndef FMU_STATIC
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 2; }
#endif
    setvbuf(stdout, NULL, _IONBF, 0);
    if (strstr(argv[1], "/binaries/"))
        snprintf(resource_uri, sizeof resource_uri, "file://%.*s/resources",
                 (int)(strstr(argv[1], "/binaries/") - argv[1]), argv[1]);
    LOAD(fmi2Instantiate); LOAD(fmi2FreeInstance); LOAD(fmi2SetupExperiment); LOAD(fmi2EnterInitializationMode);
    LOAD(fmi2ExitInitializationMode); LOAD(fmi2Terminate); LOAD(fmi2SetReal); LOAD(fmi2GetReal); LOAD(fmi2DoStep);
    LOAD(fmi2GetFMUstate); LOAD(fmi2SetFMUstate); LOAD(fmi2FreeFMUstate); LOAD(fmi2SerializedFMUstateSize);
    LOAD(fmi2SerializeFMUstate); LOAD(fmi2DeSerializeFMUstate);
    if (strcmp(argv[3], "me") == 0) {
        LOAD(fmi2NewDiscreteStates); LOAD(fmi2EnterContinuousTimeMode); LOAD(fmi2EnterEventMode); LOAD(fmi2SetTime);
        LOAD(fmi2SetContinuousStates); LOAD(fmi2GetContinuousStates); LOAD(fmi2GetDerivatives);
        LOAD(fmi2CompletedIntegratorStep);
    }
    if (strcmp(argv[3], "cs") == 0)
        pitch = run_cs(argv[2], atoi(argv[4]), (fmi2ValueReference)atoi(argv[5]), (fmi2ValueReference)atoi(argv[6]));
    else
        pitch = run_me(argv[2], atoi(argv[4]), (fmi2ValueReference)atoi(argv[5]), (fmi2ValueReference)atoi(argv[6]),
                       (size_t)atoi(argv[7]));
#ifndef FMU_STATIC
    dlclose(lib);
#endif
    printf("pitch %.17g\n", pitch);
    return failures == 0 && isfinite(pitch) ? 0 : 1;
}
