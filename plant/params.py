"""Vehicle parameters: one TOML data file (``plant/vehicle.toml``) with units and sources, loadable with overrides.

>>> p = load_params(overrides={"mass": 2400})
>>> p.mass
2400.0
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

try:  # Python 3.11+
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

DEFAULT_PARAMETER_FILE = Path(__file__).with_name("vehicle.toml")


class ParameterError(ValueError):
    """A parameter file or override is invalid; the message is one line naming the key."""


@dataclass(frozen=True)
class VehicleParams:
    """Parameters of the 7-DOF full car (thesis ch. 4) and its actuators, SI units.

    Field names equal the keys of ``vehicle.toml`` (section names dropped, except the damper,
    arb and handling fields which carry their section as prefix).
    """

    # body
    mass: float
    ixx: float
    iyy: float
    l_f: float
    l_r: float
    t_l: float
    t_r: float
    h_roll: float
    g: float
    # unsprung
    m_t_front: float
    m_t_rear: float
    # suspension
    k_s_front: float
    k_s_rear: float
    k_arb_front: float
    k_arb_rear: float
    bump_gap_compression: float
    bump_gap_rebound: float
    bump_k_linear: float
    bump_k_cubic: float
    # tire
    k_t: float
    c_t: float
    contact_length: float
    # damper
    damper_c_min: float
    damper_c_max: float
    damper_bandwidth_hz: float
    # active anti-roll bar
    arb_torque_max: float
    arb_lever: float
    arb_bandwidth_hz: float
    arb_force_rate_max: float
    # handling: two-track lateral/yaw model and Magic Formula tyre (plant.tire)
    handling_yaw_inertia: float
    handling_mu: float
    handling_tire_fz0: float
    handling_tire_mu_load_sensitivity: float
    handling_tire_cornering_stiffness_factor: float
    handling_tire_cornering_stiffness_load: float
    handling_tire_shape_factor: float
    handling_tire_curvature_factor: float
    handling_front_cornering_stiffness_scale: float
    handling_front_friction_scale: float
    handling_roll_centre_height_front: float
    handling_roll_centre_height_rear: float
    handling_steering_ratio: float

    # ---- derived quantities -----------------------------------------------------------------
    @property
    def wheelbase(self) -> float:
        """Wheelbase l_f + l_r [m]."""
        return self.l_f + self.l_r

    @property
    def c_nominal(self) -> float:
        """Nominal damping coefficient c^0 = (c_max + c_min)/2, thesis (5.5) [N s/m]."""
        return 0.5 * (self.damper_c_min + self.damper_c_max)

    @property
    def arb_force_max(self) -> float:
        """Active ARB force limit at the wheel = torque limit / lever [N]."""
        return self.arb_torque_max / self.arb_lever

    @property
    def damper_tau(self) -> float:
        """Time constant of the first-order damper command lag, 1/(2 pi f_b) [s]."""
        return 1.0 / (2.0 * math.pi * self.damper_bandwidth_hz)

    @property
    def arb_tau(self) -> float:
        """Time constant of the first-order ARB actuator, 1/(2 pi f_b) [s]."""
        return 1.0 / (2.0 * math.pi * self.arb_bandwidth_hz)

    @property
    def corner_x(self) -> tuple[float, float, float, float]:
        """Pitch lever a_p of each corner in (4.2): z_p = z + a_p*phi + b_p*theta (fl, fr, rl, rr)."""
        return (-self.l_f, -self.l_f, self.l_r, self.l_r)

    @property
    def corner_y(self) -> tuple[float, float, float, float]:
        """Roll lever b_p of each corner in (4.2) (left positive)."""
        return (self.t_l, -self.t_r, self.t_l, -self.t_r)

    @property
    def corner_side(self) -> tuple[float, float, float, float]:
        """Sign with which the axle's ARB force enters each corner, thesis (4.6): +1 left, -1 right."""
        return (1.0, -1.0, 1.0, -1.0)

    @property
    def total_mass(self) -> float:
        """Sprung plus the four unsprung masses [kg] (the mass the lateral forces accelerate)."""
        return self.mass + 2.0 * (self.m_t_front + self.m_t_rear)

    @property
    def m_t(self) -> tuple[float, float, float, float]:
        """Unsprung mass per corner [kg]."""
        return (self.m_t_front, self.m_t_front, self.m_t_rear, self.m_t_rear)

    @property
    def k_s(self) -> tuple[float, float, float, float]:
        """Suspension spring rate per corner [N/m]."""
        return (self.k_s_front, self.k_s_front, self.k_s_rear, self.k_s_rear)

    @property
    def k_arb(self) -> tuple[float, float]:
        """Passive anti-roll bar rates (front, rear) [N/m]."""
        return (self.k_arb_front, self.k_arb_rear)

    @property
    def static_spring_loads(self) -> tuple[float, float, float, float]:
        """Static load each suspension carries, W_p [N], from moment balance about the CG."""
        w = self.mass * self.g
        track = self.t_l + self.t_r
        front = w * self.l_r / self.wheelbase
        rear = w * self.l_f / self.wheelbase
        return (
            front * self.t_r / track,
            front * self.t_l / track,
            rear * self.t_r / track,
            rear * self.t_l / track,
        )

    @property
    def static_tire_loads(self) -> tuple[float, float, float, float]:
        """Static tyre normal load per corner, W_p + m_t,p g [N]."""
        return tuple(w + m * self.g for w, m in zip(self.static_spring_loads, self.m_t))  # type: ignore[return-value]

    def replace(self, **overrides: float) -> "VehicleParams":
        """Return a copy with some fields replaced (validated like file overrides)."""
        return _build({**dataclasses.asdict(self), **_check_overrides(overrides)}, "<replace>")


