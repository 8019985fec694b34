"""What every FMU of this project shares: fast Real variable storage, input checks, units, ModelStructure.

pythonfmu's defaults leave the modelDescription incomplete for FMI 2.0 (no InitialUnknowns, no units);
:class:`ProjectSlave` completes it so that ``fmpy.validation.validate_fmu`` finds zero problems:

* ``<UnitDefinitions>`` with SI base-unit exponents for every unit used (FMI 2.0 section 2.2.2);
* ``<ModelStructure><Outputs>`` and ``<InitialUnknowns>`` listing every output (initial="calculated");
  no ``dependencies`` attribute, which FMI 2.0 reads as "may depend on every input" — true, and safe;
* Real variables with ``unit`` attributes.

FMU state (``canGetAndSetFMUstate``, ``canSerializeFMUstate``): a saved state is the Real values plus a deep copy
of whatever :meth:`ProjectSlave.capture_internal` returns (the vehicle's state list, a controller law object);
serialised as JSON holding the base64 of its pickle.  Fixed parameters of other types (Boolean, String) are
not part of it: they cannot change after initialisation.

Real values live in one Python list indexed by value reference, so ``get_real``/``set_real`` are list
look-ups — the FMU is called at every 1 ms communication step.
"""
from __future__ import annotations

import base64
import copy
import json
import math
import pickle
from pathlib import Path
from typing import Iterable, Sequence
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from plant.signals import SIGNAL_UNITS

# SI base-unit exponents (kg, m, s, A, K, mol, cd, rad) of every unit used by the project's FMUs (FMI 2.0
# UnitDefinitions); the units themselves are declared with the names: plant.signals.SIGNAL_UNITS and the
# parameter file plant/vehicle.toml.
UNITS: dict[str, dict[str, int]] = {
    "m": {"m": 1}, "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2},
    "rad": {"rad": 1}, "rad/s": {"rad": 1, "s": -1}, "rad/s2": {"rad": 1, "s": -2},
    "N": {"kg": 1, "m": 1, "s": -2}, "N.s/m": {"kg": 1, "s": -1}, "N/m": {"kg": 1, "s": -2},
    "N/m3": {"kg": 1, "m": -2, "s": -2}, "N.m": {"kg": 1, "m": 2, "s": -2}, "N/s": {"kg": 1, "m": 1, "s": -3},
    "N/rad": {"kg": 1, "m": 1, "s": -2, "rad": -1}, "kg": {"kg": 1}, "kg.m2": {"kg": 1, "m": 2},
    "s": {"s": 1}, "Hz": {"s": -1}, "1": {}, "1/rad": {"rad": -1},
}


