"""Road inputs: the height ``z_r`` and vertical velocity ``ż_r`` under each of the four tyres.

Each track (left, right) is built from the scenario's road features (:class:`plant.scenario.RoadFeature`): the
raw profile ``z(x)`` is tabulated on a fine distance grid (dx ≈ 1 mm) and then passed through a tyre enveloping
filter. The front wheels are at ``x = v t`` (the front axle is at x = 0 at t = 0), the rear wheels on the same
track at ``x - wheelbase``, i.e. they see the front input delayed by exactly ``wheelbase / v``.

Tyre enveloping filter
----------------------
A tyre does not follow the road at a point: its contact patch, of length ``L`` (``contact_length_m``, default
0.2 m), bridges short unevennesses, and a vertical step is "enveloped" into a smooth rise of the *effective road
height* over roughly the contact length (Zegelaar 1998 and Schmeitz 2004, TU Delft PhD theses, which describe the
effective height and slope with the "basic functions" of the tandem-cam model, summarised in Pacejka, *Tire and
Vehicle Dynamics*, ch. 10; the simplest form is the fixed-footprint / moving-average model of ride simulation,
e.g. Captain, Boghani & Wormley 1979, Vehicle System Dynamics 8(1)).

Here the effective height is the mean of the profile over the contact patch ``[x - L/2, x + L/2]``, applied
**twice**::

    z_1(x) = (1/L) ∫ z(s) ds over [x - L/2, x + L/2]        (fixed-footprint average)
    z_e(x) = (1/L) ∫ z_1(s) ds over [x - L/2, x + L/2]      (= z convolved with a triangle of base 2 L)
    dz_e/dx = (z_1(x + L/2) - z_1(x - L/2)) / L             (exact derivative of the second pass)

One pass turns a step into a ramp (height continuous, slope jumps); two passes make ``z_e`` C¹-continuous, so the
road velocity ``ż_r = v · dz_e/dx`` is continuous and finite even for a step: a step of height ``h`` rises over
``[x0 - L, x0 + L]`` with peak slope ``h / L``, i.e. peak ``|ż_r| = h v / L`` (thesis Table 6.5 ramp drop: 0.05 m
at 30 km/h with L = 0.2 m gives ≈ 2.1 m/s). The kernel is symmetric, so straight (linear) stretches of the profile
are left unchanged, and ``z_e = 0`` exactly for ``x <= first feature start - L - dx`` (and equals the height
left by the steps, exactly, for ``x >= last feature end + L + dx``; dx = 1 mm, the interpolation step).

Numerics: the first mean is evaluated exactly, from the closed-form integral of each feature (so a step sits
exactly where the file puts it), on a grid of spacing dx ≈ 1 mm with ``L / 2`` a whole number of steps; the
second mean is the trapezoidal rule on that grid; the slope is the exact derivative of the second mean. What it
is not: a real tyre cannot follow a sharp *drop* either and loses contact; this filter is symmetric and keeps
the wheel on an effective road. It is an input smoothing, not a tyre model.

Random roads (ISO 8608)
-----------------------
A scenario's ``[road.random]`` (:class:`plant.scenario.RandomRoad`) adds a random profile of an ISO 8608 class to
both tracks, before the enveloping filter. :func:`iso8608_tracks` generates it by the **sum of harmonics with
random phases** (Rice 1944; Shinozuka & Jan 1972, J. Sound Vib. 25(1); the usual way to realise an ISO 8608 PSD,
e.g. Agostinacchio, Ciampa & Olita 2014, Eur. Transp. Res. Rev. 6), evaluated exactly on the 1 mm grid by one
inverse real FFT::

    z(x) = sum_k A_k cos(2 pi n_k (x - start_m) + phi_k),   A_k = sqrt(2 G_d(n_k) dn),   n_k = k dn

with ``G_d(n) = G_d(n0) (n / n0)^-2`` of the class, ``n_k`` every harmonic of the FFT period ``P`` (``dn = 1/P``)
inside ``[min_cycles_per_m, max_cycles_per_m]``, and ``P`` the power-of-two multiple of dx at least
``max(length_m, 10 / min_cycles_per_m)`` (so ``dn <= min_cycles_per_m / 10``: at least 10 harmonics in the lowest
octave of the band, twice as many in each next one; and a road shorter than ``10 / min_cycles_per_m``, about 1 km
by default, is a prefix of the same realisation whatever its length).
Each harmonic carries exactly its share of the PSD, so the variance is ``∫ G_d dn`` over the band
(``≈ G_d(n0) n0² / n_min``: 16 mm RMS for class C) and only the phases are random.

Phases come from ``numpy.random.default_rng(seed)``: first ``phi_k`` of the left track, uniform on [0, 2 pi), then
the left-to-right phase differences ``delta_k = pi s_k u_k``, ``u_k`` uniform on [-1, 1), ``s_k = min(1, n_k / n_c)``
with ``n_c = coherence_cutoff_cycles_per_m``. Both tracks thus have the same amplitudes (statistically identical,
the same PSD) and uniformly random phases; their coherence (the real part of the cross-spectrum over the PSD)
is ``E[cos delta_k] = sin(pi s_k) / (pi s_k)``: 1 at long wavelengths, falling to 0 at ``n_c`` (0.5 cycles/m by
default, i.e. wavelengths under 2 m independent) and 0 above. This follows the measured behaviour of two-track
road coherence (high for wavelengths over ~10 m, none below ~2 m: Bogsjö 2007, Vehicle System Dynamics 45(9);
Ammon 1992) without claiming its exact shape; ``n_c = 0`` makes the tracks independent at every wavelength.

Fade: the profile is multiplied by a raised cosine ``(1 - cos(pi u / fade_m)) / 2`` over the first and the last
``fade_m`` (5 m by default; ``u`` the distance from the ends), so it starts and ends at z = 0 with zero slope;
before ``start_m - L`` the filtered road is exactly 0, so a run whose random road starts at ``start_m >= L``
begins at the static equilibrium (the built-in ``iso8608-*`` files use ``start_m = 1``). The same file gives the
same road bit for bit (the generated tracks are cached per (spec, dx) in the process).

Cost
----
``RoadGenerator.sample(t)`` is called at every 1 ms step inside the road FMU, so the filtered height and slope are
precomputed on the grid at construction (Python lists, ~64 bytes per mm of featured road per track) and sampled
by index arithmetic on Python floats, no numpy per call: about 0.6 µs per call on the development machine.
"""
from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from plant.scenario import RandomRoad, RoadFeature, Scenario
from plant.signals import ROAD_V, ROAD_Z

