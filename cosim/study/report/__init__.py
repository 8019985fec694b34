"""Figures and Markdown reports of car runs, laid out like the thesis's chapter 6.

Input is one :class:`~cosim.study.record.RunRecord` per (scenario, controller): the recorded result (numpy
structured array, first field ``time`` then the names of :mod:`plant.signals`) and the metrics dict of
:mod:`cosim.study.metrics`. Nothing here computes metrics; the improvement vs passive is
:func:`cosim.study.metrics.improvements`, and the amplitude spectra are only plotted.

Modules: :mod:`~.common` (constants, labels, colours, helpers), :mod:`~.figures`, :mod:`~.tables`,
:mod:`~.handling` (FMVSS 126, grip, MIMO vs baselines), :mod:`~.run_report`, :mod:`~.comparison`.
"""
from __future__ import annotations

from cosim.study.record import RunRecord

from .common import MAX_PLOT_POINTS, controller_colour
from .comparison import comparison_json, write_comparison_report
from .figures import amplitude_spectrum, plot_comparison, plot_run
from .run_report import write_run_report
from .tables import improvement_pct

__all__ = [
    "RunRecord",
    "improvement_pct",
    "amplitude_spectrum",
    "controller_colour",
    "plot_run",
    "plot_comparison",
    "write_run_report",
    "write_comparison_report",
    "comparison_json",
    "MAX_PLOT_POINTS",
]