HANDLING_PREFIX = "handling_"


def ride_parameters(params: "VehicleParams") -> dict[str, float]:
    """The parameters the vertical (ride) model reads: all but the ``[handling]`` section.

    The controller designs depend on these only (thesis ch. 4 model), so design artifacts are keyed by them and a
    tyre or steering parameter change does not invalidate a synthesis.
    """
    return {k: v for k, v in dataclasses.asdict(params).items() if not k.startswith(HANDLING_PREFIX)}


def parameter_names() -> list[str]:
    """All parameter names, in file order."""
    return [f.name for f in dataclasses.fields(VehicleParams)]


def parameter_units(path: str | Path | None = None) -> dict[str, str]:
    """The unit of every parameter, by name, as the parameter file declares it (FMI notation, e.g. ``N.s/m``)."""
    path = Path(path) if path is not None else DEFAULT_PARAMETER_FILE
    data = tomllib.loads(path.read_text())
    return {name: entry["unit"] for name, entry in _entries(data, str(path))}


def _entries(data: Mapping, source: str):
    """``(name, entry)`` of every ``[section] key = {value, unit, source}``, by VehicleParams field name."""
    prefixed = {"damper", "arb", "handling"}
    for section, entries in data.items():
        if not isinstance(entries, Mapping):
            raise ParameterError(f"{source}: [{section}] must be a table of parameters")
        for key, entry in entries.items():
            name = f"{section}_{key}" if section in prefixed else key
            if not isinstance(entry, Mapping) or "value" not in entry:
                raise ParameterError(f"{source}: {section}.{key} must be {{ value = ..., unit = ..., source = ... }}")
            for field in ("unit", "source"):
                if not entry.get(field):
                    raise ParameterError(f"{source}: {section}.{key} has no '{field}'")
            yield name, entry


def _flatten(data: Mapping, source: str) -> dict[str, float]:
    """Map ``[section] key = {value, unit, source}`` onto VehicleParams field names."""
    return {name: entry["value"] for name, entry in _entries(data, source)}


def _check_overrides(overrides: Mapping[str, object]) -> dict[str, float]:
    names = set(parameter_names())
    checked: dict[str, float] = {}
    for key, value in overrides.items():
        if key not in names:
            raise ParameterError(f"unknown vehicle parameter '{key}' (known: {', '.join(sorted(names))})")
        try:
            checked[key] = float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise ParameterError(f"vehicle parameter '{key}' must be a number, got {value!r}") from None
    return checked


# parameters that may be zero, and the Magic Formula coefficients that may have either sign
_MAY_BE_ZERO = {"c_t", "h_roll", "bump_k_linear", "bump_k_cubic", "handling_roll_centre_height_front",
                "handling_roll_centre_height_rear"}
_SIGNED = {"handling_tire_mu_load_sensitivity", "handling_tire_curvature_factor"}


def _build(values: Mapping[str, object], source: str, overridden: frozenset[str] = frozenset()) -> VehicleParams:
    names = parameter_names()
    missing = [n for n in names if n not in values]
    if missing:
        raise ParameterError(f"{source}: missing parameter '{missing[0]}'")
    unknown = [k for k in values if k not in names]
    if unknown:
        raise ParameterError(f"{source}: unknown parameter '{unknown[0]}'")
    out: dict[str, float] = {}
    for n in names:
        v = values[n]
        where = "override" if n in overridden else source  # name the culprit: the file or the caller's override
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ParameterError(f"{where}: parameter '{n}' must be a finite number, got {v!r}")
        if n in _SIGNED:
            pass
        elif v < 0 or (v == 0 and n not in _MAY_BE_ZERO):
            raise ParameterError(f"{where}: parameter '{n}' must be positive, got {v!r}")
        out[n] = float(v)
    if out["handling_tire_curvature_factor"] > 1.0:  # Magic Formula: E <= 1 (Pacejka 2012, 4.3.2)
        raise ParameterError(f"{source}: parameter 'handling_tire_curvature_factor' must be at most 1")
    if out["handling_tire_mu_load_sensitivity"] <= -1.0:
        raise ParameterError(f"{source}: parameter 'handling_tire_mu_load_sensitivity' must be above -1")
    if out["damper_c_min"] >= out["damper_c_max"]:
        raise ParameterError(f"{source}: damper c_min must be below c_max")
    return VehicleParams(**out)


def params_from_values(values: Mapping[str, object], source: str = "<values>") -> VehicleParams:
    """Build and validate a parameter set from a complete ``{name: value}`` mapping (e.g. FMU parameters)."""
    return _build(values, source)


def load_params(path: str | Path | None = None, overrides: Mapping[str, object] | None = None) -> VehicleParams:
    """Load the vehicle parameter file and apply overrides.

    Parameters
    ----------
    path
        TOML parameter file; defaults to the shipped ``plant/vehicle.toml``.
    overrides
        ``{name: value}`` replacing file values, e.g. ``{"mass": 2400}``; names as in
        :func:`parameter_names`.

    Returns
    -------
    VehicleParams
        The validated parameter set.

    Raises
    ------
    ParameterError
        One line naming the offending key.
    """
    path = Path(path) if path is not None else DEFAULT_PARAMETER_FILE
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ParameterError(f"parameter file not found: {path}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path}: not valid TOML: {exc}") from None
    values = _flatten(data, str(path))
    checked = _check_overrides(overrides or {})
    values.update(checked)
    return _build(values, str(path), frozenset(checked))
