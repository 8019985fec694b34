/* plant_lib.c -- the native vehicle and road for in-process use (ctypes: fmus/native/plant_lib.py), no FMI.
 *
 * One PlantSim is a car (vehicle_model.c) on a scenario (road_model.c) exchanging with a controller in the order
 * of controllers/closed_loop.simulate_closed_loop: at t_0 the road signals and the car's outputs with nominal
 * dampers; at step k (t_k = k h) the road signals at t_k with the car's yaw rate of step k-1, then the car
 * stepped over [t_{k-1}, t_k] with the controller's commands of step k-1 and those road signals, then its
 * outputs.  plant_run_fmi runs the whole loop with a native controller FMU's functions (already initialised by
 * the caller), writing every sample; plant_exchange is one exchange for a controller in Python.
 *
 * No globals; memory is allocated in plant_new only.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "road_model.h"
#include "vehicle_model.h"

#if defined(_WIN32)
#define PLANT_API __declspec(dllexport)
#else
#define PLANT_API __attribute__((visibility("default")))
#endif

#define N_COMMANDS 6
#define N_MEASUREMENTS 20
/* a row of plant_run_fmi: time, VEHICLE_OUTPUTS, COMMANDS, ROAD_OUTPUTS (controllers.closed_loop's columns) */
#define ROW (1 + VM_N_OUTPUTS + N_COMMANDS + RM_N_OUTPUTS)

typedef struct {
    Vehicle car;
    RoadModel road;
    RoadTables tables;
    double u[VM_N_INPUTS];  /* the car's inputs: commands, then the road outputs */
    double y[VM_N_OUTPUTS]; /* the car's outputs of the latest exchange */
} PlantSim;

/* The FMI 2.0 functions and value references of a native controller FMU instance (set up by the caller). */
typedef int (*SetRealFn)(void *, const unsigned *, size_t, const double *);
typedef int (*GetRealFn)(void *, const unsigned *, size_t, double *);
typedef int (*DoStepFn)(void *, double, double, int);
typedef struct {
    void *component;
    SetRealFn set_real;
    GetRealFn get_real;
    DoStepFn do_step;
    unsigned in_vr[N_MEASUREMENTS];
    unsigned out_vr[N_COMMANDS];
    int measurement_outputs[N_MEASUREMENTS]; /* index into VEHICLE_OUTPUTS of each measurement */
} FmiController;

PLANT_API int plant_abi_version(void) { return 1; }
PLANT_API int plant_n_outputs(void) { return VM_N_OUTPUTS; }
PLANT_API int plant_n_road_outputs(void) { return RM_N_OUTPUTS; }
PLANT_API int plant_row_size(void) { return ROW; }

/* A car with parameters (parameter_names() order) on the scenario of a road data file (fmus.native.road_tables). */
PLANT_API PlantSim *plant_new(const double *params, int active_arb, int two_track, double max_step,
                              const char *road_data, char *message, size_t size) {
    PlantParams p;
    PlantSim *s;
    if (vm_params_check(params, max_step, message, size) != 0) return NULL;
    s = (PlantSim *)calloc(1, sizeof(PlantSim));
    if (s == NULL) {
        snprintf(message, size, "out of memory");
        return NULL;
    }
    vm_params_from_array(&p, params);
    vm_init(&s->car, &p, active_arb, two_track, max_step);
    if (rm_load(road_data, &s->tables, &s->road.sc, message, size) != 0) {
        free(s);
        return NULL;
    }
    if (p.contact_length != s->road.sc.contact_length) {
        snprintf(message, size, "contact_length %.17g differs from the road data's %.17g", p.contact_length,
                 s->road.sc.contact_length);
        rm_free(&s->tables);
        free(s);
        return NULL;
    }
    if (rm_init(&s->road, &s->tables, &p, message, size) != 0) {
        rm_free(&s->tables);
        free(s);
        return NULL;
    }
    return s;
}

