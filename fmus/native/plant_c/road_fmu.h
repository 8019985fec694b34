/* road_fmu.h -- model adapter of the native Road FMU (plant_fmu.h). */
#ifndef ROAD_FMU_H
#define ROAD_FMU_H

#include "road_model.h"

typedef struct {
    RoadModel road;
    int scenario; /* index of the loaded scenario in resources/roads/index.txt */
} FmuModel;

typedef struct {
    RoadTables tables;
} FmuResources;

#endif