class ProjectSlave(Fmi2Slave):
    """Base of the project's FMUs: register Real variables by name list, check inputs, complete the XML.

    Subclasses call :meth:`add_reals` in ``__init__`` (inputs, outputs, parameters), implement
    :meth:`do_step`, and read/write ``self.values[self.index[name]]`` or the slices returned by
    :meth:`add_reals`.
    """

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.values: list[float] = []
        self.index: dict[str, int] = {}
        self._units: dict[str, str] = {}
        self._inputs: list[int] = []
        self._outputs: list[int] = []
        self._settable_reals: set[int] = set()

    def resource(self, relative: str) -> str:
        """Path of a file inside this FMU's ``resources/`` folder.

        Data files must be found from here, not from a module's ``__file__``: the Python modules of
        the first FMU instance stay cached in the host process after its unzip folder is gone.
        """
        return str(Path(self.resources) / relative)

    # ---- registration ------------------------------------------------------------------------
    def add_reals(self, names: Iterable[str], causality: Fmi2Causality, *, start: Sequence[float] | float = 0.0,
                  units: Sequence[str] | None = None, descriptions: Sequence[str] | None = None) -> range:
        """Register Real variables stored in :attr:`values`; return their index range.

        Real variables must be registered before any other type so that value reference == index.
        """
        names = list(names)
        starts = [float(start)] * len(names) if isinstance(start, (int, float)) else [float(s) for s in start]
        first = len(self.values)
        for k, name in enumerate(names):
            i = len(self.values)
            if i != len(self.vars):
                raise RuntimeError("register Real variables before any other type")
            self.values.append(starts[k])
            self.index[name] = i
            self._units[name] = units[k] if units else SIGNAL_UNITS[name]
            kw: dict = {"causality": causality, "getter": (lambda i=i: self.values[i])}
            if causality == Fmi2Causality.parameter:
                kw.update(variability=Fmi2Variability.fixed)
            elif causality == Fmi2Causality.input:
                kw.update(variability=Fmi2Variability.continuous)
            else:  # outputs
                kw.update(variability=Fmi2Variability.continuous, initial=Fmi2Initial.calculated)
            if causality != Fmi2Causality.output:
                kw["setter"] = lambda v, i=i: self.values.__setitem__(i, float(v))
                self._settable_reals.add(i)
            if descriptions:
                kw["description"] = descriptions[k]
            # outputs are initial="calculated": FMI 2.0 forbids a start value for them
            self.register_variable(Real(name, start=None if causality == Fmi2Causality.output else starts[k], **kw))
            if causality == Fmi2Causality.input:
                self._inputs.append(i)
            elif causality == Fmi2Causality.output:
                self._outputs.append(i)
        return range(first, len(self.values))

    # ---- fast access (value reference == index for Reals) ------------------------------------
    def get_real(self, vrs):
        v = self.values
        try:
            return [v[r] for r in vrs]
        except IndexError:
            return super().get_real(vrs)

    def set_real(self, vrs, values):
        settable = self._settable_reals
        v = self.values
        for r, x in zip(vrs, values):
            if r not in settable:
                raise TypeError(f"variable with valueReference={r} cannot be set as Real")
            v[r] = x

    # ---- checks ------------------------------------------------------------------------------
    def first_bad_input(self) -> str | None:
        """Name of the first NaN or infinite input, or None."""
        v = self.values
        for i in self._inputs:
            if not math.isfinite(v[i]):
                return self.vars[i].name
        return None

    def refuse_step(self, time: float, step_size: float) -> bool:
        """Log an error naming what is wrong with a step — a communication step that is not a positive finite
        number (FMI 2.0 4.2.2 requires > 0), or a NaN/inf input — and return True when it must be refused.

        The caller then returns False from ``do_step``, which pythonfmu 0.7 reports as fmi2Discard: the step
        is not taken, the outputs keep their last valid values (never garbage) and the log message, at
        error level, names the variable.  pythonfmu has no way to return fmi2Error from Python: an
        exception becomes fmi2Fatal, which would wrongly declare the instance unusable.
        """
        if not (step_size > 0.0 and math.isfinite(step_size)):
            self.log(f"communication step {step_size!r} s at t={time:.6g} s: must be a positive finite number",
                     Fmi2Status.error)
            return True
        bad = self.first_bad_input()
        if bad is None:
            return False
        self.log(f"input {bad} is {self.values[self.index[bad]]} at t={time:.6g} s", Fmi2Status.error)
        return True

    # ---- FMU state -----------------------------------------------------------------------------
    def capture_internal(self):
        """What a saved FMU state must hold beyond the Real values (deep-copied by the caller); None: nothing."""
        return None

    def restore_internal(self, internal) -> None:
        """Put back what :meth:`capture_internal` returned (a private copy: the caller copied it)."""

    def _get_fmu_state(self) -> dict:
        return {"values": list(self.values), "internal": copy.deepcopy(self.capture_internal())}

    def _set_fmu_state(self, state: dict) -> None:
        self.values[:] = state["values"]  # in place: the variable getters read self.values
        self.restore_internal(copy.deepcopy(state["internal"]))  # the saved state may be set again later

    @staticmethod
    def _fmu_state_to_bytes(state: dict) -> bytes:
        return json.dumps({"pickle": base64.b64encode(pickle.dumps(state, protocol=4)).decode("ascii")}).encode()

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict:
        return pickle.loads(base64.b64decode(json.loads(bytes(state).decode())["pickle"]))

    # ---- model description -------------------------------------------------------------------
    def to_xml(self, model_options=dict()) -> Element:  # noqa: B006 - pythonfmu signature
        root = super().to_xml(model_options)
        # units on Real variables
        for sv in root.find("ModelVariables"):
            name = sv.get("name")
            real = sv.find("Real")
            if real is not None and name in self._units and self._units[name] != "1":
                real.set("unit", self._units[name])
        # <UnitDefinitions> right after <CoSimulation> (FMI 2.0 element order)
        used = sorted({u for u in self._units.values() if u != "1"})
        if used:
            unit_defs = Element("UnitDefinitions")
            for u in used:
                unit = SubElement(unit_defs, "Unit", name=u)
                SubElement(unit, "BaseUnit", {k: str(e) for k, e in UNITS[u].items()})
            root.insert(list(root).index(root.find("CoSimulation")) + 1, unit_defs)
        # <ModelStructure>: every output in Outputs and InitialUnknowns (FMI 2.0 section 2.2.8)
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        order = list(self.vars.values())
        outputs = [k + 1 for k, v in enumerate(order) if v.causality == Fmi2Causality.output]
        if outputs:
            out_node = SubElement(structure, "Outputs")
            init_node = SubElement(structure, "InitialUnknowns")
            for k in outputs:
                SubElement(out_node, "Unknown", index=str(k))
                SubElement(init_node, "Unknown", index=str(k))
        return root
