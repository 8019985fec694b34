"""The report's figures: one run's body motion, forces, dampers and inputs, and one scenario's controllers
overlaid as in thesis chapter 6 (time histories, forces, amplitude spectra, road)."""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Sequence

import numpy as np

from cosim.study.metrics import sample_rate

from . import handling
from .common import (
    AXLE_COLOURS,
    BODY_PANELS,
    CORNER_COLOURS,
    CORNER_LABELS,
    CORNERS,
    DEG,
    SPECTRUM_BAND_HZ,
    RunRecord,
    as_float,
    column,
    controller_colour,
    decimate,
    fig_ref,
    finish_axes,
    get,
    group_runs,
    line,
    new_fig,
    nonzero,
    plot_label,
    plt,
    save,
    slug,
    time_column,
)


def amplitude_spectrum(x: np.ndarray, fs: float, *, window: str = "boxcar") -> tuple[np.ndarray, np.ndarray]:
    """Single-sided amplitude spectrum of a sampled signal.

    The mean is removed, the signal optionally multiplied by a window, and the FFT scaled so that a sinusoid
    ``A sin(2 pi f0 t)`` lying on a frequency bin reads ``A`` at ``f0``: ``|X_k| * 2 / sum(w)`` for
    ``0 < f_k < fs/2`` (the DC and Nyquist bins are not doubled). The default is the plain FFT (rectangular
    window), which suits the thesis's transient test cases (signals at rest at both ends) and leaves events near
    the start of the record unattenuated; ``window="hann"`` reduces leakage for steady oscillations.
    Non-finite samples are replaced by the mean of the finite ones (i.e. by zero after mean removal).

    Parameters
    ----------
    x : array_like
        Uniformly sampled signal.
    fs : float
        Sampling frequency [Hz].
    window : {"boxcar", "hann"}
        Window applied before the FFT.

    Returns
    -------
    f : numpy.ndarray
        Frequencies [Hz], ``0 .. fs/2`` in steps of ``fs / len(x)``.
    amplitude : numpy.ndarray
        Amplitude in the unit of ``x``.
    """
    x = np.asarray(x, dtype=float).ravel()
    n = x.size
    if n < 2 or not (math.isfinite(fs) and fs > 0):
        return np.zeros(0), np.zeros(0)
    finite = np.isfinite(x)
    mean = float(x[finite].mean()) if finite.any() else 0.0
    x = np.where(finite, x, mean) - mean
    if window == "hann":
        w = np.hanning(n)
    elif window in ("boxcar", "rect", "none", None):
        w = np.ones(n)
    else:
        raise ValueError(f"amplitude_spectrum: unknown window {window!r} (use 'boxcar' or 'hann')")
    amp = np.abs(np.fft.rfft(x * w)) * (2.0 / w.sum())
    amp[0] /= 2.0
    if n % 2 == 0:
        amp[-1] /= 2.0
    return np.fft.rfftfreq(n, d=1.0 / fs), amp


# --- single-run figures ------------------------------------------------------------------------------
def plot_body(run: RunRecord, path: Path, title: str) -> Path | None:
    t = time_column(run.result)
    panels = [(p, column(run, p[0])) for p in BODY_PANELS]
    panels = [(p, y) for p, y in panels if y is not None]
    if not panels or t.size == 0:
        return None
    ncols = 1 if len(panels) <= 2 else 2
    nrows = int(math.ceil(len(panels) / ncols))
    fig, axes = new_fig(nrows, ncols)
    colour = controller_colour(run.controller)
    for ax, ((_, label, unit, scale), y) in zip(axes.flat, panels):
        line(ax, t, y, scale, color=colour)
        ax.set_title(label, fontsize="medium")
        finish_axes(ax, f"[{unit}]", legend=False)
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    for ax in axes[-1, :]:
        ax.set_xlabel("Time [s]")
    if ncols == 2 and len(panels) % 2:
        axes[-2, 1].set_xlabel("Time [s]")
        axes[-2, 1].xaxis.set_tick_params(labelbottom=True)
    fig.suptitle(title)
    return save(fig, path)


