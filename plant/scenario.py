"""Scenario files: what the road and the driver do during one test run.

A scenario is a TOML file. It is parsed once, at the edge, into frozen dataclasses; anything malformed raises
:class:`ScenarioError`, whose message is one line naming the file, the dotted key and the problem, e.g.::

    ramp.toml: road.left[0].height_m: missing
    ramp.toml: speed_kmh: must be a positive number, got -3
    ramp.toml: road.left[0].heigth_m: unknown key (expected one of: height_m, length_m, start_m, type)
    ramp.toml: road.left[0].type: unknown feature type 'bmp' (expected one of: 'bump', 'ramp', 'step')

Schema
------
Keys marked *required* must be present; the others take the default shown. Unknown keys are rejected.
Lengths in m, times in s, speed in km/h (the thesis' unit, Tables 6.1, 6.5, 6.9), angles in degrees.

.. code-block:: toml

    name = "ramp"                 # required, non-empty string
    description = "..."           # optional string, default ""
    speed_kmh = 30.0              # required, > 0: the constant forward speed
    duration_s = 5.0              # required, > 0: the simulated time

    # Road features, one array of tables per track (left: fl/rl wheels, right: fr/rr wheels). Any number, in any
    # order; they may overlap and then their heights add. ``[road]`` and either track may be omitted (flat road).
    [[road.left]]
    type = "ramp"                 # linear rise from 0 to height_m over length_m, then a STEP back down to 0
    start_m = 5.33                #   (thesis Table 6.5, "a ramp followed by a step to ground level")
    length_m = 3.0                #   start_m >= 0, length_m > 0, height_m finite (may be negative)
    height_m = 0.05

    [[road.right]]
    type = "bump"                 # one full (1 - cos) wave: z = height_m/2 * (1 - cos(2 pi (x - start_m)/length_m))
    start_m = 25.0                #   for start_m <= x <= start_m + length_m: height_m is the PEAK, length_m the
    length_m = 20.0               #   wavelength (thesis Table 6.9 "amplitude A", "wave length W")
    height_m = 0.15

    [[road.right]]
    type = "step"                 # z = height_m for x >= start_m (stays up); no length_m
    start_m = 50.0
    height_m = 0.02

    # A random road on both tracks (optional, at most one; it adds to the features above). ISO 8608 displacement
    # PSD G_d(n) = G_d(n0) (n / n0)^-2, n0 = 0.1 cycles/m; see "Random roads" below and plant.road.
    [road.random]
    type = "iso8608"              # required: the only random road type
    class = "C"                   # required, "A" .. "E": G_d(n0) = 16, 64, 256, 1024, 4096 x 1e-6 m^3
    seed = 60                     # required, integer >= 0: the same file gives the same road, bit for bit
    start_m = 1.0                 # default 0, >= 0: where the random road begins (flat before)
    length_m = 180.0              # required, > 0: how far it extends (flat after)
    fade_m = 5.0                  # default 5, >= 0, <= length_m / 2: raised-cosine fade in and out
    min_cycles_per_m = 0.01       # default 0.01, > 0: spatial frequency band [cycles/m] (ISO 8608 5.3 note 2)
    max_cycles_per_m = 10.0       # default 10, > min, <= 100 (ISO 8608 note 3: 10 cycles/m for on-road)
    coherence_cutoff_cycles_per_m = 0.5  # default 0.5, >= 0: left/right coherence model; 0 = independent tracks

    [lateral]                     # optional, default type = "none" (straight ahead, a_y = 0, steer = 0)
    type = "turn"                 # constant-radius arc (thesis Table 6.1)
    radius_m = 100.0              #   required, > 0
    angle_deg = 180.0             #   default 180, > 0: total heading change
    start_s = 1.0                 #   required, >= 0: a_y starts to rise
    transition_s = 2.0            #   required, >= 0: a_y ramped linearly 0 -> v^2/R (clothoid entry) and back
    direction = "left"            #   default "left" ("left" | "right"); left is a_y > 0 (ISO 8855)
    drive = "a_y"                 #   default "a_y": prescribed a_y on the 7-DOF car (thesis); "steering": the
                                  #   two-track car steered by a driver tracking the yaw rate v/R of the arc

    # or
    [lateral]
    type = "sine-dwell"           # FMVSS 126 S7.9 steering profile (thesis section 6.5)
    start_s = 1.0                 #   required, >= 0: begin of steer
    frequency_hz = 0.7            #   default 0.7, > 0
    dwell_s = 0.5                 #   default 0.5, >= 0: hold at the second peak
    amplitude_factor = 6.5        #   default 6.5, > 0: amplitude = factor x (road-wheel angle giving 0.3 g)
    direction = "left"            #   default "left": the first lobe steers to the left
    drive = "steering"            #   default "steering": open-loop road-wheel angle on the two-track car, A from
                                  #   a simulated slowly increasing steer test (S7.6); "a_y": the 7-DOF car with
                                  #   the a_y of the single-track stand-in (plant.manoeuvre)

    [longitudinal]                # optional, default type = "none" (a_x = 0)
    type = "constant"             # a_x = a_x_m_s2 for t >= start_s; an inertial load only: the road is still
    a_x_m_s2 = -2.0               #   travelled at the constant speed_kmh
    start_s = 0.0                 #   default 0, >= 0

Cross-checks: a turn whose two transitions alone exceed ``angle_deg`` (``transition_s * v / R`` rad) is rejected;
so is a random road whose fades overlap (``2 fade_m > length_m``).

Random roads (ISO 8608)
-----------------------
ISO 8608 (*Mechanical vibration - Road surface profiles - Reporting of measured data*, 1995 and 2016 editions)
classifies a road by its fitted displacement PSD ``G_d(n) = G_d(n0) (n / n0)^(-w)`` with ``n0 = 0.1 cycles/m``
and ``w = 2``; the road-class table (ISO 8608:1995 Table 1, kept in ISO 8608:2016 Annex C) gives for each class
the lower limit, geometric mean and upper limit of ``G_d(n0)``. The geometric means are used here
(:data:`ISO8608_GD_N0`, 1e-6 m^3): A 16 (limits -, 32), B 64 (32, 128), C 256 (128, 512), D 1024 (512, 2048),
E 4096 (2048, 8192); each class is 4x the PSD, 2x the RMS of the one before. The classes F - H (off-road) are not
offered. Both tracks get statistically identical profiles of the class; how they are generated, faded in and
correlated left to right is documented in :mod:`plant.road`.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any, ClassVar, Union

__all__ = [
    "ScenarioError",
    "RoadFeature",
    "RandomRoad",
    "Road",
    "NoLateral",
    "Turn",
    "SineDwell",
    "NoLongitudinal",
    "ConstantLongitudinal",
    "Lateral",
    "Longitudinal",
    "Scenario",
    "FEATURE_TYPES",
    "RANDOM_ROAD_TYPES",
    "ISO8608_CLASSES",
    "ISO8608_GD_N0",
    "LATERAL_TYPES",
    "LONGITUDINAL_TYPES",
    "DIRECTIONS",
    "parse_scenario",
    "load_scenario",
]


class ScenarioError(ValueError):
    """A scenario file is malformed.

    ``str(error)`` is one line: ``"<source>: <dotted.key>: <problem>"`` (or ``"<source>: <problem>"`` when the
    problem is not tied to a key).

    Parameters
    ----------
    source : str
        The file (or ``"<string>"``, or the name that was looked up).
    key : str
        Dotted path of the offending key, e.g. ``"road.left[0].height_m"``; ``""`` if none.
    problem : str
        What is wrong, e.g. ``"missing"``.
    """

    def __init__(self, source: str, key: str, problem: str) -> None:
        self.source = source
        self.key = key
        self.problem = problem
        text = f"{source}: {key}: {problem}" if key else f"{source}: {problem}"
        super().__init__(" ".join(text.splitlines()))


# --- the data -----------------------------------------------------------------------------------------------

FEATURE_TYPES: tuple[str, ...] = ("bump", "ramp", "step")
RANDOM_ROAD_TYPES: tuple[str, ...] = ("iso8608",)
#: ISO 8608 road classes A - E: geometric mean of the degree of roughness G_d(n0) at n0 = 0.1 cycles/m [m^3]
ISO8608_GD_N0: dict[str, float] = {"A": 16e-6, "B": 64e-6, "C": 256e-6, "D": 1024e-6, "E": 4096e-6}
ISO8608_CLASSES: tuple[str, ...] = tuple(ISO8608_GD_N0)
LATERAL_TYPES: tuple[str, ...] = ("none", "sine-dwell", "turn")
#: how a lateral manoeuvre reaches the car: prescribed a_y (thesis 7-DOF) or steering (two-track model)
DRIVES: tuple[str, ...] = ("a_y", "steering")
LONGITUDINAL_TYPES: tuple[str, ...] = ("constant", "none")
DIRECTIONS: tuple[str, ...] = ("left", "right")


@dataclass(frozen=True)
class RoadFeature:
    """One feature of one track's road profile (unfiltered; :mod:`plant.road` applies the tyre envelope).

    Attributes
    ----------
    type : {"ramp", "bump", "step"}
        ``ramp``: linear rise over ``length_m`` then a step down to 0 (Table 6.5); ``bump``: one (1 - cos) wave of
        peak ``height_m`` and wavelength ``length_m`` (Table 6.9); ``step``: stays at ``height_m``.
    start_m : float
        Distance from the front axle's position at t = 0 to where the feature begins [m].
    height_m : float
        Peak (ramp, bump) or step height [m]; negative for a dip.
    length_m : float
        Ramp length or bump wavelength [m]; 0 for a step.
    """

    type: str
    start_m: float
    height_m: float
    length_m: float = 0.0

    @property
    def end_m(self) -> float:
        """Where the feature ends [m] (``start_m`` for a step)."""
        return self.start_m + self.length_m

    @property
    def height_after_m(self) -> float:
        """The road height the feature leaves behind it [m]: ``height_m`` for a step, 0 otherwise."""
        return self.height_m if self.type == "step" else 0.0


@dataclass(frozen=True)
class RandomRoad:
    """An ISO 8608 random road on both tracks (generated by :func:`plant.road.iso8608_tracks`).

    Attributes
    ----------
    road_class : {"A", "B", "C", "D", "E"}
        ISO 8608 class (the TOML key ``class``); :attr:`gd_n0` is its geometric-mean ``G_d(n0)``.
    seed : int
        Seed of ``numpy.random.default_rng``: the same seed gives the same road, bit for bit.
    length_m : float
        Extent of the random road from ``start_m`` [m]; the road is flat before and after.
    start_m : float
        Where it begins [m] (the front axle is at x = 0 at t = 0).
    fade_m : float
        Length of the raised-cosine fade in (from ``start_m``) and out (to ``start_m + length_m``) [m].
    min_cycles_per_m, max_cycles_per_m : float
        Spatial frequency band of the generated harmonics [cycles/m].
    coherence_cutoff_cycles_per_m : float
        Left/right coherence model (:mod:`plant.road`): tracks coherent at long wavelengths, independent above
        this spatial frequency; 0 makes them independent at every wavelength.
    """

    road_class: str
    seed: int
    length_m: float
    start_m: float = 0.0
    fade_m: float = 5.0
    min_cycles_per_m: float = 0.01
    max_cycles_per_m: float = 10.0
    coherence_cutoff_cycles_per_m: float = 0.5
    type: str = "iso8608"

    #: ISO 8608 reference spatial frequency n0 [cycles/m] and PSD slope w
    N0: ClassVar[float] = 0.1
    WAVINESS: ClassVar[float] = 2.0

    @property
    def end_m(self) -> float:
        """Where the random road ends [m]."""
        return self.start_m + self.length_m

    @property
    def gd_n0(self) -> float:
        """``G_d(n0)`` of the class [m^3]."""
        return ISO8608_GD_N0[self.road_class]

    def psd(self, n: Any) -> Any:
        """The class's displacement PSD ``G_d(n) = G_d(n0) (n / n0)^-2`` [m^3] at spatial frequencies ``n``."""
        return self.gd_n0 * (n / self.N0) ** (-self.WAVINESS)


