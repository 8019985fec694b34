/* vehicle_fmu.c -- the native Vehicle FMU's model adapter (fmus/vehicle_fmu.py in C).
 *
 * Value references (those of the pythonfmu Vehicle FMU): inputs plant.signals.VEHICLE_INPUTS from 0, outputs
 * VEHICLE_OUTPUTS from VEHICLE_VR_OUTPUTS, the parameters of plant/vehicle.toml in parameter_names() order from
 * VEHICLE_VR_PARAMS, then max_step; Booleans active_arb and two_track.
 */
#include <stdio.h>
#include <string.h>

#include "plant_fmu.h"

/* the generated layout and the model agree (compile-time checks) */
typedef char vehicle_inputs_match[(VEHICLE_VR_OUTPUTS - VEHICLE_VR_INPUTS == VM_N_INPUTS) ? 1 : -1];
typedef char vehicle_outputs_match[(VEHICLE_VR_PARAMS - VEHICLE_VR_OUTPUTS == VM_N_OUTPUTS) ? 1 : -1];
typedef char vehicle_params_match[(VEHICLE_VR_MAX_STEP - VEHICLE_VR_PARAMS == PLANT_N_PARAMS) ? 1 : -1];

int fmu_initialize(FmuModel *m, FmuResources *res, const fmi2Real *r, const fmi2Boolean *b, const char *const *s,
                   const char *resource_dir, char *message, size_t size) {
    PlantParams p;
    char detail[512];
    (void)res;
    (void)s;
    (void)resource_dir;
    /* Vehicle.exit_initialization_mode: params_from_values, then EvaluationVehicle(...) */
    if (vm_params_check(r + VEHICLE_VR_PARAMS, r[VEHICLE_VR_MAX_STEP], detail, sizeof detail) != 0) {
        snprintf(message, size, "invalid vehicle parameter: FMU parameters: %s", detail);
        return -1;
    }
    vm_params_from_array(&p, r + VEHICLE_VR_PARAMS);
    vm_init(&m->car, &p, b[VEHICLE_B_ACTIVE_ARB] != fmi2False, b[VEHICLE_B_TWO_TRACK] != fmi2False,
            r[VEHICLE_VR_MAX_STEP]);
    return 0;
}

/* Vehicle._publish: the outputs at the current state and the current inputs */
void fmu_publish_initial(FmuModel *m, const FmuResources *res, fmi2Real *r) {
    (void)res;
    vm_outputs(&m->car, r + VEHICLE_VR_INPUTS, r + VEHICLE_VR_OUTPUTS);
}

/* Vehicle.do_step: EvaluationVehicle.step over the communication step, then the outputs */
void fmu_do_step(FmuModel *m, const FmuResources *res, fmi2Real *r, fmi2Real t, fmi2Real h) {
    (void)res;
    (void)t;
    vm_step(&m->car, r + VEHICLE_VR_INPUTS, h);
    vm_outputs(&m->car, r + VEHICLE_VR_INPUTS, r + VEHICLE_VR_OUTPUTS);
}

int fmu_state_matches(const FmuModel *m, const FmuResources *res) {
    (void)m;
    (void)res;
    return 1; /* a saved car is complete: parameters, mode and state */
}

void fmu_release(FmuResources *res) { (void)res; }