def plot_forces(run: RunRecord, path: Path, title: str) -> Path | None:
    """Damper forces per corner and ARB forces (actual solid, commanded dashed)."""
    t = time_column(run.result)
    damper = {c: column(run, f"damper_f_{c}") for c in CORNERS}
    damper = {c: y for c, y in damper.items() if y is not None}
    arb = {a: (column(run, f"arb_f_{a}"), column(run, f"arb_cmd_{a}")) for a in ("front", "rear")}
    arb = {a: v for a, v in arb.items() if v[0] is not None or v[1] is not None}
    panels = [p for p in ("damper", "arb") if (damper if p == "damper" else arb)]
    if not panels or t.size == 0:
        return None
    fig, axes = new_fig(len(panels), 1)
    for ax, p in zip(axes[:, 0], panels):
        if p == "damper":
            for c, y in damper.items():
                line(ax, t, y, 1e-3, color=CORNER_COLOURS[c], label=CORNER_LABELS[c])
            ax.set_title("Damper forces", fontsize="medium")
        else:
            for a, (actual, cmd) in arb.items():
                if actual is not None:
                    line(ax, t, actual, 1e-3, color=AXLE_COLOURS[a], label=f"{a} ARB")
                if cmd is not None:
                    line(ax, t, cmd, 1e-3, color=AXLE_COLOURS[a], linestyle="--", alpha=0.8,
                          label=f"{a} ARB commanded")
            ax.set_title("Anti-roll bar forces", fontsize="medium")
        finish_axes(ax, "Force [kN]")
    axes[-1, 0].set_xlabel("Time [s]")
    fig.suptitle(title)
    return save(fig, path)


def plot_dampers(run: RunRecord, path: Path, title: str) -> Path | None:
    """Damper coefficients per corner (actual solid, commanded dashed) with the c_min / c_max limits."""
    t = time_column(run.result)
    actual = {c: column(run, f"damper_c_{c}") for c in CORNERS}
    cmd = {c: column(run, f"c_cmd_{c}") for c in CORNERS}
    if t.size == 0 or all(v is None for v in list(actual.values()) + list(cmd.values())):
        return None
    fig, axes = new_fig(1, 1)
    ax = axes[0, 0]
    for c in CORNERS:
        if actual[c] is not None:
            line(ax, t, actual[c], 1e-3, color=CORNER_COLOURS[c], label=CORNER_LABELS[c])
        if cmd[c] is not None:
            line(ax, t, cmd[c], 1e-3, color=CORNER_COLOURS[c], linestyle="--", alpha=0.7,
                  label=f"{CORNER_LABELS[c]} commanded")
    for key, name, style in (("damper_c_min", "c_min", ":"), ("damper_c_max", "c_max", "-.")):
        v = as_float(get(run.metrics, "constraint", key))
        if math.isfinite(v):
            ax.axhline(v * 1e-3, color="grey", linestyle=style, linewidth=1.5, label=name)
    finish_axes(ax, "Damping coefficient [kN·s/m]", xlabel="Time [s]")
    fig.suptitle(title)
    return save(fig, path)


def plot_road(run: RunRecord, path: Path, title: str) -> Path | None:
    """Road heights per corner [mm], a_x / a_y [m/s²], steer [deg]; all-zero signals are left out."""
    t = time_column(run.result)
    road = {c: column(run, f"road_z_{c}") for c in CORNERS}
    road = {c: y for c, y in road.items() if nonzero(y)}
    acc = {n: column(run, n) for n in ("a_x", "a_y")}
    acc = {n: y for n, y in acc.items() if nonzero(y)}
    steer = column(run, "steer")
    panels = [p for p, ok in (("road", road), ("acc", acc), ("steer", nonzero(steer))) if ok]
    if not panels or t.size == 0:
        return None
    fig, axes = new_fig(len(panels), 1)
    for ax, p in zip(axes[:, 0], panels):
        if p == "road":
            for c, y in road.items():
                line(ax, t, y, 1e3, color=CORNER_COLOURS[c], label=CORNER_LABELS[c])
            ax.set_title("Road height under each wheel", fontsize="medium")
            finish_axes(ax, "Height [mm]")
        elif p == "acc":
            for n, y in acc.items():
                line(ax, t, y, color="tab:blue" if n == "a_y" else "tab:green",
                      label="lateral a_y" if n == "a_y" else "longitudinal a_x")
            ax.set_title("Manoeuvre accelerations", fontsize="medium")
            finish_axes(ax, "Acceleration [m/s²]")
        else:
            line(ax, t, steer, DEG, color="tab:gray", label="steer")
            ax.set_title("Steering angle", fontsize="medium")
            finish_axes(ax, "Angle [deg]", legend=False)
    axes[-1, 0].set_xlabel("Time [s]")
    fig.suptitle(title)
    return save(fig, path)