@dataclass(frozen=True)
class Road:
    """The road features of the left track (fl, rl wheels) and the right track (fr, rr wheels), and optionally a
    random road on both (it adds to the features)."""

    left: tuple[RoadFeature, ...] = ()
    right: tuple[RoadFeature, ...] = ()
    random: RandomRoad | None = None


@dataclass(frozen=True)
class NoLateral:
    """Straight ahead: a_y = 0, steer = 0."""

    type: ClassVar[str] = "none"


@dataclass(frozen=True)
class Turn:
    """A constant-radius turn with linear a_y transitions (thesis Table 6.1: 90 km/h, R = 100 m, 180 degrees).

    Attributes
    ----------
    radius_m : float
        Arc radius [m]; the plateau is a_y = v^2 / R.
    angle_deg : float
        Total heading change [deg], transitions included.
    start_s : float
        Time a_y begins to rise [s].
    transition_s : float
        Duration of each linear a_y ramp, in and out (clothoid entry/exit) [s].
    direction : {"left", "right"}
        Left turn is a_y > 0 (ISO 8855).
    drive : {"a_y", "steering"}
        Prescribed a_y on the 7-DOF car, or the two-track car steered by a yaw-rate-tracking driver.
    """

    radius_m: float
    start_s: float
    transition_s: float
    angle_deg: float = 180.0
    direction: str = "left"
    drive: str = "a_y"
    type: ClassVar[str] = "turn"


