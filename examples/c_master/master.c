/* A co-simulation master in C: several FMI 2.0 co-simulation FMUs, dlopen and fmi2* calls, no Python.
 *
 * master PLAN
 *
 * PLAN is a text file, one statement per line (run.py beside this file writes it from an .ssp):
 *   fmu NAME LIBRARY GUID RESOURCES_URI STEP_NS     a component (in stepping order), its communication step [ns]
 *   set NAME TYPE VR VALUE                          a start value (TYPE r, i, b or s; s: the rest of the line)
 *   connect SOURCE TYPE VR TARGET VR                an output to an input (TYPE r, i or b)
 *   probe NAME VR                                   a Real printed after every base step
 *   run START_NS STOP_NS BASE_NS
 * The algorithm is orchestrator.master's Jacobi (orchestrator.algorithms): instantiate, set the start values,
 * set up the experiment, initialisation mode with the connections settled twice, then every base step the
 * due components get the published outputs and step, and those whose step ended publish. Prints
 * "t probe..." (17 significant digits) after initialisation and after every base step. Exit 0 when every
 * call returned fmi2OK, 1 otherwise (the FMUs' log messages go to stderr), 2 for a bad plan.
 */
#define _POSIX_C_SOURCE 200809L

#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MAX_FMUS 16
#define MAX_SETS 1024
#define MAX_CONNECTIONS 1024
#define MAX_PROBES 64
#define LINE 70000

typedef struct {
    char name[64];
    void *library;
    fmi2Component c;
    long long step_ns;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_initialization;
    fmi2ExitInitializationModeTYPE *exit_initialization;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2SetBooleanTYPE *set_boolean;
    fmi2SetStringTYPE *set_string;
    fmi2GetRealTYPE *get_real;
    fmi2GetIntegerTYPE *get_integer;
    fmi2GetBooleanTYPE *get_boolean;
    fmi2DoStepTYPE *do_step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
} Fmu;

typedef struct {
    int fmu;
    char type;
    fmi2ValueReference vr;
    char *text;
} Setting;

typedef struct {
    int source, target;
    char type;
    fmi2ValueReference source_vr, target_vr;
    double real; /* the published value */
    int integer, published;
} Connection;

static Fmu fmus[MAX_FMUS];
static Setting sets[MAX_SETS];
static Connection connections[MAX_CONNECTIONS];
static int probe_fmu[MAX_PROBES];
static fmi2ValueReference probe_vr[MAX_PROBES];
static int n_fmus, n_sets, n_connections, n_probes, failed;

