"""The design of a sweep: a grid of values (``--param``) crossed with Latin-hypercube samples (``--vary``).

``--param KEY=V1,V2,...`` gives a grid axis; the grid is the cartesian product of the axes.  ``--vary
KEY=LO:HI`` with ``--samples N --seed K`` gives N Latin-hypercube samples of the box of ranges
(:class:`scipy.stats.qmc.LatinHypercube` drawing from ``numpy.random.default_rng(K)``): each range is cut
into N equal strata and every stratum holds exactly one sample.  A sweep runs every design point with every
scenario and controller, so the controllers are compared on the same cars and roads.  Integer keys
(``road.seed``) sample integers: the integers ``LO..HI`` are stratified as evenly as N allows.

The design is a pure function of the arguments: the same command line gives the same points, in the same
order, which is what lets ``--resume`` find the runs still to do.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Iterator, Mapping, Sequence

import numpy as np
from scipy.stats import qmc

from cosim.master.errors import ConfigurationError

from .keys import SweepKey

__all__ = ["GridAxis", "RangeAxis", "SweepDesign", "parse_grid", "parse_ranges", "make_design"]

Value = float | int


@dataclass(frozen=True)
class GridAxis:
    """``--param KEY=V1,V2,...``: the values of one key (as given, checked numeric)."""

    key: str
    values: tuple[str, ...]


@dataclass(frozen=True)
class RangeAxis:
    """``--vary KEY=LO:HI``: a closed range of one key (as given, checked numeric)."""

    key: str
    low: str
    high: str


def _split_option(option: str, text: str) -> tuple[str, str]:
    key, sep, rest = text.partition("=")
    key = key.strip()
    if not sep or not key:
        form = "KEY=V1,V2,..." if option == "--param" else "KEY=LO:HI"
        raise ConfigurationError(f"{option} expects {form}, got '{text}'")
    return key, rest.strip()


def _number(option: str, key: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ConfigurationError(f"{option} {key}: expected a number, got '{text}'") from None
    if not math.isfinite(value):
        raise ConfigurationError(f"{option} {key}: must be finite, got '{text}'")
    return value


def parse_grid(items: Sequence[str]) -> list[GridAxis]:
    """Parse the ``--param`` options.

    Raises
    ------
    ConfigurationError
        Not ``KEY=V1,...``, an empty or non-numeric value, a repeated key or value.
    """
    axes: list[GridAxis] = []
    for item in items:
        key, rest = _split_option("--param", item)
        values = tuple(v.strip() for v in rest.split(","))
        if not rest or any(not v for v in values):
            raise ConfigurationError(f"--param {key}: empty value in '{item}'")
        numbers = [_number("--param", key, v) for v in values]
        if len(set(numbers)) != len(numbers):
            raise ConfigurationError(f"--param {key}: a value is given twice in '{rest}'")
        if any(a.key == key for a in axes):
            raise ConfigurationError(f"--param {key} is given twice")
        axes.append(GridAxis(key, values))
    return axes


def parse_ranges(items: Sequence[str]) -> list[RangeAxis]:
    """Parse the ``--vary`` options.

    Raises
    ------
    ConfigurationError
        Not ``KEY=LO:HI``, non-numeric bounds, an empty range (LO = HI) or LO > HI, a repeated key.
    """
    axes: list[RangeAxis] = []
    for item in items:
        key, rest = _split_option("--vary", item)
        low, sep, high = rest.partition(":")
        if not sep or not low.strip() or not high.strip():
            raise ConfigurationError(f"--vary {key}: expected LO:HI, got '{rest}'")
        lo, hi = _number("--vary", key, low.strip()), _number("--vary", key, high.strip())
        if lo > hi:
            raise ConfigurationError(f"--vary {key}: LO > HI ({low.strip()} > {high.strip()})")
        if lo == hi:
            raise ConfigurationError(f"--vary {key}: empty range {low.strip()}:{high.strip()} "
                                     "(use --param KEY=VALUE for a fixed value)")
        if any(a.key == key for a in axes):
            raise ConfigurationError(f"--vary {key} is given twice")
        axes.append(RangeAxis(key, low.strip(), high.strip()))
    return axes


@dataclass(frozen=True)
class SweepDesign:
    """The design points of a sweep.

    Attributes
    ----------
    keys
        The varied keys in column order: grid keys, then range keys.
    points
        One mapping key -> value per design point (floats, ints for integer keys), in design order; a point
        repeated by integer sampling is kept once.
    drawn
        How many points were drawn before repeated ones were dropped.
    """

    keys: tuple[SweepKey, ...]
    points: tuple[Mapping[str, Value], ...]
    drawn: int

    def __len__(self) -> int:
        return len(self.points)

    def __iter__(self) -> Iterator[Mapping[str, Value]]:
        return iter(self.points)


def _typed(option: str, key: SweepKey, text: str) -> Value:
    value = _number(option, key.name, text)
    if not key.integer:
        return value
    if value != int(value):
        raise ConfigurationError(f"{option} {key.name}: expected an integer, got '{text}'")
    return int(value)


def _latin_hypercube(ranges: Sequence[tuple[SweepKey, Value, Value]], samples: int, seed: int
                     ) -> list[dict[str, Value]]:
    generator = np.random.default_rng(seed)  # the same stream whatever SciPy calls the argument
    try:
        engine = qmc.LatinHypercube(d=len(ranges), rng=generator)
    except TypeError:  # SciPy < 1.15
        engine = qmc.LatinHypercube(d=len(ranges), seed=generator)
    unit = engine.random(samples)
    points = []
    for row in unit:
        point: dict[str, Value] = {}
        for (key, lo, hi), u in zip(ranges, row):
            if key.integer:
                point[key.name] = int(min(hi, lo + math.floor(float(u) * (hi - lo + 1))))
            else:
                point[key.name] = float(lo + float(u) * (hi - lo))
        points.append(point)
    return points


def make_design(grid: Sequence[GridAxis], ranges: Sequence[RangeAxis], keys: Mapping[str, SweepKey],
                samples: int | None, seed: int) -> SweepDesign:
    """The design points of the grid axes crossed with ``samples`` Latin-hypercube samples of the ranges.

    Parameters
    ----------
    grid, ranges
        Parsed ``--param`` and ``--vary`` options.
    keys
        Every key's kind (:func:`~cosim.study.sweep.keys.resolve_keys`).
    samples
        Number of Latin-hypercube samples (required with ranges, refused without).
    seed
        Seed of the Latin hypercube.

    Raises
    ------
    ConfigurationError
        ``--samples`` without ``--vary`` or the other way round, ``--samples`` < 1, a non-integer value of an
        integer key, a key given to both ``--param`` and ``--vary``.
    """
    if samples is not None and not ranges:
        raise ConfigurationError("--samples needs at least one --vary KEY=LO:HI")
    if ranges and samples is None:
        raise ConfigurationError("--vary needs --samples N (the number of Latin-hypercube samples)")
    if samples is not None and samples < 1:
        raise ConfigurationError(f"--samples must be at least 1, got {samples}")
    both = {a.key for a in grid} & {r.key for r in ranges}
    if both:
        raise ConfigurationError(f"{sorted(both)[0]} is given to both --param and --vary")
    axes = [[(a.key, _typed("--param", keys[a.key], v)) for v in a.values] for a in grid]
    bounds = [(keys[r.key], _typed("--vary", keys[r.key], r.low), _typed("--vary", keys[r.key], r.high))
              for r in ranges]
    lhs = _latin_hypercube(bounds, samples, seed) if ranges else [{}]
    points: list[dict[str, Value]] = []
    seen: set[tuple] = set()
    drawn = 0
    for combo in itertools.product(*axes):
        for sample in lhs:
            drawn += 1
            point = {**dict(combo), **sample}
            identity = tuple(sorted((k, np.float64(v).tobytes()) for k, v in point.items()))
            if identity in seen:
                continue
            seen.add(identity)
            points.append(point)
    order = tuple(keys[a.key] for a in grid) + tuple(keys[r.key] for r in ranges)
    return SweepDesign(order, tuple(points), drawn)
