"""The thesis's published chapter-6 numbers as plain data, each with its table number.

Source: the thesis, chapter 6 "Results" (CarMaker simulations of the four test cases). The numbers are copied
verbatim from the text; nothing here is computed. The report (:mod:`cosim.study.report`) puts them next to ours.

Names are ours, not the thesis's:

* controllers -- ``"passive"`` (passive vehicle), ``"hinf-ca"`` (H-infinity with control allocation),
  ``"lpv-hinf"`` (LPV-H-infinity); the LQR results are only plotted in the thesis (appendix A), never tabulated;
* scenarios -- ``"turn-180"`` (section 6.2), ``"ramp"`` (6.3), ``"two-bumps"`` (6.4), ``"sine-dwell"`` (6.5);
* metric keys -- the keys of ``metrics["rms"]`` and ``metrics["iso2631"]`` produced by the metrics stage:
  ``roll_deg``, ``roll_rate_deg_s``, ``pitch_deg``, ``pitch_rate_deg_s`` (RMS improvement tables, in percent,
  improvement = (passive - controlled) / passive * 100) and ``roll_acc_we_rad_s2``, ``vertical_acc_wk_m_s2``
  (ISO 2631-1 frequency-weighted RMS accelerations, thesis eq. (2.2), in rad/s^2 and m/s^2).

The thesis's improvement tables label pitch and pitch rate with units "m" and "m/s" (tables 6.6, 6.10, 6.13);
they are angles, so we compare them with our ``pitch_deg`` / ``pitch_rate_deg_s`` (a percentage is unit-free).
The thesis gives no pitch W_e value in any table.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

# --- names -----------------------------------------------------------------------------------------
THESIS_CONTROLLERS: tuple[str, ...] = ("passive", "hinf-ca", "lpv-hinf")
"""Our controllers that the thesis reports results for (their labels, the thesis's names, are in the catalogue)."""

SCENARIO_NAMES: Mapping[str, str] = MappingProxyType({
    "turn-180": "180 degree turn",
    "ramp": "Single sided ramp",
    "two-bumps": "Two bumps",
    "sine-dwell": "Sine with dwell",
})
"""Our scenario name -> the thesis's test-case name (thesis order)."""

SCENARIO_SECTIONS: Mapping[str, str] = MappingProxyType({
    "turn-180": "6.2", "ramp": "6.3", "two-bumps": "6.4", "sine-dwell": "6.5",
})
"""Our scenario name -> thesis section."""

RMS_IMPROVEMENT = "rms_improvement_pct"
"""Table kind: RMS improvement vs passive in percent."""
ISO2631_WEIGHTED_RMS = "iso2631_weighted_rms"
"""Table kind: ISO 2631-1 frequency-weighted RMS acceleration."""


@dataclass(frozen=True)
class ThesisTable:
    """One published results table.

    Attributes
    ----------
    number : str
        The thesis's table number, e.g. ``"6.11"``.
    title : str
        The table caption as printed.
    scenario : str
        Our scenario name.
    kind : str
        :data:`RMS_IMPROVEMENT` (values in percent) or :data:`ISO2631_WEIGHTED_RMS` (SI values).
    values : Mapping[str, Mapping[str, float]]
        ``values[controller][metric_key]``, our controller and metric names.
    """

    number: str
    title: str
    scenario: str
    kind: str
    values: Mapping[str, Mapping[str, float]] = field(default_factory=dict)


TABLES: tuple[ThesisTable, ...] = (
    # --- 6.2 180 degree turn (90 km/h, radius 100 m) ---
    ThesisTable(
        "6.3", "RMS improvement when compared to the passive vehicle for 180 degree turn.",
        "turn-180", RMS_IMPROVEMENT,
        {
            "lpv-hinf": {"roll_deg": 92.65, "roll_rate_deg_s": 81.00},
            "hinf-ca": {"roll_deg": 84.19, "roll_rate_deg_s": 63.86},
        },
    ),
    ThesisTable(
        "6.4", "Frequency weighted RMS accelerations for 180 degree turn.",
        "turn-180", ISO2631_WEIGHTED_RMS,
        {
            "passive": {"roll_acc_we_rad_s2": 6.3e-3},
            "hinf-ca": {"roll_acc_we_rad_s2": 4.5e-3},
            "lpv-hinf": {"roll_acc_we_rad_s2": 2.9e-3},
        },
    ),
    # --- 6.3 single sided ramp (30 km/h, h = 0.05 m, l = 3 m, left side) ---
    ThesisTable(
        "6.7", "RMS improvement when compared to the passive vehicle for single sided ramp.",
        "ramp", RMS_IMPROVEMENT,
        {
            "lpv-hinf": {"roll_deg": 54.36, "roll_rate_deg_s": 18.16, "pitch_deg": 8.08, "pitch_rate_deg_s": 12.67},
            "hinf-ca": {"roll_deg": 42.12, "roll_rate_deg_s": 37.83, "pitch_deg": 12.92, "pitch_rate_deg_s": 16.60},
        },
    ),
    ThesisTable(
        "6.8", "Frequency weighted RMS accelerations for single sided ramp.",
        "ramp", ISO2631_WEIGHTED_RMS,
        {
            "passive": {"roll_acc_we_rad_s2": 0.32, "vertical_acc_wk_m_s2": 0.55},
            "hinf-ca": {"roll_acc_we_rad_s2": 0.19, "vertical_acc_wk_m_s2": 0.49},
            "lpv-hinf": {"roll_acc_we_rad_s2": 0.27, "vertical_acc_wk_m_s2": 0.51},
        },
    ),
    # --- 6.4 two bumps (30 km/h, A = 0.15 m, W = 20 m) ---
    ThesisTable(
        "6.11", "RMS improvement when compared to the passive vehicle for the test case with two bumps.",
        "two-bumps", RMS_IMPROVEMENT,
        {
            "lpv-hinf": {"roll_deg": 71.75, "roll_rate_deg_s": 62.01, "pitch_deg": -3.08, "pitch_rate_deg_s": -5.28},
            "hinf-ca": {"roll_deg": 51.06, "roll_rate_deg_s": 36.87, "pitch_deg": -2.22, "pitch_rate_deg_s": -4.85},
        },
    ),
    ThesisTable(
        "6.12", "Frequency weighted RMS accelerations for the test case with two bumps.",
        "two-bumps", ISO2631_WEIGHTED_RMS,
        {
            "passive": {"roll_acc_we_rad_s2": 0.049, "vertical_acc_wk_m_s2": 0.029},
            "hinf-ca": {"roll_acc_we_rad_s2": 0.045, "vertical_acc_wk_m_s2": 0.038},
            "lpv-hinf": {"roll_acc_we_rad_s2": 0.027, "vertical_acc_wk_m_s2": 0.029},
        },
    ),
    # --- 6.5 sine with dwell (80 km/h, realistic tire model; H∞ + CA only, LPV lost grip, 6.5.1) ---
    ThesisTable(
        "6.14", "RMS improvement when compared to the passive vehicle for the sine with dwell.",
        "sine-dwell", RMS_IMPROVEMENT,
        {
            "hinf-ca": {"roll_deg": 56.15, "roll_rate_deg_s": 42.18, "pitch_deg": 10.08, "pitch_rate_deg_s": 53.13},
        },
    ),
    ThesisTable(
        "6.15", "Frequency weighted RMS accelerations for sine with dwell.",
        "sine-dwell", ISO2631_WEIGHTED_RMS,
        {
            "passive": {"roll_acc_we_rad_s2": 0.274, "vertical_acc_wk_m_s2": 0.058},
            "hinf-ca": {"roll_acc_we_rad_s2": 0.164, "vertical_acc_wk_m_s2": 0.012},
        },
    ),
)
"""Every chapter-6 results table, in thesis order."""

SCENARIO_PARAMETERS: Mapping[str, tuple[str, Mapping[str, float]]] = MappingProxyType({
    "turn-180": ("Table 6.1", {"speed_km_h": 90.0, "radius_m": 100.0}),
    "ramp": ("Table 6.5", {"speed_km_h": 30.0, "height_m": 0.05, "length_m": 3.0}),
    "two-bumps": ("Table 6.9", {"speed_km_h": 30.0, "amplitude_m": 0.15, "wave_length_m": 20.0}),
    "sine-dwell": ("§6.5 text", {"speed_km_h": 80.0}),
})
"""Our scenario name -> (where in the thesis, test-case parameters): tables 6.1, 6.5, 6.9 and section 6.5."""

FIGURES: Mapping[str, Mapping[str, tuple[str, ...]]] = MappingProxyType({
    "turn-180": {
        "roll": ("6.1",), "roll_rate": ("6.2",),
        "forces_hinf-ca": ("6.3",), "forces_lpv-hinf": ("6.4",),
        "spectrum_roll_acc": ("6.5",),
    },
    "ramp": {
        "roll": ("6.6",), "roll_rate": ("6.7",), "pitch": ("6.8",), "pitch_rate": ("6.9",),
        "forces_hinf-ca": ("6.10",), "forces_lpv-hinf": ("6.11",),
        "spectrum_roll_acc": ("6.12",), "spectrum_heave_acc": ("6.13",),
    },
    "two-bumps": {
        "road": ("6.14",), "roll": ("6.15",), "roll_rate": ("6.16",), "pitch": ("6.17",), "pitch_rate": ("6.18",),
        "forces_hinf-ca": ("6.19",), "forces_lpv-hinf": ("6.20",),
        "spectrum_roll_acc": ("6.21",), "spectrum_heave_acc": ("6.22",),
    },
    "sine-dwell": {
        "road": ("6.23",), "roll": ("6.26",), "roll_rate": ("6.27",), "pitch": ("6.28",), "pitch_rate": ("6.29",),
        "forces_hinf-ca": ("6.30",),
        "spectrum_roll_acc": ("6.31",), "spectrum_heave_acc": ("6.32",),
    },
})
"""Our scenario name -> figure kind -> the thesis's figure numbers showing it (for captions).

Kinds: ``roll``, ``roll_rate``, ``pitch``, ``pitch_rate`` (time plots, all controllers), ``forces_<controller>``
(forces by one controller), ``spectrum_roll_acc``, ``spectrum_heave_acc`` (frequency spectra), ``road``.
"""


def table(scenario: str, kind: str) -> ThesisTable | None:
    """Return the thesis table of ``kind`` for ``scenario``, or None if the thesis has none.

    Parameters
    ----------
    scenario : str
        Our scenario name, e.g. ``"two-bumps"``.
    kind : str
        :data:`RMS_IMPROVEMENT` or :data:`ISO2631_WEIGHTED_RMS`.

    Returns
    -------
    ThesisTable or None
    """
    for t in TABLES:
        if t.scenario == scenario and t.kind == kind:
            return t
    return None


def thesis_value(scenario: str, kind: str, controller: str, metric: str) -> float | None:
    """Return one published number, or None where the thesis gives none.

    Parameters
    ----------
    scenario, kind, controller, metric : str
        Our names (see the module docstring).

    Returns
    -------
    float or None
        Percent for :data:`RMS_IMPROVEMENT`, SI for :data:`ISO2631_WEIGHTED_RMS`.
    """
    t = table(scenario, kind)
    if t is None:
        return None
    return t.values.get(controller, {}).get(metric)


def thesis_improvement_pct(scenario: str, controller: str, metric: str) -> float | None:
    """Return the thesis's RMS improvement vs passive in percent, or None (see :func:`thesis_value`)."""
    return thesis_value(scenario, RMS_IMPROVEMENT, controller, metric)


def thesis_iso2631(scenario: str, controller: str, metric: str) -> float | None:
    """Return the thesis's ISO 2631 frequency-weighted RMS value (SI), or None (see :func:`thesis_value`)."""
    return thesis_value(scenario, ISO2631_WEIGHTED_RMS, controller, metric)
