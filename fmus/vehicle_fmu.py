"""Vehicle FMU: the nonlinear evaluation vehicle (plant.vehicle.EvaluationVehicle) behind FMI 2.0 CS.

Inputs plant.signals.VEHICLE_INPUTS, outputs plant.signals.VEHICLE_OUTPUTS, every vehicle parameter of
plant/vehicle.toml as a fixed Real parameter, ``active_arb`` (Boolean: False = passive torsion bars),
``two_track`` (Boolean: False = prescribed a_x, a_y as in the thesis; True = steering-driven two-track model with
Magic Formula tyres) and ``max_step`` (internal RK4 step).
"""
from __future__ import annotations

import dataclasses

from pythonfmu import Boolean, Fmi2Causality, Fmi2Variability

from fmus.fmu_base import ProjectSlave
from plant.params import ParameterError, load_params, parameter_names, parameter_units, params_from_values
from plant.signals import VEHICLE_INPUTS, VEHICLE_OUTPUTS
from plant.vehicle import EvaluationVehicle


class Vehicle(ProjectSlave):
    author = "semiactive-cosim"
    description = ("7-DOF nonlinear full car with semi-active dampers and (passive or active) anti-roll bars; "
                   "optional two-track lateral/yaw model with Magic Formula tyres")

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        defaults = dataclasses.asdict(load_params(self.resource("plant/vehicle.toml")))
        names = parameter_names() + ["max_step"]
        self._inputs_range = self.add_reals(VEHICLE_INPUTS, Fmi2Causality.input,
                                            start=[defaults["damper_c_min"] / 2 + defaults["damper_c_max"] / 2] * 4
                                            + [0.0] * (len(VEHICLE_INPUTS) - 4))
        self._outputs_range = self.add_reals(VEHICLE_OUTPUTS, Fmi2Causality.output)
        self._param_range = self.add_reals(names, Fmi2Causality.parameter,
                                           start=[defaults[n] for n in parameter_names()] + [1e-3],
                                           units=list(parameter_units(self.resource("plant/vehicle.toml")).values())
                                           + ["s"])
        self.active_arb = False
        self.register_variable(Boolean("active_arb", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed,
                                       description="True: active ARB actuators replace the passive torsion bars"))
        self.two_track = False
        self.register_variable(Boolean("two_track", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed,
                                       description="True: steering-driven two-track lateral/yaw model (a_y is an "
                                                   "output); False: prescribed a_x, a_y (thesis 7-DOF)"))
        self.car: EvaluationVehicle | None = None
        self._i0, self._i1 = self._inputs_range.start, self._inputs_range.stop
        self._o0, self._o1 = self._outputs_range.start, self._outputs_range.stop

    def exit_initialization_mode(self) -> None:
        v = self.values
        params = {n: v[self.index[n]] for n in parameter_names()}
        try:
            p = params_from_values(params, "FMU parameters")
            self.car = EvaluationVehicle(p, active_arb=bool(self.active_arb), max_step=v[self.index["max_step"]],
                                         two_track=bool(self.two_track))
        except (ParameterError, ValueError) as exc:
            raise ValueError(f"invalid vehicle parameter: {exc}") from None
        self._publish()

    def _publish(self) -> None:
        self.values[self._o0:self._o1] = self.car.outputs(self.values[self._i0:self._i1])

    def capture_internal(self):
        return self.car.state if self.car is not None else None

    def restore_internal(self, internal) -> None:
        if internal is not None:
            self.car.state = internal

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self.refuse_step(current_time, step_size):
            return False
        self.car.step(self.values[self._i0:self._i1], step_size)
        self._publish()
        return True
