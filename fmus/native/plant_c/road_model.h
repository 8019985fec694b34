/* road_model.h -- the road and manoeuvre generator of plant/road.py and plant/manoeuvre.py in C99
 * (semiactive-cosim, fmus.native).
 *
 * What needs numpy is computed from the scenario at build time by fmus.native.road_tables and read here from a
 * scenario data file: the tyre-enveloped height and slope grids of each track (plant.road.RoadProfile, ISO 8608
 * random roads included) and the scenario's numbers.  Everything that depends on the vehicle parameters except
 * the contact length (which the grids were computed for) is computed here at initialisation from the
 * parameters, as the Python does: the rear delay (wheelbase), the turn's feedforward steering (linear
 * single-track understeer gradient), the sine-with-dwell amplitude A from a simulated slowly increasing steer
 * test of the passive two-track car (plant.fmvss126, on the C vehicle of vehicle_model.c), and the single-track
 * stand-in's a_y response of a prescribed-a_y sine with dwell (plant.manoeuvre.SingleTrack.simulate).
 *
 * Every expression follows the operation order of the Python code it mirrors; compile with -ffp-contract=off.
 */
#ifndef ROAD_MODEL_H
#define ROAD_MODEL_H

#include <stddef.h>

#include "vehicle_model.h"

#define RM_N_OUTPUTS 12 /* plant.signals.ROAD_OUTPUTS: road_z (4), road_v (4), a_x, a_y, steer, speed */
#define RM_LATERAL_NONE 0
#define RM_LATERAL_TURN 1
#define RM_LATERAL_SINE_DWELL 2
#define RM_DATA_VERSION 1.0

/* One track's tabulated profile (RoadProfile: x0_m, _inv_dx, _last, height_after_m, _z, _s). */
typedef struct {
    double x0, inv_dx, last, height_after;
    long count;
    const double *z, *s; /* count values each, into RoadTables.data */
} RoadTrack;

/* The scenario's numbers as read from its data file (plant.scenario.Scenario). */
typedef struct {
    double speed;         /* speed_m_s */
    double duration;      /* duration_s */
    int lateral;          /* RM_LATERAL_* */
    int steering;         /* lateral.drive == "steering" */
    double sign;          /* +1 left, -1 right */
    double radius, angle_deg, start, transition;     /* Turn */
    double frequency, dwell, amplitude_factor;       /* SineDwell (start shared) */
    int longitudinal;     /* 0 none, 1 constant */
    double a_x, a_x_start;
    double contact_length; /* the contact length the grids were computed for */
} RoadScenario;

/* What a road loads at initialisation and never changes: the grids and the stand-in's a_y table. */
typedef struct {
    double *data;         /* the data file's doubles (owns the grids) */
    RoadTrack left, right;
    double *a_y_table;    /* SineDwell with prescribed a_y: the single-track response (LateralInput._a_y_table) */
    long a_y_count;
    unsigned long long key; /* fingerprint of the scenario data and the parameters */
} RoadTables;

/* The road's plain-value state: scenario, derived manoeuvre constants, the turn driver. */
typedef struct {
    RoadScenario sc;
    PlantParams p;
    double wheelbase;
    /* Turn (LateralInput.__init__) */
    double a_max, t1, hold, t2, end, steer_per_a_y;
    /* SineDwell */
    double steer_03g, steer_amplitude, inv_dt;
    /* YawRateDriver (a steering-driven turn) */
    int has_driver;
    double k_p, k_i, integral, last_t;
    unsigned long long key; /* RoadTables.key of the tables this state belongs to */
} RoadModel;

/* Read a scenario data file (fmus.native.road_tables) into tables and sc; 0 or -1 with a message. */
int rm_load(const char *path, RoadTables *tables, RoadScenario *sc, char *message, size_t size);
/* Derived quantities from the parameters (Manoeuvre.for_vehicle, RoadGenerator); may allocate the stand-in's
 * a_y table in tables.  0 or -1 with a message (e.g. the slowly increasing steer test finds no 0.375 g). */
int rm_init(RoadModel *m, RoadTables *tables, const PlantParams *p, char *message, size_t size);
/* The road outputs at time t with the car's latest yaw rate (Road._publish; advances the driver). */
void rm_outputs(RoadModel *m, const RoadTables *tables, double t, double yaw_rate, double *y);
/* Effective height and slope of a track at distance x (RoadProfile.at). */
void rm_track_at(const RoadTrack *track, double x, double *z, double *s);
/* Free the loaded data (safe on zeroed tables). */
void rm_free(RoadTables *tables);
/* FMVSS 126 slowly increasing steer test (plant.fmvss126.slowly_increasing_steer): A at the road wheels [rad]. */
int rm_slowly_increasing_steer(const PlantParams *p, double speed, double *road_wheel_a, double *handwheel_a_deg,
                               char *message, size_t size);

#endif