static void log_message(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                        fmi2String message, ...) {
    va_list args;
    (void)env;
    fprintf(stderr, "[%s %d %s] ", name, (int)status, category);
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

static void check(fmi2Status status, const char *what, const Fmu *fmu) {
    if (status == fmi2OK) return;
    fprintf(stderr, "%s of %s returned %d\n", what, fmu->name, (int)status);
    failed = 1;
}

/* Exit 2 naming the bound when a plan holds more statements of one kind than this master has room for. */
static void room(int used, int most, const char *what) {
    if (used < most) return;
    fprintf(stderr, "plan: more than %d %s statements\n", most, what);
    exit(2);
}

/* Exit code 2, naming a plan line that is not one of the statements of this file's header. */
static int unreadable(const char *line) {
    fprintf(stderr, "plan: cannot read '%s'\n", line);
    return 2;
}

static int find(const char *name) {
    int k;
    for (k = 0; k < n_fmus; k++)
        if (strcmp(fmus[k].name, name) == 0) return k;
    fprintf(stderr, "plan: no fmu %s\n", name);
    exit(2);
}

#define LOAD(field, symbol) do { \
    f->field = (symbol##TYPE *)dlsym(f->library, #symbol); \
    if (f->field == NULL) { fprintf(stderr, "%s: missing %s\n", f->name, #symbol); exit(2); } } while (0)

static void load(Fmu *f, const char *library) {
    f->library = dlopen(library, RTLD_NOW | RTLD_LOCAL);
    if (f->library == NULL) { fprintf(stderr, "dlopen: %s\n", dlerror()); exit(2); }
    LOAD(instantiate, fmi2Instantiate); LOAD(setup_experiment, fmi2SetupExperiment);
    LOAD(enter_initialization, fmi2EnterInitializationMode); LOAD(exit_initialization, fmi2ExitInitializationMode);
    LOAD(set_real, fmi2SetReal); LOAD(set_integer, fmi2SetInteger); LOAD(set_boolean, fmi2SetBoolean);
    LOAD(set_string, fmi2SetString); LOAD(get_real, fmi2GetReal); LOAD(get_integer, fmi2GetInteger);
    LOAD(get_boolean, fmi2GetBoolean); LOAD(do_step, fmi2DoStep); LOAD(terminate, fmi2Terminate);
    LOAD(free_instance, fmi2FreeInstance);
}

static void apply(const Setting *s) {
    Fmu *f = &fmus[s->fmu];
    if (s->type == 'r') {
        fmi2Real v = strtod(s->text, NULL);
        check(f->set_real(f->c, &s->vr, 1, &v), "fmi2SetReal", f);
    } else if (s->type == 'i') {
        fmi2Integer v = atoi(s->text);
        check(f->set_integer(f->c, &s->vr, 1, &v), "fmi2SetInteger", f);
    } else if (s->type == 'b') {
        fmi2Boolean v = atoi(s->text) != 0;
        check(f->set_boolean(f->c, &s->vr, 1, &v), "fmi2SetBoolean", f);
    } else {
        fmi2String v = s->text;
        check(f->set_string(f->c, &s->vr, 1, &v), "fmi2SetString", f);
    }
}

/* Read the connected outputs of FMU k. */
static void publish(int k) {
    int j;
    for (j = 0; j < n_connections; j++) {
        Connection *c = &connections[j];
        Fmu *f = &fmus[c->source];
        if (c->source != k) continue;
        if (c->type == 'r') check(f->get_real(f->c, &c->source_vr, 1, &c->real), "fmi2GetReal", f);
        else if (c->type == 'i') check(f->get_integer(f->c, &c->source_vr, 1, &c->integer), "fmi2GetInteger", f);
        else check(f->get_boolean(f->c, &c->source_vr, 1, &c->integer), "fmi2GetBoolean", f);
        c->published = 1;
    }
}

/* Set the connected inputs of FMU k from the published outputs. */
static void deliver(int k) {
    int j;
    for (j = 0; j < n_connections; j++) {
        Connection *c = &connections[j];
        Fmu *f = &fmus[c->target];
        if (c->target != k || !c->published) continue;
        if (c->type == 'r') check(f->set_real(f->c, &c->target_vr, 1, &c->real), "fmi2SetReal", f);
        else if (c->type == 'i') check(f->set_integer(f->c, &c->target_vr, 1, &c->integer), "fmi2SetInteger", f);
        else check(f->set_boolean(f->c, &c->target_vr, 1, &c->integer), "fmi2SetBoolean", f);
    }
}

static void print_probes(double t) {
    int k;
    printf("%.17g", t);
    for (k = 0; k < n_probes; k++) {
        fmi2Real v = 0.0;
        check(fmus[probe_fmu[k]].get_real(fmus[probe_fmu[k]].c, &probe_vr[k], 1, &v), "fmi2GetReal", &fmus[probe_fmu[k]]);
        printf(" %.17g", v);
    }
    printf("\n");
}

int main(int argc, char **argv) {
    static char line[LINE];
    fmi2CallbackFunctions callbacks = {log_message, calloc, free, NULL, NULL};
    long long start = 0, stop = 0, base = 0, t;
    int k, j, have_run = 0;
    FILE *plan;
    if (argc != 2) { fprintf(stderr, "usage: master PLAN\n"); return 2; }
    plan = fopen(argv[1], "r");
    if (plan == NULL) { perror(argv[1]); return 2; }
    while (fgets(line, sizeof line, plan)) {
        char word[16], a[256], b[4096], c[4096], d[256], e[64];
        line[strcspn(line, "\n")] = '\0';
        if (sscanf(line, "%15s", word) != 1) continue;
        if (strcmp(word, "fmu") == 0) {
            Fmu *f = &fmus[n_fmus];
            room(n_fmus, MAX_FMUS, "fmu");
            if (sscanf(line, "fmu %63s %4095s %4095s %255s %63s", f->name, b, c, d, e) != 5) return unreadable(line);
            load(f, b);
            f->step_ns = atoll(e);
            f->c = f->instantiate(f->name, fmi2CoSimulation, c, d, &callbacks, fmi2False, fmi2False);
            if (f->c == NULL) { fprintf(stderr, "fmi2Instantiate of %s failed\n", f->name); return 1; }
            n_fmus++;
        } else if (strcmp(word, "set") == 0) {
            Setting *s = &sets[n_sets];
            char type[4];
            room(n_sets++, MAX_SETS, "set");
            int consumed = 0;
            if (sscanf(line, "set %255s %3s %u %n", a, type, &s->vr, &consumed) < 3) return unreadable(line);
            s->fmu = find(a);
            s->type = type[0];
            s->text = strdup(line + consumed);
        } else if (strcmp(word, "connect") == 0) {
            Connection *x = &connections[n_connections];
            char type[4], target[256];
            room(n_connections++, MAX_CONNECTIONS, "connect");
            if (sscanf(line, "connect %255s %3s %u %255s %u", a, type, &x->source_vr, target, &x->target_vr) != 5)
                return unreadable(line);
            x->source = find(a);
            x->target = find(target);
            x->type = type[0];
        } else if (strcmp(word, "probe") == 0) {
            room(n_probes, MAX_PROBES, "probe");
            if (sscanf(line, "probe %255s %u", a, &probe_vr[n_probes]) != 2) return unreadable(line);
            probe_fmu[n_probes++] = find(a);
        } else if (strcmp(word, "run") == 0) {
            if (sscanf(line, "run %lld %lld %lld", &start, &stop, &base) != 3) return unreadable(line);
            have_run = 1;
        } else {
            return unreadable(line);
        }
    }
    fclose(plan);
    if (!have_run || base <= 0) { fprintf(stderr, "plan: no run line\n"); return 2; }
    for (j = 0; j < n_sets; j++) apply(&sets[j]);
    for (k = 0; k < n_fmus; k++)
        check(fmus[k].setup_experiment(fmus[k].c, fmi2False, 0.0, start / 1e9, fmi2True, stop / 1e9),
              "fmi2SetupExperiment", &fmus[k]);
    for (k = 0; k < n_fmus; k++) check(fmus[k].enter_initialization(fmus[k].c), "fmi2EnterInitializationMode", &fmus[k]);
    for (j = 0; j < 2; j++) { /* settle values through chains of connections */
        for (k = 0; k < n_fmus; k++) publish(k);
        for (k = 0; k < n_fmus; k++) deliver(k);
    }
    for (k = 0; k < n_fmus; k++) check(fmus[k].exit_initialization(fmus[k].c), "fmi2ExitInitializationMode", &fmus[k]);
    for (k = 0; k < n_fmus; k++) publish(k);
    print_probes(start / 1e9);
    for (t = start; t < stop && !failed; t += base) {
        for (k = 0; k < n_fmus; k++)
            if ((t - start) % fmus[k].step_ns == 0) deliver(k);
        for (k = 0; k < n_fmus; k++)
            if ((t - start) % fmus[k].step_ns == 0)
                check(fmus[k].do_step(fmus[k].c, t / 1e9, fmus[k].step_ns / 1e9, fmi2True), "fmi2DoStep", &fmus[k]);
        for (k = 0; k < n_fmus; k++)
            if ((t + base - start) % fmus[k].step_ns == 0) publish(k);
        print_probes((t + base) / 1e9);
    }
    for (k = 0; k < n_fmus; k++) {
        check(fmus[k].terminate(fmus[k].c), "fmi2Terminate", &fmus[k]);
        fmus[k].free_instance(fmus[k].c);
    }
    for (j = 0; j < n_sets; j++) free(sets[j].text);
    return failed;
}
