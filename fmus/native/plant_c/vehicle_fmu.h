/* vehicle_fmu.h -- model adapter of the native Vehicle FMU (plant_fmu.h): the car is the whole FMU state. */
#ifndef VEHICLE_FMU_H
#define VEHICLE_FMU_H

#include "vehicle_model.h"

typedef struct {
    Vehicle car;
} FmuModel;

typedef struct {
    int unused; /* the vehicle loads nothing */
} FmuResources;

#endif
