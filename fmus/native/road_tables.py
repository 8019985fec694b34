"""Scenario data files of the native Road FMU: what needs numpy, computed from a scenario at build time.

The native Road (``plant_c/road_model.c``) reads one file per scenario from its ``resources/roads/``:
``<name>.road`` holds

* the scenario's numbers (speed, duration, the lateral and longitudinal manoeuvre), and
* the tyre-enveloped height and slope grids of each track exactly as :class:`plant.road.RoadProfile` tabulates
  them (``x0_m``, ``1/dx``, the last grid index, the height beyond the road, ``_z`` and ``_s``): the C samples
  them with the arithmetic of ``RoadProfile.at``, so its road is the Python road bit for bit, ISO 8608 random
  roads included (their FFT and random phases run here, in numpy).

Everything that depends on the vehicle parameters except the contact length is computed by the C at
initialisation (rear delay, feedforward steering, the sine-with-dwell amplitude from a simulated slowly
increasing steer test, the single-track stand-in's a_y); the grids depend on the contact length, so the file
records the one they were computed for and the C refuses another.

Format (little-endian IEEE 754 doubles after an 8-byte magic ``SACROAD1``)::

    header[20]   version (1.0), speed_m_s, duration_s, lateral (0 none, 1 turn, 2 sine-dwell), steering (0/1),
                 direction sign (+1 left, -1 right), radius_m, angle_deg, start_s, transition_s, frequency_hz,
                 dwell_s, amplitude_factor, longitudinal (0 none, 1 constant), a_x_m_s2, a_x start_s,
                 contact_length, number of tracks stored (1: the right track is the left one; 2), 0, 0
    per track    x0, inv_dx, last, height_after, count, then count heights, then count slopes
"""
from __future__ import annotations

import math
import re
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from plant.params import VehicleParams
from plant.road import RoadGenerator, RoadProfile
from plant.scenario import ConstantLongitudinal, Scenario, SineDwell, Turn

MAGIC = b"SACROAD1"
VERSION = 1.0
N_HEADER = 20
LATERAL_CODES = {"none": 0, "turn": 1, "sine-dwell": 2}

__all__ = ["scenario_data", "read_scenario_data", "ScenarioData", "safe_name", "MAGIC", "VERSION"]


def safe_name(name: str) -> str:
    """A scenario name usable as a file name in ``resources/roads/`` (characters other than letters, digits,
    ``.``, ``_`` and ``-`` become ``_``)."""
    cleaned = re.sub(r"[^A-Za-z0-9._-]", "_", name).strip(".")
    if not cleaned:
        raise ValueError(f"scenario name {name!r} gives no usable file name")
    return cleaned


def _header(scenario: Scenario, contact_length: float, n_tracks: int) -> list[float]:
    lat, lon = scenario.lateral, scenario.longitudinal
    h = [0.0] * N_HEADER
    h[0] = VERSION
    h[1] = scenario.speed_m_s
    h[2] = scenario.duration_s
    h[3] = float(LATERAL_CODES[lat.type])
    h[4] = 1.0 if scenario.two_track else 0.0
    h[5] = 1.0 if getattr(lat, "direction", "left") == "left" else -1.0
    if isinstance(lat, Turn):
        h[6], h[7], h[8], h[9] = lat.radius_m, lat.angle_deg, lat.start_s, lat.transition_s
    elif isinstance(lat, SineDwell):
        h[8], h[10], h[11], h[12] = lat.start_s, lat.frequency_hz, lat.dwell_s, lat.amplitude_factor
    if isinstance(lon, ConstantLongitudinal):
        h[13], h[14], h[15] = 1.0, lon.a_x_m_s2, lon.start_s
    h[16] = contact_length
    h[17] = float(n_tracks)
    return h


def _track(profile: RoadProfile) -> list[np.ndarray]:
    # the attributes RoadProfile.at reads (x0_m, _inv_dx, _last, height_after_m, _z, _s)
    z = np.asarray(profile._z, dtype="<f8")
    s = np.asarray(profile._s, dtype="<f8")
    head = np.array([profile.x0_m, profile._inv_dx, profile._last, profile.height_after_m, float(z.size)], "<f8")
    return [head, z, s]


def scenario_data(scenario: Scenario, params: VehicleParams) -> bytes:
    """The ``<name>.road`` file of a scenario for the given vehicle parameters (only the contact length matters).

    Parameters
    ----------
    scenario : Scenario
        The parsed scenario (:func:`plant.scenario.load_scenario`).
    params : VehicleParams
        Its ``contact_length`` sets the enveloping filter (and the grid spacing of a random road).

    Returns
    -------
    bytes
        The file's content (deterministic: the same scenario and contact length give the same bytes).
    """
    road = RoadGenerator(scenario, wheelbase_m=params.wheelbase, contact_length_m=params.contact_length)
    tracks = [road.left] if road.right is road.left else [road.left, road.right]
    parts = [np.array(_header(scenario, params.contact_length, len(tracks)), "<f8")]
    for track in tracks:
        parts += _track(track)
    return MAGIC + b"".join(p.tobytes() for p in parts)


@dataclass(frozen=True)
class ScenarioData:
    """A ``<name>.road`` file read back (for tests and inspection).

    Attributes
    ----------
    header : tuple of float
        The 20 header values (module docstring).
    tracks : list of dict
        Per stored track: ``x0``, ``inv_dx``, ``last``, ``height_after``, ``z`` and ``s`` (arrays).
    """

    header: tuple[float, ...]
    tracks: list[dict]


def read_scenario_data(data: bytes | str | Path) -> ScenarioData:
    """Parse a ``<name>.road`` file (its bytes or its path)."""
    if not isinstance(data, bytes):
        data = Path(data).read_bytes()
    if data[:8] != MAGIC or (len(data) - 8) % 8:
        raise ValueError("not a road data file")
    values = np.frombuffer(data, dtype="<f8", offset=8)
    header = tuple(float(v) for v in values[:N_HEADER])
    at, tracks = N_HEADER, []
    for _ in range(int(header[17])):
        x0, inv_dx, last, height_after, count = (float(v) for v in values[at:at + 5])
        n = int(count)
        at += 5
        tracks.append({"x0": x0, "inv_dx": inv_dx, "last": last, "height_after": height_after,
                       "z": values[at:at + n], "s": values[at + n:at + 2 * n]})
        at += 2 * n
    if at != values.size or not math.isclose(header[0], VERSION):
        raise ValueError("malformed road data file")
    return ScenarioData(header=header, tracks=tracks)


assert struct.calcsize("<d") == 8