__all__ = ["raw_profile", "iso8608_tracks", "grid_step", "RoadProfile", "RoadGenerator"]


def raw_profile(features: Sequence[RoadFeature], x: ArrayLike) -> NDArray[np.float64]:
    """The unfiltered road height of one track at distances ``x`` (features' heights add).

    Parameters
    ----------
    features : sequence of RoadFeature
        ``ramp``: ``h (x - s)/l`` on ``[s, s + l)``, then 0 (a step down; thesis Table 6.5);
        ``bump``: ``h/2 (1 - cos(2 pi (x - s)/l))`` on ``[s, s + l]`` (peak h, wavelength l; Table 6.9);
        ``step``: ``h`` for ``x >= s``.
    x : array_like
        Distances along the track [m].

    Returns
    -------
    ndarray
        Heights [m], same shape as ``x``.
    """
    x = np.asarray(x, dtype=float)
    z = np.zeros_like(x)
    for f in features:
        u = x - f.start_m
        if f.type == "ramp":
            inside = (u >= 0.0) & (u < f.length_m)
            z += np.where(inside, f.height_m * u / f.length_m, 0.0)
        elif f.type == "bump":
            inside = (u >= 0.0) & (u <= f.length_m)
            z += np.where(inside, 0.5 * f.height_m * (1.0 - np.cos(2.0 * math.pi * u / f.length_m)), 0.0)
        elif f.type == "step":
            z += np.where(u >= 0.0, f.height_m, 0.0)
        else:  # the scenario parser admits only FEATURE_TYPES
            raise ValueError(f"unknown road feature type {f.type!r}")
    return z


