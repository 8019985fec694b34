"""Base of the controller FMUs: measurements in, commands out, one run-time law object inside.

:class:`ControllerSlave` maps plant.signals.MEASUREMENTS -> law.step -> plant.signals.COMMANDS every
communication step.  The law is the catalogued controller's (:func:`controllers.registry.make_law`); a designed
controller builds it from the design artifact in ``resources/artifacts`` (matrices, weights, gamma, solver
status — see controllers.artifact), synthesised offline by ``cosim build``; the FMU never re-synthesises at
instantiate.  A catalogue entry's ``fmu_options`` become fixed Boolean parameters.

``fmus.build`` writes one tiny script per catalogued controller, a subclass naming the controller (pythonfmu needs
a class per FMU); everything else is here.
"""
from __future__ import annotations

from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Variability
from pythonfmu.enums import Fmi2Status

from controllers.artifact import load_artifact
from controllers.catalogue import SAMPLE_TIME_S, controller
from controllers.registry import make_law
from fmus.fmu_base import ProjectSlave
from plant.params import load_params, parameter_units
from plant.signals import COMMANDS, MEASUREMENTS

LIMIT_PARAMETERS = ["damper_c_min", "damper_c_max", "arb_torque_max", "arb_lever"]


class ControllerSlave(ProjectSlave):
    """Measurements in, commands out; subclasses set :attr:`controller_name` (the CLI name)."""

    controller_name: str = ""

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.entry = controller(self.controller_name)
        # hosts that take the step from the modelDescription (fmpy.simulate_fmu) run the law at its sample time
        self.default_experiment = DefaultExperiment(start_time=0.0, step_size=SAMPLE_TIME_S)
        toml = self.resource("plant/vehicle.toml")
        p = self._defaults = load_params(toml)
        units = parameter_units(toml)
        self._in = self.add_reals(MEASUREMENTS, Fmi2Causality.input)
        self._out = self.add_reals(COMMANDS, Fmi2Causality.output)
        self.add_reals(LIMIT_PARAMETERS, Fmi2Causality.parameter, start=[getattr(p, n) for n in LIMIT_PARAMETERS],
                       units=[units[n] for n in LIMIT_PARAMETERS])
        for option in self.entry.fmu_options:
            setattr(self, option.name, option.default)
            self.register_variable(Boolean(option.name, causality=Fmi2Causality.parameter,
                                           variability=Fmi2Variability.fixed, description=option.description))
        self.law = None

    def exit_initialization_mode(self) -> None:
        params = self._defaults.replace(**{n: self.values[self.index[n]] for n in LIMIT_PARAMETERS})
        artifact = None
        if self.entry.kind == "designed":
            artifact = load_artifact(self.resource(f"artifacts/{self.controller_name}.npz"))
        options = {o.name: bool(getattr(self, o.name)) for o in self.entry.fmu_options}
        self.law = make_law(self.controller_name, params, artifact, **options)
        self._command()

    def _command(self) -> None:
        self.values[self._out.start:self._out.stop] = self.law.step(self.values[self._in.start:self._in.stop])

    def capture_internal(self):
        return self.law  # the law's internal states (discrete controller, filters) travel with it

    def restore_internal(self, internal) -> None:
        if internal is not None:
            self.law = internal

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self.refuse_step(current_time, step_size):
            return False
        if self.entry.sampled and abs(step_size - self.law.sample_time) > 1e-9 * self.law.sample_time:
            self.log(f"communication step {step_size!r} s at t={current_time:.6g} s is not the design sample time "
                     f"{self.law.sample_time!r} s of this controller", Fmi2Status.error)
            return False
        self._command()
        return True