@dataclass(frozen=True)
class SineDwell:
    """The FMVSS 126 S7.9 sine-with-dwell steering manoeuvre (thesis section 6.5, Figure 6.23).

    Attributes
    ----------
    start_s : float
        Begin of steer [s].
    frequency_hz : float
        Sine frequency (S7.9.1: 0.7 Hz).
    dwell_s : float
        Hold at the second peak (S7.9.1: 500 ms).
    amplitude_factor : float
        Amplitude as a multiple of the steering angle for 0.3 g steady state (S7.9.3: up to 6.5 A).
    direction : {"left", "right"}
        Direction of the first lobe (FMVSS 126 runs both: counter-clockwise = left first).
    drive : {"steering", "a_y"}
        Steering on the two-track car (A from a simulated slowly increasing steer test), or the 7-DOF car with
        the a_y of the single-track stand-in.
    """

    start_s: float
    frequency_hz: float = 0.7
    dwell_s: float = 0.5
    amplitude_factor: float = 6.5
    direction: str = "left"
    drive: str = "steering"
    type: ClassVar[str] = "sine-dwell"


@dataclass(frozen=True)
class NoLongitudinal:
    """a_x = 0."""

    type: ClassVar[str] = "none"


@dataclass(frozen=True)
class ConstantLongitudinal:
    """a_x = ``a_x_m_s2`` from ``start_s`` on (an inertial load; the road is still travelled at constant speed)."""

    a_x_m_s2: float
    start_s: float = 0.0
    type: ClassVar[str] = "constant"


