"""The comfort trade-off at a glance: per scenario, ISO 2631-1 W_k vertical acceleration against W_e roll
acceleration, one point per controller (passive, the semi-active baselines, the MIMO designs), and the thesis's
points where it publishes both values (its Tables 6.4, 6.8, 6.12, 6.15, measured on its CarMaker car)."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping

from matplotlib.ticker import FormatStrFormatter, MaxNLocator

from cosim.study import thesis_reference as ref

from .common import RunRecord, as_float, controller_colour, get, new_fig, plot_label, plt, save, slug

__all__ = ["tradeoff_figure", "tradeoff_section"]

_VERTICAL, _ROLL = "vertical_acc_wk_m_s2", "roll_acc_we_rad_s2"


#: below this the car is not excited on that axis (rounding noise, e.g. W_k vertical in a flat turn)
EXCITED = 1e-4


def _point(run: RunRecord) -> tuple[float, float] | None:
    x, y = as_float(get(run.metrics, "iso2631", _VERTICAL)), as_float(get(run.metrics, "iso2631", _ROLL))
    return (x, y) if math.isfinite(x) and math.isfinite(y) and x > EXCITED and y > EXCITED else None


def tradeoff_figure(groups: Mapping[str, Mapping[str, RunRecord]], out_dir: Path) -> Path | None:
    """One panel per scenario excited on both axes: W_k vertical [m/s²] against W_e roll [rad/s²]; lower left is
    better.  Filled markers are ours, open ones the thesis's (CarMaker car, so compare shapes, not values)."""
    panels = [(s, by) for s, by in groups.items() if any(_point(r) for r in by.values())]
    if not panels:
        return None
    ncols = min(5, len(panels))
    nrows = math.ceil(len(panels) / ncols)
    fig, axes = new_fig(nrows, ncols, sharex=False)
    fig.set_size_inches(3.2 * ncols, 3.0 * nrows + 0.6)
    for ax, (scenario, by_ctrl) in zip(axes.flat, panels):
        for c, run in by_ctrl.items():
            p = _point(run)
            if p is not None:
                ax.plot(*p, "o", color=controller_colour(c), label=plot_label(c), markersize=6)
            tx, ty = ref.thesis_iso2631(scenario, c, _VERTICAL), ref.thesis_iso2631(scenario, c, _ROLL)
            if tx and ty and tx > EXCITED and ty > EXCITED:
                ax.plot(tx, ty, "o", markerfacecolor="none", color=controller_colour(c), markersize=8)
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_locator(MaxNLocator(4))
            axis.set_major_formatter(FormatStrFormatter("%.3g"))
        ax.set_title(scenario, fontsize="small")
        ax.grid(True, alpha=0.25)
        ax.tick_params(labelsize="x-small")
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    fig.supxlabel("W_k vertical acceleration [m/s²]", fontsize="small")
    fig.supylabel("W_e roll acceleration [rad/s²]", fontsize="small")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    seen = dict(zip(labels, handles))
    for ax in list(axes.flat)[1:len(panels)]:
        seen.update(zip(*reversed(ax.get_legend_handles_labels())))
    fig.legend(list(seen.values()), list(seen.keys()), loc="upper center", ncol=min(8, len(seen)),
               fontsize="x-small", frameon=False)
    fig.subplots_adjust(left=0.07, right=0.99, bottom=0.1, top=0.86, hspace=0.45, wspace=0.3)
    path = save(fig, out_dir / f"{slug('comfort')}_tradeoff.png")
    plt.close(fig)
    return path


def tradeoff_section(groups: Mapping[str, Mapping[str, RunRecord]], out_dir: Path, base: Path) -> list[str]:
    """The report section with the figure (nothing without ISO values)."""
    from .common import rel

    path = tradeoff_figure(groups, out_dir)
    if path is None:
        return []
    caption = ("Comfort at a glance: W_k vertical against W_e roll acceleration per scenario (lower left is "
               "better); filled: ours, open: the thesis's (its CarMaker car)")
    return ["## Comfort at a glance", "", f"![{caption}]({rel(path, base)})", "", f"*{caption}*", ""]
