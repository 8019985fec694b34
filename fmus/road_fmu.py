"""Road/manoeuvre FMU: the road heights and velocities at the four wheels and a_x, a_y, steer, speed of a scenario.

The scenario is the String parameter ``scenario`` holding the TOML text of a scenario file (plant.scenario);
its default is the built-in two-bumps file.  Every vehicle parameter is a Real parameter with the same name as on
the vehicle FMU: the signals depend on the wheelbase, the contact length and the handling data, and a
steering-driven sine with dwell takes its amplitude from a simulated slowly increasing steer test of the car
(plant.fmvss126).  The input ``yaw_rate`` is the car's yaw rate, read by the driver of a steering-driven turn.
"""
from __future__ import annotations

import math
from pathlib import Path

from pythonfmu import Fmi2Causality, Fmi2Variability, String

from fmus.fmu_base import ProjectSlave
from plant.manoeuvre import Manoeuvre
from plant.params import ParameterError, load_params, parameter_names, parameter_units, params_from_values
from plant.road import RoadGenerator
from plant.scenario import parse_scenario
from plant.signals import ROAD_INPUTS, ROAD_OUTPUTS

ROAD_PARAMETERS = parameter_names()


class Road(ProjectSlave):
    author = "semiactive-cosim"
    description = ("Road profile (4 wheels, rear delayed by wheelbase/speed) and manoeuvre (a_x, a_y, steer) "
                   "of a scenario")

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        p = self._defaults = load_params(self.resource("plant/vehicle.toml"))
        self._out = self.add_reals(ROAD_OUTPUTS, Fmi2Causality.output)
        self._yaw_rate = self.add_reals(ROAD_INPUTS, Fmi2Causality.input).start
        self.add_reals(ROAD_PARAMETERS, Fmi2Causality.parameter, start=[getattr(p, n) for n in ROAD_PARAMETERS],
                       units=list(parameter_units(self.resource("plant/vehicle.toml")).values()))
        default = Path(self.resource("plant/scenarios/two-bumps.toml"))
        self.scenario = default.read_text() if default.exists() else ""
        self.register_variable(String("scenario", causality=Fmi2Causality.parameter,
                                      variability=Fmi2Variability.fixed,
                                      description="TOML text of the scenario (plant.scenario schema)"))
        self._road: RoadGenerator | None = None
        self._manoeuvre: Manoeuvre | None = None
        self._stop_time: float | None = None

    def setup_experiment(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        # the road is tabulated only as far as the car drives (plant.road.RoadGenerator's stop_time_s)
        self._stop_time = float(stop_time) if stop_time is not None and math.isfinite(stop_time) else None

    def exit_initialization_mode(self) -> None:
        try:
            p = params_from_values({n: self.values[self.index[n]] for n in ROAD_PARAMETERS}, "FMU parameters")
        except ParameterError as exc:
            raise ValueError(f"invalid vehicle parameter: {exc}") from None
        scenario = parse_scenario(self.scenario, source="scenario parameter")
        self._road = RoadGenerator(scenario, wheelbase_m=p.wheelbase, contact_length_m=p.contact_length,
                                   stop_time_s=self._stop_time)
        self._manoeuvre = Manoeuvre.for_vehicle(scenario, p)
        self._speed = [scenario.speed_m_s]
        self._publish(0.0)

    def _publish(self, t: float) -> None:
        self.values[self._out.start:self._out.stop] = (
            self._road.sample(t) + list(self._manoeuvre.sample(t, self.values[self._yaw_rate])) + self._speed)

    def capture_internal(self):
        return self._manoeuvre.driver  # the turn driver's integral (None when no driver)

    def restore_internal(self, internal) -> None:
        if internal is not None:
            self._manoeuvre.driver = internal

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self.refuse_step(current_time, step_size):
            return False
        self._publish(current_time + step_size)
        return True
