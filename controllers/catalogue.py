"""The controller catalogue: every controller the package ships, in one table.

Everything that lists controllers reads this table: the FMU build (``fmus.build``), the native code generator
(``fmus.native``), the car wiring and the CLI (``cosim list``, ``run``, ``compare``), the report (order, colour,
label) and the benchmarks.  Adding a controller means one :class:`ControllerEntry` here plus its run-time law
(and, for a designed controller, its design module with ``DESIGN_VERSION``, ``design_inputs``, ``design``,
``linear_closed_loop`` and ``summary``; see :mod:`controllers.registry`).

Order matters: it is the order of ``cosim list``, of a comparison's runs and of the report's tables (the
thesis's controllers first, as in its chapter 6).
"""
from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Literal, Mapping

from .base import SAMPLE_TIME_S

__all__ = ["ControllerEntry", "FmuOption", "CONTROLLERS", "SAMPLE_TIME_S", "controller", "names", "designed",
           "baselines"]

Kind = Literal["passive", "designed", "baseline"]


@dataclass(frozen=True)
class FmuOption:
    """A law option exposed as a fixed Boolean FMU parameter (e.g. Skyhook's ``on_off``)."""

    name: str
    default: bool
    description: str


@dataclass(frozen=True)
class ControllerEntry:
    """One controller of the package.

    Attributes
    ----------
    name
        CLI name (``cosim run --controller NAME``).
    model_identifier
        FMU model identifier and file stem (``<model_identifier>.fmu``).
    kind
        ``passive`` (the passive car), ``designed`` (needs an offline synthesis; its artifact travels in the
        FMU) or ``baseline`` (a law built from the vehicle parameters alone).
    description
        One line for ``cosim list`` and the FMU's modelDescription.
    module
        Module of the run-time law; for a designed controller also its design module.
    runtime
        Name of the run-time class in :attr:`module`; it is called as ``cls(params, sample_time, **options)``
        (passive, baselines) or ``cls(artifact, params, sample_time)`` (designed).
    label
        Name in figures and tables (the thesis's name where it has one).
    colour
        Matplotlib colour of the controller in every figure.
    active_arb
        Whether the vehicle runs with active ARB actuators (True) or passive torsion bars (False).
    sampled
        The law has dynamics sampled at :data:`SAMPLE_TIME_S` (discrete states, filters), so it must be run
        at that communication step; False for a static law (passive).
    fmu_options
        Law options exposed as fixed Boolean FMU parameters.
    """

    name: str
    model_identifier: str
    kind: Kind
    description: str
    module: str
    runtime: str
    label: str
    colour: str
    active_arb: bool = True
    sampled: bool = True
    fmu_options: tuple[FmuOption, ...] = ()


_ENTRIES = (
    ControllerEntry("passive", "Passive", "passive",
                    "passive car: nominal damping c0 = (c_min + c_max)/2, passive anti-roll bars",
                    "controllers.passive", "PassiveController", "Passive", "black", active_arb=False,
                    sampled=False),
    ControllerEntry("hinf-ca", "HinfCa", "designed",
                    "H-infinity (Fig. 3.5, hinfsyn) + control allocation CA1 (5.4.2)",
                    "controllers.hinf", "HinfCaController", "H∞ with control allocation", "tab:blue"),
    ControllerEntry("lpv-hinf", "LpvHinf", "designed",
                    "LPV-H-infinity scheduled on the deflection velocities (5.4.3), polytopic LMI synthesis",
                    "controllers.lpv", "LpvHinfController", "LPV-H∞", "tab:red"),
    ControllerEntry("lqr-ca", "LqrCa", "designed",
                    "LQR with state-derivative cost (3.5) + control allocation CA1/CA2 (5.3)",
                    "controllers.lqr", "LqrCaController", "LQR with control allocation", "tab:green"),
    ControllerEntry("skyhook", "Skyhook", "baseline",
                    "Skyhook per corner (continuous; two-state with on_off) + roll-feedback active ARB",
                    "controllers.baselines", "SkyhookController", "Skyhook", "tab:orange",
                    fmu_options=(FmuOption("on_off", False,
                                           "False: continuous Skyhook; True: two-state (on-off) Skyhook"),)),
    ControllerEntry("groundhook", "Groundhook", "baseline",
                    "two-state Groundhook per corner + roll-feedback active ARB",
                    "controllers.baselines", "GroundhookController", "Groundhook", "tab:purple"),
    ControllerEntry("add", "Add", "baseline",
                    "Acceleration-Driven Damper per corner + roll-feedback active ARB",
                    "controllers.baselines", "AddController", "ADD", "tab:brown"),
    ControllerEntry("sh-add", "ShAdd", "baseline",
                    "mixed Skyhook-ADD (1-sensor) per corner + roll-feedback active ARB",
                    "controllers.baselines", "ShAddController", "SH-ADD", "tab:pink"),
)

#: every controller by CLI name, in catalogue order
CONTROLLERS: Mapping[str, ControllerEntry] = MappingProxyType({e.name: e for e in _ENTRIES})


def controller(name: str) -> ControllerEntry:
    """The catalogue entry of ``name``.

    Raises
    ------
    KeyError
        With a message listing the known names.
    """
    try:
        return CONTROLLERS[name]
    except KeyError:
        raise KeyError(f"unknown controller '{name}' (known: {', '.join(CONTROLLERS)})") from None


def names(kind: Kind | None = None) -> list[str]:
    """CLI names in catalogue order, optionally of one kind."""
    return [e.name for e in _ENTRIES if kind is None or e.kind == kind]


def designed() -> list[str]:
    """The controllers that need an offline synthesis (the thesis's MIMO designs)."""
    return names("designed")


def baselines() -> list[str]:
    """The semi-active baselines (Savaresi et al. 2010)."""
    return names("baseline")
