/* A minimal FMI 2.0 co-simulation host: dlopen, fmi2* calls, no Python.
 *
 * host LIBRARY.so GUID STEPS STEP_SIZE [vr=value ...] -- [vr ...]
 * Sets the parameters/inputs given (Reals; vr=s:TEXT a String), initialises, takes STEPS doSteps of
 * STEP_SIZE seconds and prints "t vr=value ..." after initialisation and after
 * the last step. $CYCLES (default 1) repeats instantiate-run-free that many
 * times in the one process; $PACE=1 waits STEP_SIZE of wall time after each step (a robot on a link
 * moves in real time). Exit code 0 when every call returned fmi2OK, 1
 * otherwise (the FMU's log messages go to stderr).
 */
#define _POSIX_C_SOURCE 200809L

#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    va_list args;
    (void)env;
    fprintf(stderr, "[%s %d %s] ", name, (int)status, category);
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

#define LOAD(name) name##TYPE *name = (name##TYPE *)dlsym(library, #name); \
    if (name == NULL) { fprintf(stderr, "missing %s\n", #name); return 2; }

/* Value references come as "vr:value" pairs on the command line (the test reads them from the description). */
int main(int argc, char **argv) {
    void *library;
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c;
    int steps, k, separator = argc, failed = 0, cycles, cycle, paced;
    double h, t = 0.0;
    if (argc < 5) { fprintf(stderr, "usage: host LIB GUID STEPS STEP [vr=value ...] -- [vr ...]\n"); return 2; }
    library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (library == NULL) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 2; }
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2SetReal) LOAD(fmi2SetString) LOAD(fmi2GetReal) LOAD(fmi2DoStep) LOAD(fmi2Terminate)
    LOAD(fmi2FreeInstance)
    steps = atoi(argv[3]);
    h = atof(argv[4]);
    cycles = getenv("CYCLES") != NULL ? atoi(getenv("CYCLES")) : 1;
    paced = getenv("PACE") != NULL && strcmp(getenv("PACE"), "1") == 0;
    for (cycle = 0; cycle < cycles && !failed; cycle++) {
        t = 0.0;
        c = fmi2Instantiate("host", fmi2CoSimulation, argv[2], "file:///nowhere", &callbacks, fmi2False, fmi2False);
        if (c == NULL) { fprintf(stderr, "fmi2Instantiate failed\n"); return 1; }
        for (k = 5; k < argc; k++) {
            if (strcmp(argv[k], "--") == 0) { separator = k; break; }
            {
                fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[k], NULL, 10);
                const char *text = strchr(argv[k], '=') + 1;
                if (strncmp(text, "s:", 2) == 0) { /* a String: vr=s:TEXT */
                    fmi2String value = text + 2;
                    failed |= fmi2SetString(c, &vr, 1, &value) != fmi2OK;
                } else {
                    fmi2Real value = atof(text);
                    failed |= fmi2SetReal(c, &vr, 1, &value) != fmi2OK;
                }
            }
        }
        failed |= fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK;
        failed |= fmi2EnterInitializationMode(c) != fmi2OK;
        failed |= fmi2ExitInitializationMode(c) != fmi2OK;
        for (k = 0; k <= steps && !failed; k++) {
            if (cycle == cycles - 1 && (k == 0 || k == steps)) {
                int j;
                printf("%.9g", t);
                for (j = separator + 1; j < argc; j++) {
                    fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[j], NULL, 10);
                    fmi2Real value;
                    failed |= fmi2GetReal(c, &vr, 1, &value) != fmi2OK;
                    printf(" %u=%.17g", vr, value);
                }
                printf("\n");
            }
            if (k < steps) {
                failed |= fmi2DoStep(c, t, h, fmi2True) != fmi2OK;
                t += h;
                if (paced) {
                    struct timespec wait = {(time_t)h, (long)((h - (double)(time_t)h) * 1e9)};
                    nanosleep(&wait, NULL);
                }
            }
        }
        if (!failed) failed |= fmi2Terminate(c) != fmi2OK;
        fmi2FreeInstance(c);
    }
    dlclose(library);
    return failed ? 1 : 0;
}