def _integral(features: Sequence[RoadFeature], x: NDArray[np.float64]) -> NDArray[np.float64]:
    """``∫ z(s) ds`` from far behind to ``x`` of the raw profile, in closed form (no grid error at steps)."""
    total = np.zeros_like(x)
    for f in features:
        u = x - f.start_m
        if f.type == "ramp":      # h u² / (2 l) on the ramp; constant after the step down
            c = np.clip(u, 0.0, f.length_m)
            total += 0.5 * f.height_m / f.length_m * c * c
        elif f.type == "bump":    # (h/2)(u - sin(k u)/k), k = 2 pi / l; constant after the wave
            c = np.clip(u, 0.0, f.length_m)
            k = 2.0 * math.pi / f.length_m
            total += 0.5 * f.height_m * (c - np.sin(k * c) / k)
        elif f.type == "step":
            total += f.height_m * np.maximum(u, 0.0)
        else:
            raise ValueError(f"unknown road feature type {f.type!r}")
    return total


def grid_step(contact_length_m: float = 0.2, dx_m: float = 0.001) -> float:
    """The grid spacing :class:`RoadProfile` uses: ``dx_m`` adjusted down so that ``L / 2`` is whole steps."""
    return 0.5 * contact_length_m / max(1, round(0.5 * contact_length_m / dx_m))