Lateral = Union[NoLateral, Turn, SineDwell]
Longitudinal = Union[NoLongitudinal, ConstantLongitudinal]


@dataclass(frozen=True)
class Scenario:
    """One test run: constant speed, road features per track, a lateral and a longitudinal manoeuvre.

    Attributes
    ----------
    name, description : str
    speed_kmh : float
        Constant forward speed [km/h].
    duration_s : float
        Simulated time [s].
    road : Road
    lateral : NoLateral | Turn | SineDwell
    longitudinal : NoLongitudinal | ConstantLongitudinal
    source : str
        Where it was read from (not part of equality).
    """

    name: str
    speed_kmh: float
    duration_s: float
    description: str = ""
    road: Road = field(default_factory=Road)
    lateral: Lateral = field(default_factory=NoLateral)
    longitudinal: Longitudinal = field(default_factory=NoLongitudinal)
    source: str = field(default="<string>", compare=False)

    @property
    def two_track(self) -> bool:
        """Whether the car runs the steering-driven two-track model (a lateral manoeuvre with drive "steering")."""
        return getattr(self.lateral, "drive", "a_y") == "steering"

    @property
    def speed_m_s(self) -> float:
        """Forward speed [m/s]."""
        return self.speed_kmh / 3.6


def parse_scenario(text: str, source: str = "<string>") -> Scenario:
    """Parse a scenario from TOML text.

    Parameters
    ----------
    text : str
        The TOML document (schema in the module docstring).
    source : str
        Named in error messages and kept as ``Scenario.source``.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Invalid TOML, a missing, mistyped, out-of-range or unknown key, or an unknown type.
    """
    from .scenario_reader import (
        read_scenario,  # the TOML reader, kept apart from the schema
    )

    return read_scenario(text, source)


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read and parse a scenario file.

    Parameters
    ----------
    path : str or path-like
        A ``.toml`` file; named in error messages as given.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        The file cannot be read, or is malformed (see :func:`parse_scenario`).
    """
    source = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as exc:
        raise ScenarioError(source, "", f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(source, "", f"not UTF-8 text: {exc.reason}") from None
    return parse_scenario(text, source)
