/* vehicle_model.h -- the nonlinear evaluation vehicle of plant/vehicle.py in C99 (semiactive-cosim, fmus.native).
 *
 * The same model, state layout, inputs and outputs as plant.vehicle.EvaluationVehicle: the full kinematics (4.1)
 * with sin/cos, gravity and static preloads, tyre lift-off (4.4), progressive bump and rebound stops, semi-active
 * dampers with first-order command lag and hard saturation (2.1, 5.3), passive torsion bars or active ARBs with
 * first-order dynamics, force and rate limits, the optional two-track lateral/yaw model with Magic Formula tyres
 * (plant/tire.py) and jacking forces, classical RK4 at an internal step <= max_step.
 *
 * Every expression follows the operation order of the Python code it mirrors (named in the comments), and the
 * library is compiled with -ffp-contract=off: with the same libm the results are the Python results, bit for bit.
 *
 * No globals, no allocation: a Vehicle is a plain struct (a struct copy is a complete copy of the car).
 */
#ifndef VEHICLE_MODEL_H
#define VEHICLE_MODEL_H

#include <stddef.h>

#include "plant_params.h" /* generated: PLANT_PARAMS(X), the names of plant.params.parameter_names() in order */

#define VM_N_STATES 24
#define VM_N_BODY_STATES 14
#define VM_N_INPUTS 18
#define VM_N_OUTPUTS 53
/* the lateral states (plant.vehicle: _X_VY, _X_R, _X_PSI, _X_Y) */
#define VM_X_VY 20
#define VM_X_R 21
#define VM_X_PSI 22
#define VM_X_Y 23
/* indices into the input vector, plant.signals.VEHICLE_INPUTS */
#define VM_U_CCMD 0
#define VM_U_ARBCMD 4
#define VM_U_ROADZ 6
#define VM_U_ROADV 10
#define VM_U_AX 14
#define VM_U_AY 15
#define VM_U_STEER 16
#define VM_U_SPEED 17
/* indices into the output vector, plant.signals.VEHICLE_OUTPUTS */
#define VM_Y_A_Y_CG 40
#define VM_Y_YAW_RATE 41
/* below this forward speed [m/s] the two-track model holds its lateral states (plant.vehicle.MIN_TWO_TRACK_SPEED) */
#define VM_MIN_TWO_TRACK_SPEED 1.0

/* The vehicle parameters, fields named and ordered as plant.params.VehicleParams. */
typedef struct {
#define PLANT_PARAM_FIELD(name) double name;
    PLANT_PARAMS(PLANT_PARAM_FIELD)
#undef PLANT_PARAM_FIELD
} PlantParams;

/* One Magic Formula lateral tyre, plant.tire.MagicFormulaTire (its attributes, same names). */
typedef struct {
    double fz0, mu, mu_load_sensitivity, cornering_stiffness_factor, cornering_stiffness_load;
    double shape_factor, curvature_factor, stiffness_scale, friction_scale;
} MfTire;

/* The car: parameters, the quantities plant.params derives from them, the mode and the state. */
typedef struct {
    PlantParams p;
    int active_arb; /* 0: passive torsion bars; 1: active ARB actuators */
    int two_track;  /* 0: prescribed a_x, a_y (thesis 7-DOF); 1: steering-driven two-track model */
    double max_step;
    /* derived at vm_init, as plant.params.VehicleParams' properties compute them */
    double a[4], b[4];            /* corner_x, corner_y: pitch and roll levers of (4.2) */
    double k[4], mt[4];           /* k_s, m_t per corner */
    double w_spring[4], n_static[4]; /* static_spring_loads, static_tire_loads */
    double x_pos[4];              /* longitudinal wheel positions, forward positive (EvaluationVehicle._x_pos) */
    double jack[4];               /* jacking lever h_rc / y_p (EvaluationVehicle._jack) */
    double c_nominal, arb_force_max, damper_tau, arb_tau, total_mass;
    MfTire tire[4];               /* front, front, rear, rear (MagicFormulaTire.axle_tires) */
    double x[VM_N_STATES];        /* the state, layout of plant/vehicle.py */
} Vehicle;

/* The corner quantities of one right-hand-side evaluation (EvaluationVehicle.evaluate's detail dict). */
typedef struct {
    double defl[4], defl_rate[4], damper_c[4], damper_f[4], tire_f[4], arb_f[2], a_y;
    double slip_angle[4], tire_fy[4];
} VmCorners;

/* Parameters from an array in plant.params.parameter_names() order (the FMU's parameter value references). */
void vm_params_from_array(PlantParams *p, const double *values);
/* Check a parameter set as plant.params._build does, plus max_step > 0 (EvaluationVehicle); 0 if valid, else
 * -1 with a one-line message naming the parameter. */
int vm_params_check(const double *values, double max_step, char *message, size_t size);
/* Set up the car (derived quantities) and put it at static equilibrium (EvaluationVehicle.__init__). */
void vm_init(Vehicle *v, const PlantParams *p, int active_arb, int two_track, double max_step);
/* Static equilibrium: all deviations zero, dampers at c^0, ARB forces 0 (EvaluationVehicle.reset). */
void vm_reset(Vehicle *v);
/* dx/dt at state x and inputs u and, if corners is not NULL, the corner quantities (EvaluationVehicle.evaluate). */
void vm_evaluate(const Vehicle *v, const double *x, const double *u, double *dx, VmCorners *corners);
/* Advance the state by dt with inputs u held (EvaluationVehicle.step: RK4, ceil(dt / max_step) internal steps). */
void vm_step(Vehicle *v, const double *u, double dt);
/* The outputs (plant.signals.VEHICLE_OUTPUTS) at the current state (EvaluationVehicle.outputs). */
void vm_outputs(const Vehicle *v, const double *u, double *y);
/* Magic Formula lateral force [N] at slip angle [rad] and normal load [N] (MagicFormulaTire.lateral_force). */
double vm_tire_lateral_force(const MfTire *t, double slip_angle, double fz);
/* Cornering stiffness [N/rad] at normal load fz (MagicFormulaTire.cornering_stiffness). */
double vm_tire_cornering_stiffness(const MfTire *t, double fz);
/* The front and rear tyres of a parameter set (MagicFormulaTire.axle_tires). */
void vm_axle_tires(const PlantParams *p, MfTire *front, MfTire *rear);
/* static_tire_loads of plant.params (W_p + m_t,p g) */
void vm_static_tire_loads(const PlantParams *p, double loads[4]);

#endif