def iso8608_tracks(spec: RandomRoad, dx_m: float = 0.001) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The raw (unfiltered) left and right profiles of an ISO 8608 random road (see the module docstring).

    Parameters
    ----------
    spec : RandomRoad
        Class, seed, band, extent, fade and coherence.
    dx_m : float, default 0.001
        Grid spacing [m].

    Returns
    -------
    left, right : ndarray
        Heights [m] at ``x_i = spec.start_m + i dx_m``, ``i = 0 .. round(spec.length_m / dx_m)`` (read-only; both
        0 at the first and the last point when ``fade_m > 0``). Deterministic: the same arguments give the same
        arrays, bit for bit.
    """
    if not (dx_m > 0.0 and math.isfinite(dx_m)):
        raise ValueError(f"dx_m must be a positive number, got {dx_m!r}")
    if spec.max_cycles_per_m >= 0.5 / dx_m:
        raise ValueError(f"max_cycles_per_m = {spec.max_cycles_per_m:g} is not below the grid's Nyquist "
                         f"frequency {0.5 / dx_m:g} cycles/m")
    return _iso8608_tracks(spec, float(dx_m))


@functools.lru_cache(maxsize=8)
def _iso8608_tracks(spec: RandomRoad, dx: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    count = int(round(spec.length_m / dx)) + 1
    period_steps = 1 << max(1, math.ceil(math.log2(max(count, 10.0 / spec.min_cycles_per_m / dx))))
    dn = 1.0 / (period_steps * dx)
    k = np.arange(max(1, math.ceil(spec.min_cycles_per_m / dn - 1e-9)),
                  min(period_steps // 2 - 1, math.floor(spec.max_cycles_per_m / dn + 1e-9)) + 1)
    n = k * dn
    amplitude = np.sqrt(2.0 * spec.psd(n) * dn)
    rng = np.random.default_rng(spec.seed)
    phase_left = rng.uniform(0.0, 2.0 * math.pi, k.size)
    u = rng.uniform(-1.0, 1.0, k.size)
    n_c = spec.coherence_cutoff_cycles_per_m
    spread = np.minimum(1.0, n / n_c) if n_c > 0.0 else np.ones_like(n)
    phase_right = phase_left + math.pi * spread * u
    fade = np.ones(count)
    if spec.fade_m > 0.0:
        steps = np.arange(count)
        edge = np.minimum(steps, count - 1 - steps) * dx          # distance from the nearer end
        ramp = edge < spec.fade_m
        fade[ramp] = 0.5 * (1.0 - np.cos(math.pi * edge[ramp] / spec.fade_m))
    tracks = []
    for phase in (phase_left, phase_right):
        spectrum = np.zeros(period_steps // 2 + 1, dtype=complex)
        spectrum[k] = 0.5 * period_steps * amplitude * np.exp(1j * phase)   # irfft: sum_k A_k cos(2 pi n_k x + phi)
        z = np.fft.irfft(spectrum, n=period_steps)[:count] * fade
        z.setflags(write=False)
        tracks.append(z)
    return tracks[0], tracks[1]


def _patch_mean(f: NDArray[np.float64], n: int, before: float, after: float, dx: float) -> NDArray[np.float64]:
    """Mean of the piecewise-linear signal ``f`` over ``[x_i - n dx, x_i + n dx]`` at every grid point.

    Values outside the grid are ``before`` (left) and ``after`` (right). Uses the exact integral of the linear
    interpolant (cumulative trapezoid), so the second pass's derivative is exactly ``(f[i+n] - f[i-n]) / (2 n dx)``.
    """
    padded = np.concatenate((np.full(n, before), f, np.full(n, after)))
    cumulative = np.concatenate(([0.0], np.cumsum(0.5 * dx * (padded[1:] + padded[:-1]))))
    return (cumulative[2 * n:] - cumulative[: cumulative.size - 2 * n]) / (2 * n * dx)


class RoadProfile:
    """The tyre-enveloped road profile of one track, tabulated for fast sampling.

    Parameters
    ----------
    features : sequence of RoadFeature
        The track's features (may overlap; heights add). Empty: a flat road.
    contact_length_m : float, default 0.2
        Tyre contact length ``L`` of the enveloping filter [m] (see the module docstring).
    dx_m : float, default 0.001
        Target grid spacing [m]; adjusted down so that ``L / 2`` is a whole number of steps.
    random : RandomRoad, optional
        An ISO 8608 random road added to the features (:func:`iso8608_tracks`).
    track : {"left", "right"}, default "left"
        Which of the random road's two tracks this profile is.
    reach_m : float, optional
        The farthest distance the wheels will be sampled at (a run's speed times its stop time): the table ends
        there, so its memory grows with the distance driven, not with the features' length.  Heights and slopes
        up to ``reach_m`` are bit for bit those of the whole table; beyond it the profile reads as if it ended.

    Attributes
    ----------
    x0_m, dx_m : float
        First grid point and grid spacing [m] (``x0_m`` is 0 and the grid empty for a flat road).
    height_after_m : float
        The (exact) height beyond the last feature: the sum of the step heights.
    """

    def __init__(self, features: Sequence[RoadFeature], *, contact_length_m: float = 0.2,
                 dx_m: float = 0.001, random: RandomRoad | None = None, track: str = "left",
                 reach_m: float | None = None) -> None:
        if not (contact_length_m > 0.0 and math.isfinite(contact_length_m)):
            raise ValueError(f"contact_length_m must be a positive number, got {contact_length_m!r}")
        if not (dx_m > 0.0 and math.isfinite(dx_m)):
            raise ValueError(f"dx_m must be a positive number, got {dx_m!r}")
        if track not in ("left", "right"):
            raise ValueError(f"track must be 'left' or 'right', got {track!r}")
        self.features: tuple[RoadFeature, ...] = tuple(features)
        self.random = random
        self.track = track
        self.contact_length_m = float(contact_length_m)
        half = max(1, round(0.5 * contact_length_m / dx_m))  # grid steps per half contact patch
        self.dx_m = 0.5 * contact_length_m / half
        self.height_after_m = float(sum(f.height_after_m for f in self.features))
        self._random_z: NDArray[np.float64] | None = None
        if random is not None:
            self._random_z = iso8608_tracks(random, self.dx_m)[0 if track == "left" else 1]

        if not self.features and random is None:
            self.x0_m = 0.0
            self._z: list[float] = []
            self._s: list[float] = []
            self._inv_dx = 1.0 / self.dx_m
            self._last = 0.0
            return

        L, dx = self.contact_length_m, self.dx_m
        starts = [f.start_m for f in self.features] + ([random.start_m] if random is not None else [])
        ends = [f.end_m for f in self.features] + ([random.end_m] if random is not None else [])
        first, last = min(starts), max(ends)
        table_end = last if reach_m is None else min(last, max(reach_m, first))  # the second pass near the
        # table's end pads with height_after_m: its values differ only beyond table_end + L / 2
        self.x0_m = first - L - 4.0 * dx                      # z_e = 0 exactly up to first - L
        offset = 0
        if random is not None:                                # align the grid with the random road's samples
            offset = math.ceil((random.start_m - self.x0_m) / dx - 1e-9)
            self.x0_m = random.start_m - offset * dx
        count = int(math.ceil((table_end + L + 4.0 * dx - self.x0_m) / dx)) + 1
        x = self.x0_m + dx * np.arange(count)
        # z_1, the fixed-footprint mean, exactly from the closed-form integral of the raw profile (steps included);
        # z_e, its mean again, by the trapezoidal rule on the grid (z_1 is continuous: O(dx²), exact where linear).
        once = (_integral(self.features, x + 0.5 * L) - _integral(self.features, x - 0.5 * L)) / L
        if self._random_z is not None:                        # the random road: z_1 of its linear interpolant
            sampled = np.zeros(count)
            size = min(self._random_z.size, count - offset)
            sampled[offset:offset + size] = self._random_z[:size]
            once = once + _patch_mean(sampled, half, 0.0, 0.0, dx)
        twice = _patch_mean(once, half, 0.0, self.height_after_m, dx)      # z_e: triangular kernel, base 2 L
        padded = np.concatenate((np.zeros(half), once, np.full(half, self.height_after_m)))
        slope = (padded[2 * half:] - padded[: padded.size - 2 * half]) / L  # d z_e / dx, exact for the 2nd pass
        # Before the first feature's reach z_1 and the sums are exact zeros, so z_e = 0 exactly there. Beyond the
        # last one's reach only rounding is left (for steps): remove it.
        beyond = x >= last + L
        twice[beyond] = self.height_after_m
        slope[beyond] = 0.0
        self._z = twice.tolist()
        self._s = slope.tolist()
        self._inv_dx = 1.0 / dx
        self._last = float(count - 1)

    # --- fast scalar access (hot path) -----------------------------------------------------------------------
    def at(self, x: float) -> tuple[float, float]:
        """Effective height [m] and slope dz/dx [-] at distance ``x`` (scalar, pure Python)."""
        u = (x - self.x0_m) * self._inv_dx
        if u <= 0.0:
            return 0.0, 0.0
        if u >= self._last:
            return self.height_after_m, 0.0
        i = int(u)
        f = u - i
        z, s = self._z, self._s
        z0, s0 = z[i], s[i]
        return z0 + f * (z[i + 1] - z0), s0 + f * (s[i + 1] - s0)

    # --- vectorised access (plots, tests) ---------------------------------------------------------------------
    @property
    def grid(self) -> NDArray[np.float64]:
        """The distance grid [m] (empty for a flat road)."""
        return self.x0_m + self.dx_m * np.arange(len(self._z))

    def height(self, x: ArrayLike) -> NDArray[np.float64]:
        """Effective (filtered) height [m] at distances ``x``."""
        if not self._z:
            return np.zeros_like(np.asarray(x, dtype=float))
        return np.interp(x, self.grid, self._z, left=0.0, right=self.height_after_m)

    def slope(self, x: ArrayLike) -> NDArray[np.float64]:
        """Slope dz/dx [-] of the effective height at distances ``x``."""
        if not self._s:
            return np.zeros_like(np.asarray(x, dtype=float))
        return np.interp(x, self.grid, self._s, left=0.0, right=0.0)

    def raw(self, x: ArrayLike) -> NDArray[np.float64]:
        """The unfiltered profile [m] at distances ``x`` (for plots like thesis Figure 6.14)."""
        z = raw_profile(self.features, x)
        if self._random_z is not None:
            grid = self.random.start_m + self.dx_m * np.arange(self._random_z.size)
            z = z + np.interp(x, grid, self._random_z, left=0.0, right=0.0)
        return z


class RoadGenerator:
    """The eight road signals of a scenario as functions of time, in the order of ``signals.ROAD_Z + ROAD_V``.

    Parameters
    ----------
    scenario : Scenario
        Speed, road features (left track: fl, rl; right track: fr, rr) and the random road on both, if any.
    wheelbase_m : float
        Front-to-rear axle distance [m]; the rear wheels see their track delayed by ``wheelbase_m / v``.
    contact_length_m : float, default 0.2
        Tyre contact length of the enveloping filter [m] (:class:`RoadProfile`).
    dx_m : float, default 0.001
        Grid spacing [m].
    stop_time_s : float, optional
        The run's stop time [s]: the profiles are tabulated only as far as the car drives (``RoadProfile``'s
        ``reach_m``); None tabulates every feature.

    Notes
    -----
    At t = 0 the front axle is at x = 0 and the rear axle at x = -wheelbase.
    """

    #: the names of the values returned by :meth:`sample`
    OUTPUTS: tuple[str, ...] = tuple(ROAD_Z + ROAD_V)

    def __init__(self, scenario: Scenario, *, wheelbase_m: float, contact_length_m: float = 0.2,
                 dx_m: float = 0.001, stop_time_s: float | None = None) -> None:
        if not (wheelbase_m > 0.0 and math.isfinite(wheelbase_m)):
            raise ValueError(f"wheelbase_m must be a positive number, got {wheelbase_m!r}")
        self.speed_m_s = scenario.speed_m_s
        self.wheelbase_m = float(wheelbase_m)
        self.delay_s = self.wheelbase_m / self.speed_m_s
        random = scenario.road.random
        reach = None if stop_time_s is None else self.speed_m_s * stop_time_s + 1.0  # 1 m beyond the front axle
        self.left = RoadProfile(scenario.road.left, contact_length_m=contact_length_m, dx_m=dx_m, random=random,
                                track="left", reach_m=reach)
        if scenario.road.right == scenario.road.left and random is None:
            self.right = self.left
        else:
            self.right = RoadProfile(scenario.road.right, contact_length_m=contact_length_m, dx_m=dx_m,
                                     random=random, track="right", reach_m=reach)

    def sample(self, t: float) -> list[float]:
        """Road heights and velocities at time ``t`` [s].

        Returns
        -------
        list of float
            ``[road_z_fl, road_z_fr, road_z_rl, road_z_rr, road_v_fl, road_v_fr, road_v_rl, road_v_rr]`` [m, m/s].
        """
        v = self.speed_m_s
        xf = v * t
        xr = xf - self.wheelbase_m
        zfl, sfl = self.left.at(xf)
        zfr, sfr = self.right.at(xf)
        zrl, srl = self.left.at(xr)
        zrr, srr = self.right.at(xr)
        return [zfl, zfr, zrl, zrr, v * sfl, v * sfr, v * srl, v * srr]

    def sample_many(self, t: ArrayLike) -> NDArray[np.float64]:
        """Vectorised :meth:`sample`: an array of shape ``(len(t), 8)``, columns in :attr:`OUTPUTS` order."""
        t = np.asarray(t, dtype=float)
        v = self.speed_m_s
        xf = v * t
        xr = xf - self.wheelbase_m
        return np.stack([
            self.left.height(xf), self.right.height(xf), self.left.height(xr), self.right.height(xr),
            v * self.left.slope(xf), v * self.right.slope(xf), v * self.left.slope(xr), v * self.right.slope(xr),
        ], axis=-1)
