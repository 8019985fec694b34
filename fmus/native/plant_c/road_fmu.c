/* road_fmu.c -- the native Road FMU's model adapter (fmus/road_fmu.py in C).
 *
 * Value references (those of the pythonfmu Road FMU): outputs plant.signals.ROAD_OUTPUTS from 0, the input
 * yaw_rate, the vehicle parameters in parameter_names() order from ROAD_VR_PARAMS; the String parameter
 * scenario.
 *
 * The scenarios are those the FMU was built for (resources/roads/index.txt; per scenario <name>.toml, its text,
 * and <name>.road, its data from fmus.native.road_tables).  The String parameter scenario selects one: either its
 * name or its TOML text (the text the pythonfmu Road takes; compared with the built file's text, line endings
 * and trailing white space aside).  Anything else is refused at fmi2ExitInitializationMode with a message that
 * lists the scenarios the FMU holds and how to build a native Road for another file.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "plant_fmu.h"

#define MAX_PATH_TEXT 4096
#define MAX_SCENARIOS 256
#define MAX_NAME 128

/* the generated layout and the model agree (compile-time checks) */
typedef char road_outputs_match[(ROAD_VR_YAW_RATE - ROAD_VR_OUTPUTS == RM_N_OUTPUTS) ? 1 : -1];
typedef char road_params_match[(FMU_N_REALS - ROAD_VR_PARAMS == PLANT_N_PARAMS) ? 1 : -1];

/* x in the shortest of %.15g / %.17g that reads back as x */
static void format_exact(char *out, size_t size, double x) {
    snprintf(out, size, "%.15g", x);
    if (strtod(out, NULL) != x) snprintf(out, size, "%.17g", x);
}

