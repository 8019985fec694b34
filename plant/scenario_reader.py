"""The TOML reader of scenario files: checks every key of the schema in :mod:`plant.scenario` and builds a
:class:`~plant.scenario.Scenario`, or raises one :class:`~plant.scenario.ScenarioError` naming the key."""
from __future__ import annotations

import math
from typing import Any

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10 (pyproject depends on tomli there)
    import tomli as tomllib  # type: ignore[no-redef]

from .scenario import (
    DIRECTIONS,
    DRIVES,
    FEATURE_TYPES,
    ISO8608_CLASSES,
    LATERAL_TYPES,
    LONGITUDINAL_TYPES,
    RANDOM_ROAD_TYPES,
    ConstantLongitudinal,
    Lateral,
    Longitudinal,
    NoLateral,
    NoLongitudinal,
    RandomRoad,
    Road,
    RoadFeature,
    Scenario,
    ScenarioError,
    SineDwell,
    Turn,
)

__all__ = ["read_scenario"]

# --- the reader ---------------------------------------------------------------------------------------------

_MISSING: Any = object()


def _describe(value: Any) -> str:
    """A short, one-line, TOML-flavoured description of a value for an error message."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        text = value if len(value) <= 40 else value[:37] + "..."
        return f"the string {text!r}"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "an array"
    return f"a {type(value).__name__}"


def _choices(options: tuple[str, ...] | list[str]) -> str:
    return ", ".join(repr(o) for o in options)


class _Table:
    """A TOML table being read: knows its dotted path and the file, and raises :class:`ScenarioError`."""

    def __init__(self, data: dict[str, Any], path: str, source: str) -> None:
        self.data = data
        self.path = path
        self.source = source

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def fail(self, name: str, problem: str) -> ScenarioError:
        return ScenarioError(self.source, self.key(name) if name else self.path, problem)

    def only(self, allowed: tuple[str, ...] | list[str]) -> None:
        """Reject keys not in ``allowed`` (checked before reading, so a misspelt key is named as such)."""
        for name in self.data:
            if name not in allowed:
                raise self.fail(name, f"unknown key (expected one of: {', '.join(sorted(allowed))})")

    def number(self, name: str, default: Any = _MISSING, *, minimum: float | None = None,
               strict: bool = False, maximum: float | None = None, why: str = "") -> float:
        """A finite number (int or float, not bool); ``minimum`` with ``strict`` means ``> minimum``; ``maximum``
        (inclusive) bounds the physically meaningful range, ``why`` says where the bound comes from."""
        if name not in self.data:
            if default is _MISSING:
                raise self.fail(name, "missing")
            return default
        value = self.data[name]
        if minimum is None:
            kind = "a finite number"
        elif minimum == 0:
            kind = "a positive number" if strict else "a non-negative number"
        else:
            kind = f"a number {'>' if strict else '>='} {minimum:g}"
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.fail(name, f"must be {kind}, got {_describe(value)}")
        if minimum is not None and (value <= minimum if strict else value < minimum):
            raise self.fail(name, f"must be {kind}, got {_describe(value)}")
        if maximum is not None and abs(value) > maximum:
            bound = f"at most {maximum:g}" if minimum is not None and minimum >= 0 else f"within ±{maximum:g}"
            raise self.fail(name, f"must be {bound}{' (' + why + ')' if why else ''}, got {_describe(value)}")
        return float(value)

    def integer(self, name: str, default: Any = _MISSING, *, minimum: int | None = None) -> int:
        """An integer (not bool, not float), ``>= minimum`` if given."""
        if name not in self.data:
            if default is _MISSING:
                raise self.fail(name, "missing")
            return default
        value = self.data[name]
        kind = "an integer" if minimum is None else f"an integer >= {minimum}"
        if isinstance(value, bool) or not isinstance(value, int) or (minimum is not None and value < minimum):
            raise self.fail(name, f"must be {kind}, got {_describe(value)}")
        return int(value)

    def string(self, name: str, default: Any = _MISSING, *, choices: tuple[str, ...] | None = None,
               what: str = "value") -> str:
        if name not in self.data:
            if default is _MISSING:
                raise self.fail(name, "missing")
            return default
        value = self.data[name]
        if not isinstance(value, str):
            raise self.fail(name, f"must be a string, got {_describe(value)}")
        if choices is not None and value not in choices:
            raise self.fail(name, f"unknown {what} {value!r} (expected one of {_choices(choices)})")
        return value

    def table(self, name: str) -> _Table | None:
        if name not in self.data:
            return None
        value = self.data[name]
        if not isinstance(value, dict):
            raise self.fail(name, f"must be a table ([{self.key(name)}]), got {_describe(value)}")
        return _Table(value, self.key(name), self.source)

    def tables(self, name: str) -> list[_Table]:
        if name not in self.data:
            return []
        value = self.data[name]
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.fail(name, f"must be an array of tables ([[{self.key(name)}]]), got {_describe(value)}")
        return [_Table(v, f"{self.key(name)}[{i}]", self.source) for i, v in enumerate(value)]


# Physical and practical ranges (a scenario outside them is refused, naming the key and the range).
MAX_ROAD_M = 10_000.0       # m: the road is tabulated every millimetre, so its length costs memory
_ROAD_WHY = "roads are tabulated every mm up to 10 km"
MAX_HEIGHT_M = 0.5          # m: a bump, step or pothole a car drives over
MAX_SPEED_KMH = 300.0       # km/h
MAX_DURATION_S = 86_400.0   # s: one day
MAX_A_Y_M_S2 = 15.0         # m/s^2: about 1.5 g, beyond any tyre's grip
MAX_A_X_M_S2 = 15.0         # m/s^2

# Keys of each road feature type, besides "type" (Tables 6.5 and 6.9).
_FEATURE_KEYS: dict[str, tuple[str, ...]] = {
    "ramp": ("start_m", "length_m", "height_m"),
    "bump": ("start_m", "length_m", "height_m"),
    "step": ("start_m", "height_m"),
}


def _feature(t: _Table) -> RoadFeature:
    if "type" not in t.data:  # name a misspelt "type" as an unknown key rather than "type: missing"
        t.only(("type",) + tuple({k for keys in _FEATURE_KEYS.values() for k in keys}))
    kind = t.string("type", choices=FEATURE_TYPES, what="feature type")
    t.only(("type",) + _FEATURE_KEYS[kind])
    start = t.number("start_m", minimum=0.0, maximum=MAX_ROAD_M, why=_ROAD_WHY)
    height = t.number("height_m", maximum=MAX_HEIGHT_M, why="a road feature under a car")
    length = (t.number("length_m", minimum=0.0, strict=True, maximum=MAX_ROAD_M, why=_ROAD_WHY)
              if kind != "step" else 0.0)
    if start + length > MAX_ROAD_M:
        raise t.fail("length_m", f"the feature ends at {start + length:g} m, beyond {MAX_ROAD_M:g} m ({_ROAD_WHY})")
    return RoadFeature(type=kind, start_m=start, height_m=height, length_m=length)


_RANDOM_KEYS: tuple[str, ...] = ("type", "class", "seed", "start_m", "length_m", "fade_m", "min_cycles_per_m",
                                 "max_cycles_per_m", "coherence_cutoff_cycles_per_m")


def _random_road(t: _Table | None) -> RandomRoad | None:
    if t is None:
        return None
    t.only(_RANDOM_KEYS)
    t.string("type", choices=RANDOM_ROAD_TYPES, what="random road type")
    road_class = t.string("class", choices=ISO8608_CLASSES, what="ISO 8608 road class")
    seed = t.integer("seed", minimum=0)
    start = t.number("start_m", 0.0, minimum=0.0, maximum=MAX_ROAD_M, why=_ROAD_WHY)
    length = t.number("length_m", minimum=0.0, strict=True, maximum=MAX_ROAD_M, why=_ROAD_WHY)
    if start + length > MAX_ROAD_M:
        raise t.fail("length_m", f"the random road ends at {start + length:g} m, beyond {MAX_ROAD_M:g} m "
                                 f"({_ROAD_WHY})")
    fade = t.number("fade_m", 5.0, minimum=0.0)
    if 2.0 * fade > length:
        raise t.fail("fade_m", f"the fades in and out ({fade:g} m each) do not fit in length_m = {length:g}")
    n_min = t.number("min_cycles_per_m", 0.01, minimum=0.0, strict=True)
    n_max = t.number("max_cycles_per_m", 10.0, minimum=0.0, strict=True)
    if n_max <= n_min:
        raise t.fail("max_cycles_per_m", f"must be more than min_cycles_per_m = {n_min:g}, got {_describe(n_max)}")
    if n_max > 100.0:
        raise t.fail("max_cycles_per_m", f"must be at most 100 (the 1 mm road grid), got {_describe(n_max)}")
    coherence = t.number("coherence_cutoff_cycles_per_m", 0.5, minimum=0.0)
    return RandomRoad(road_class=road_class, seed=seed, length_m=length, start_m=start, fade_m=fade,
                      min_cycles_per_m=n_min, max_cycles_per_m=n_max, coherence_cutoff_cycles_per_m=coherence)


def _road(t: _Table | None) -> Road:
    if t is None:
        return Road()
    t.only(("left", "random", "right"))
    return Road(left=tuple(_feature(f) for f in t.tables("left")),
                right=tuple(_feature(f) for f in t.tables("right")),
                random=_random_road(t.table("random")))


def _lateral(t: _Table | None, speed_m_s: float) -> Lateral:
    if t is None:
        return NoLateral()
    if "type" not in t.data:
        t.only(("type", "radius_m", "angle_deg", "start_s", "transition_s", "direction", "frequency_hz",
                "dwell_s", "amplitude_factor", "drive"))
    kind = t.string("type", choices=LATERAL_TYPES, what="lateral type")
    if kind == "none":
        t.only(("type",))
        return NoLateral()
    if kind == "turn":
        t.only(("type", "radius_m", "angle_deg", "start_s", "transition_s", "direction", "drive"))
        turn = Turn(
            radius_m=t.number("radius_m", minimum=0.0, strict=True),
            angle_deg=t.number("angle_deg", 180.0, minimum=0.0, strict=True),
            start_s=t.number("start_s", minimum=0.0),
            transition_s=t.number("transition_s", minimum=0.0),
            direction=t.string("direction", "left", choices=DIRECTIONS, what="direction"),
            drive=t.string("drive", "a_y", choices=DRIVES, what="drive"),
        )
        a_y = speed_m_s ** 2 / turn.radius_m
        if a_y > MAX_A_Y_M_S2:
            raise t.fail("radius_m", f"a turn of {turn.radius_m:g} m at {3.6 * speed_m_s:g} km/h needs a_y = "
                                     f"{a_y:.3g} m/s^2, more than {MAX_A_Y_M_S2:g} (about 1.5 g, beyond any tyre)")
        # Each linear a_y ramp turns the heading by (v/R) * transition_s / 2; both together must fit the angle.
        transitions_deg = math.degrees(speed_m_s / turn.radius_m * turn.transition_s)
        if transitions_deg > turn.angle_deg:
            raise t.fail("transition_s", f"the two transitions alone turn {transitions_deg:.1f} deg, more than "
                                         f"angle_deg = {turn.angle_deg:g}; shorten them")
        return turn
    t.only(("type", "start_s", "frequency_hz", "dwell_s", "amplitude_factor", "direction", "drive"))
    return SineDwell(
        start_s=t.number("start_s", minimum=0.0),
        frequency_hz=t.number("frequency_hz", 0.7, minimum=0.0, strict=True),
        dwell_s=t.number("dwell_s", 0.5, minimum=0.0),
        amplitude_factor=t.number("amplitude_factor", 6.5, minimum=0.0, strict=True),
        direction=t.string("direction", "left", choices=DIRECTIONS, what="direction"),
        drive=t.string("drive", "steering", choices=DRIVES, what="drive"),
    )


def _longitudinal(t: _Table | None) -> Longitudinal:
    if t is None:
        return NoLongitudinal()
    if "type" not in t.data:
        t.only(("type", "a_x_m_s2", "start_s"))
    kind = t.string("type", choices=LONGITUDINAL_TYPES, what="longitudinal type")
    if kind == "none":
        t.only(("type",))
        return NoLongitudinal()
    t.only(("type", "a_x_m_s2", "start_s"))
    return ConstantLongitudinal(a_x_m_s2=t.number("a_x_m_s2", maximum=MAX_A_X_M_S2, why="about 1.5 g"),
                                start_s=t.number("start_s", 0.0, minimum=0.0))


def read_scenario(text: str, source: str) -> Scenario:
    """Parse a scenario from TOML text (see :func:`plant.scenario.parse_scenario`)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(source, "", f"invalid TOML: {exc}") from None
    top = _Table(data, "", source)
    top.only(("name", "description", "speed_kmh", "duration_s", "road", "lateral", "longitudinal"))
    name = top.string("name")
    if not name.strip():
        raise top.fail("name", "must be a non-empty string")
    speed_kmh = top.number("speed_kmh", minimum=0.0, strict=True, maximum=MAX_SPEED_KMH, why="a road car")
    return Scenario(
        name=name,
        description=top.string("description", ""),
        speed_kmh=speed_kmh,
        duration_s=top.number("duration_s", minimum=0.0, strict=True, maximum=MAX_DURATION_S, why="one day"),
        road=_road(top.table("road")),
        lateral=_lateral(top.table("lateral"), speed_kmh / 3.6),
        longitudinal=_longitudinal(top.table("longitudinal")),
        source=source,
    )