def run_figures(run: RunRecord, out_dir: Path) -> list[tuple[Path, str]]:
    out_dir = Path(out_dir)
    stem = f"{slug(run.scenario)}_{slug(run.controller)}"
    head = f"{run.scenario} — {plot_label(run.controller, run.partial)}"
    made: list[tuple[Path, str]] = []
    for suffix, fn, caption in (
        ("body", plot_body, "Body motion"),
        ("forces", plot_forces, "Actuator forces"),
        ("dampers", plot_dampers, "Damping coefficients"),
        ("road", plot_road, "Road and manoeuvre inputs"),
    ):
        p = fn(run, out_dir / f"{stem}_{suffix}.png", f"{caption}: {head}")
        if p is not None:
            made.append((p, caption))
    made += handling.handling_figures({run.controller: run}, run.scenario, out_dir, stem=stem)
    return made


def plot_run(run: RunRecord, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write the PNG figures of one run.

    Figures (each only if its columns exist): body motion (roll [deg], roll rate [deg/s], pitch [deg],
    pitch rate [deg/s], heave and roll acceleration), actuator forces (damper forces per corner, ARB forces with
    the commanded ARB forces dashed), damping coefficients (actual and commanded, with the ``c_min`` / ``c_max``
    lines from ``metrics["constraint"]``) and road / manoeuvre inputs.

    Parameters
    ----------
    run : RunRecord
        The run to plot.
    out_dir : path-like
        Directory for the PNGs (created); files are named ``<scenario>_<controller>_<kind>.png``.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    return [p for p, _ in run_figures(run, Path(out_dir))]


# --- comparison figures ------------------------------------------------------------------------------
def signal_or_derivative(run: RunRecord, name: str) -> tuple[np.ndarray | None, str]:
    """A column, or for an acceleration the time derivative of its rate when only that is recorded."""
    y = column(run, name)
    if y is not None:
        return y, ""
    rate = {"roll_acc": "roll_rate", "heave_acc": "heave_rate", "pitch_acc": "pitch_rate"}.get(name)
    r = column(run, rate) if rate else None
    t = time_column(run.result)
    if r is None or t.size < 3:
        return None, ""
    return np.gradient(r, t), f" (d/dt {rate})"


def comparison_figures(runs: Sequence[RunRecord], out_dir: Path) -> list[tuple[Path, str]]:
    groups = group_runs(runs)
    if len(groups) > 1:
        raise ValueError(f"plot_comparison: runs of one scenario expected, got {', '.join(groups)}")
    if not groups:
        return []
    scenario, by_ctrl = next(iter(groups.items()))
    out_dir = Path(out_dir)
    stem = slug(scenario)
    made: list[tuple[Path, str]] = []

    # thesis figs 6.1/6.2, 6.6-6.9, 6.15-6.18, 6.26-6.29: one quantity per figure, controllers overlaid
    for col, label, unit, scale in BODY_PANELS[:4]:
        have = [(c, r, column(r, col)) for c, r in by_ctrl.items()]
        have = [(c, r, y) for c, r, y in have if y is not None]
        if not have:
            continue
        fig, axes = new_fig()
        ax = axes[0, 0]
        for c, r, y in have:
            line(ax, time_column(r.result), y, scale, color=controller_colour(c), label=plot_label(c, r.partial))
        cap = f"{label} — {scenario}{fig_ref(scenario, col)}"
        ax.set_title(cap)
        finish_axes(ax, f"{label} [{unit}]", xlabel="Time [s]")
        made.append((save(fig, out_dir / f"{stem}_{col}.png"), cap))

    # thesis figs 6.3/6.4, 6.10/6.11, 6.19/6.20, 6.30: forces by each controller
    for c, r in by_ctrl.items():
        cap = f"Forces by {plot_label(c, r.partial)} — {scenario}{fig_ref(scenario, 'forces_' + c)}"
        p = plot_forces(r, out_dir / f"{stem}_forces_{slug(c)}.png", cap)
        if p is not None:
            made.append((p, cap))

    # thesis figs 6.5, 6.12/6.13, 6.21/6.22, 6.31/6.32: amplitude spectra, log axes, 0.1-20 Hz
    f_lo, f_hi = SPECTRUM_BAND_HZ
    for col, label, unit, kind in (
        ("roll_acc", "Roll acceleration", "rad/s²", "spectrum_roll_acc"),
        ("heave_acc", "Vertical acceleration", "m/s²", "spectrum_heave_acc"),
    ):
        fig, axes = new_fig()
        ax = axes[0, 0]
        plotted = False
        for c, r in by_ctrl.items():
            y, how = signal_or_derivative(r, col)
            if y is None:
                continue
            try:
                fs = sample_rate(time_column(r.result))
            except ValueError:  # fewer than two samples or a non-uniform time column: no spectrum
                continue
            f, a = amplitude_spectrum(y, fs)
            keep = (f >= f_lo) & (f <= f_hi) & (a > 0)
            if not keep.any():
                continue
            fd, ad = decimate(f[keep], a[keep])
            ax.loglog(fd, ad, linewidth=1.2, color=controller_colour(c), label=plot_label(c, r.partial) + how)
            plotted = True
        if not plotted:
            plt.close(fig)
            continue
        ax.set_xlim(f_lo, f_hi)
        cap = f"Frequency spectrum for {label.lower()} — {scenario}{fig_ref(scenario, kind)}"
        ax.set_title(cap)
        finish_axes(ax, f"|{label}| [{unit}]", xlabel="Frequency [Hz]")
        ax.grid(True, which="minor", alpha=0.15)
        made.append((save(fig, out_dir / f"{stem}_{kind}.png"), cap))

    # thesis figs 6.14, 6.23: the road / manoeuvre (same for every controller: take the first that has it)
    for c, r in by_ctrl.items():
        cap = f"Road and manoeuvre inputs — {scenario}{fig_ref(scenario, 'road')}"
        p = plot_road(r, out_dir / f"{stem}_road.png", cap)
        if p is not None:
            made.append((p, cap))
            break
    return made


def plot_comparison(runs_for_one_scenario: Sequence[RunRecord], out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write the thesis chapter-6 figures of one scenario, all controllers overlaid.

    Figures: roll, roll rate, pitch, pitch rate vs time (``<scenario>_roll.png`` ...); actuator forces per
    controller (``<scenario>_forces_<controller>.png``); amplitude spectra (:func:`amplitude_spectrum`, log
    axes, 0.1-20 Hz) of roll acceleration and vertical (heave) acceleration
    (``<scenario>_spectrum_roll_acc.png``, ``<scenario>_spectrum_heave_acc.png``); the road / manoeuvre inputs
    (``<scenario>_road.png``). Each figure only if some run has its columns.

    Parameters
    ----------
    runs_for_one_scenario : sequence of RunRecord
        Runs of the same scenario, one per controller (a later duplicate controller replaces an earlier one).
    out_dir : path-like
        Directory for the PNGs (created).

    Returns
    -------
    list of pathlib.Path
        The files written.

    Raises
    ------
    ValueError
        If the runs belong to more than one scenario.
    """
    return [p for p, _ in comparison_figures(list(runs_for_one_scenario), Path(out_dir))]