/* A whole text file, NUL-terminated (malloc'ed), or NULL. */
static char *read_text(const char *path) {
    FILE *f = fopen(path, "rb");
    long n;
    char *text;
    if (f == NULL) return NULL;
    if (fseek(f, 0, SEEK_END) != 0 || (n = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
        fclose(f);
        return NULL;
    }
    text = (char *)malloc((size_t)n + 1);
    if (text != NULL && fread(text, 1, (size_t)n, f) != (size_t)n) {
        free(text);
        text = NULL;
    }
    fclose(f);
    if (text != NULL) text[n] = 0;
    return text;
}

/* Equal texts, with CR LF read as LF and trailing white space ignored. */
static int same_text(const char *a, const char *b) {
    for (;;) {
        if (a[0] == '\r' && a[1] == '\n') a++;
        if (b[0] == '\r' && b[1] == '\n') b++;
        if (*a == *b) {
            if (*a == 0) return 1;
            a++, b++;
            continue;
        }
        while (*a == ' ' || *a == '\t' || *a == '\r' || *a == '\n') a++;
        while (*b == ' ' || *b == '\t' || *b == '\r' || *b == '\n') b++;
        return *a == 0 && *b == 0;
    }
}

/* The scenario names of resources/roads/index.txt (one a line); their count, or -1. */
static int read_index(const char *resource_dir, char names[][MAX_NAME], int capacity) {
    char path[MAX_PATH_TEXT];
    char *text, *line, *next;
    int n = 0;
    snprintf(path, sizeof path, "%s/roads/index.txt", resource_dir);
    text = read_text(path);
    if (text == NULL) return -1;
    for (line = text; *line && n < capacity; line = next) {
        size_t len;
        next = strchr(line, '\n');
        next = next ? next + 1 : line + strlen(line);
        len = (size_t)(next - line);
        while (len > 0 && (line[len - 1] == '\n' || line[len - 1] == '\r')) len--;
        if (len == 0 || len >= MAX_NAME) continue;
        memcpy(names[n], line, len);
        names[n][len] = 0;
        n++;
    }
    free(text);
    return n;
}

/* Which built scenario the String parameter names (its name or its text); -1 if none. */
static int select_scenario(const char *resource_dir, const char *wanted, char names[][MAX_NAME], int n) {
    char path[MAX_PATH_TEXT];
    int k;
    for (k = 0; k < n; k++)
        if (strcmp(wanted, names[k]) == 0) return k;
    for (k = 0; k < n; k++) {
        char *text;
        int same;
        snprintf(path, sizeof path, "%s/roads/%s.toml", resource_dir, names[k]);
        text = read_text(path);
        same = text != NULL && same_text(text, wanted);
        free(text);
        if (same) return k;
    }
    return -1;
}

int fmu_initialize(FmuModel *m, FmuResources *res, const fmi2Real *r, const fmi2Boolean *b, const char *const *s,
                   const char *resource_dir, char *message, size_t size) {
    char detail[768], path[MAX_PATH_TEXT], list[1024];
    PlantParams p;
    int n, k;
    (void)b;
    /* Road.exit_initialization_mode: params_from_values (the road has no max_step: 1 ms stands in) */
    if (vm_params_check(r + ROAD_VR_PARAMS, 1e-3, detail, sizeof detail) != 0) {
        snprintf(message, size, "invalid vehicle parameter: FMU parameters: %s", detail);
        return -1;
    }
    vm_params_from_array(&p, r + ROAD_VR_PARAMS);
    {
        char (*index)[MAX_NAME] = (char (*)[MAX_NAME])malloc(sizeof(char[MAX_SCENARIOS][MAX_NAME]));
        if (index == NULL) {
            snprintf(message, size, "out of memory");
            return -1;
        }
        n = read_index(resource_dir, index, MAX_SCENARIOS);
        if (n <= 0) {
            free(index);
            snprintf(message, size, "no scenario data in %s/roads (index.txt missing or empty)", resource_dir);
            return -1;
        }
        k = select_scenario(resource_dir, s[0], index, n);
        if (k < 0) {
            int j;
            list[0] = 0;
            for (j = 0; j < n; j++) {
                if (j > 0) strncat(list, ", ", sizeof list - strlen(list) - 1);
                strncat(list, index[j], sizeof list - strlen(list) - 1);
            }
            free(index);
            snprintf(message, size,
                     "scenario parameter: not a scenario this native Road.fmu was built for (it holds: %s); give "
                     "one of these names or its TOML text, or build a native Road for your file: python -m "
                     "fmus.native --road-scenario FILE.toml --out DIR", list);
            return -1;
        }
        snprintf(path, sizeof path, "%s/roads/%s.road", resource_dir, index[k]);
        if (rm_load(path, &res->tables, &m->road.sc, detail, sizeof detail) != 0) {
            free(index);
            snprintf(message, size, "%s", detail);
            return -1;
        }
        if (p.contact_length != m->road.sc.contact_length) {
            char given[32], built[32];
            format_exact(given, sizeof given, p.contact_length);
            format_exact(built, sizeof built, m->road.sc.contact_length);
            snprintf(message, size,
                     "parameter contact_length = %s differs from %s, the contact length the road grids of "
                     "scenario '%s' were computed for; build a native Road for it: python -m fmus.native "
                     "--road-scenario FILE.toml --param contact_length=%s --out DIR",
                     given, built, index[k], given);
            free(index);
            rm_free(&res->tables);
            return -1;
        }
        free(index);
    }
    if (rm_init(&m->road, &res->tables, &p, detail, sizeof detail) != 0) {
        snprintf(message, size, "%s", detail);
        rm_free(&res->tables);
        return -1;
    }
    m->scenario = k;
    return 0;
}

/* Road.exit_initialization_mode publishes at t = 0 (whatever the start time, as the pythonfmu Road does) */
void fmu_publish_initial(FmuModel *m, const FmuResources *res, fmi2Real *r) {
    rm_outputs(&m->road, &res->tables, 0.0, r[ROAD_VR_YAW_RATE], r + ROAD_VR_OUTPUTS);
}

/* Road.do_step: the outputs at the end of the step */
void fmu_do_step(FmuModel *m, const FmuResources *res, fmi2Real *r, fmi2Real t, fmi2Real h) {
    rm_outputs(&m->road, &res->tables, t + h, r[ROAD_VR_YAW_RATE], r + ROAD_VR_OUTPUTS);
}

int fmu_state_matches(const FmuModel *m, const FmuResources *res) {
    return m->road.key == 0 || m->road.key == res->tables.key;
}

void fmu_release(FmuResources *res) { rm_free(&res->tables); }