PLANT_API void plant_free(PlantSim *s) {
    if (s == NULL) return;
    rm_free(&s->tables);
    free(s);
}

/* t_0: the road signals at 0 (yaw rate 0) and the car's outputs with nominal dampers, ARB commands 0. */
PLANT_API void plant_start(PlantSim *s, double *y, double *road) {
    int i;
    vm_reset(&s->car);
    s->road.integral = 0.0;
    s->road.last_t = 0.0;
    for (i = 0; i < 4; i++) s->u[i] = s->car.c_nominal;
    s->u[4] = s->u[5] = 0.0;
    rm_outputs(&s->road, &s->tables, 0.0, 0.0, s->u + N_COMMANDS);
    vm_outputs(&s->car, s->u, s->y);
    memcpy(y, s->y, sizeof s->y);
    memcpy(road, s->u + N_COMMANDS, RM_N_OUTPUTS * sizeof(double));
}

/* Step k >= 1 of the in-process loop: road at t = k h with the last yaw rate, car over h with the commands. */
PLANT_API void plant_exchange(PlantSim *s, long k, double h, const double *commands, double *y, double *road) {
    const double t = (double)k * h;
    rm_outputs(&s->road, &s->tables, t, s->y[VM_Y_YAW_RATE], s->u + N_COMMANDS);
    memcpy(s->u, commands, N_COMMANDS * sizeof(double));
    vm_step(&s->car, s->u, h);
    vm_outputs(&s->car, s->u, s->y);
    memcpy(y, s->y, sizeof s->y);
    memcpy(road, s->u + N_COMMANDS, RM_N_OUTPUTS * sizeof(double));
}

static void write_row(double *row, double t, const double *y, const double *commands, const double *road) {
    row[0] = t;
    memcpy(row + 1, y, VM_N_OUTPUTS * sizeof(double));
    memcpy(row + 1 + VM_N_OUTPUTS, commands, N_COMMANDS * sizeof(double));
    memcpy(row + 1 + VM_N_OUTPUTS + N_COMMANDS, road, RM_N_OUTPUTS * sizeof(double));
}

static void measurements(const FmiController *c, const double *y, double *m) {
    int i;
    for (i = 0; i < N_MEASUREMENTS; i++) m[i] = y[c->measurement_outputs[i]];
}

/* The first half of a loop with a controller FMU: row 0's car and road values, and the measurements to set on
 * the controller before its fmi2ExitInitializationMode. */
PLANT_API void plant_fmi_begin(PlantSim *s, const FmiController *c, double *data, double *m) {
    double y[VM_N_OUTPUTS], road[RM_N_OUTPUTS];
    plant_start(s, y, road);
    write_row(data, 0.0, y, s->u, road); /* commands filled in by plant_run_fmi */
    measurements(c, y, m);
}

/* The rest: u_0 from the (initialised) controller, then n steps; data holds (n + 1) rows.  Returns the number of
 * rows written (n + 1), or -(k + 1) if the controller failed at step k. */
PLANT_API long plant_run_fmi(PlantSim *s, const FmiController *c, long n, double h, double *data) {
    double u[N_COMMANDS], m[N_MEASUREMENTS], y[VM_N_OUTPUTS], road[RM_N_OUTPUTS];
    long k;
    if (c->get_real(c->component, c->out_vr, N_COMMANDS, u) > 1) return -1;
    memcpy(data + 1 + VM_N_OUTPUTS, u, sizeof u);
    for (k = 1; k <= n; k++) {
        plant_exchange(s, k, h, u, y, road);
        measurements(c, y, m);
        if (c->set_real(c->component, c->in_vr, N_MEASUREMENTS, m) > 1 ||
            c->do_step(c->component, (double)(k - 1) * h, h, 1) > 1 ||
            c->get_real(c->component, c->out_vr, N_COMMANDS, u) > 1)
            return -(k + 1);
        write_row(data + k * ROW, (double)k * h, y, u, road);
    }
    return n + 1;
}
