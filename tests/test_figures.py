"""What the figures show: read from the matplotlib objects the plot functions return.

Each test fails on the defect it guards against: a clipped y-label in ``controls.png``,
powers of ten instead of body lengths in ``scaling.png``, overlapping contour labels in the
gain map, a negative slug-train length in ``kdp_range``.  The sweeps' figures are drawn
from the committed ``results/`` tables (no simulation).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import ROOT

RESULTS = ROOT / "results"


def _renderer(fig):
    if not hasattr(fig.canvas, "get_renderer"):  # a closed pyplot figure: attach a canvas
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        FigureCanvasAgg(fig)
    return fig.canvas.get_renderer()


def _inside_figure(fig, artist) -> bool:
    renderer = _renderer(fig)
    box = artist.get_window_extent(renderer)
    fig_box = fig.bbox
    return (box.x0 >= fig_box.x0 - 0.5 and box.x1 <= fig_box.x1 + 0.5
            and box.y0 >= fig_box.y0 - 0.5 and box.y1 <= fig_box.y1 + 0.5)


def test_controls_labels_fit_in_the_figure(tmp_path):
    """Every y-label of ``controls.png`` lies inside the figure, with its unit, and the title
    names the whale (the shove gain's label was cut at the left edge)."""
    from lunge_ocp.ocp.declaration import load_ocp_problem
    from lunge_ocp.ocp.optimum_figures import plot_controls
    from lunge_ocp.ocp.solve import solve_ocp

    problem = load_ocp_problem("ocp/min_energy_shove", ["ocp.transcription.intervals=30"])
    sol = solve_ocp(problem, checks=False)
    fig = plot_controls(sol, tmp_path / "controls.png")
    assert len(fig.axes) == 3
    for ax in fig.axes:
        label = ax.yaxis.label
        assert _inside_figure(fig, label), label.get_text()
        assert "(" in label.get_text() and ")" in label.get_text(), label.get_text()
    assert "s^-2" in fig.axes[2].get_ylabel()
    assert "fin whale, 20 m" in fig._suptitle.get_text()
    assert (tmp_path / "controls.png").stat().st_size > 0


def _scaling_tables():
    """The committed species-scaling fits, drawn as their power laws at the swept lengths."""
    from lunge_ocp.sweep.species_scaling import QUANTITIES

    summary = json.loads((RESULTS / "sweeps" / "species_scaling" / "summary.json").read_text())
    tables = {}
    for name, sp in summary["species"].items():
        L = np.array(sp["lengths_m"])
        tables[name] = {"L": L, **{
            str(i): sp["fits"][q]["prefactor"] * L ** sp["fits"][q]["exponent"]
            for i, q in enumerate(QUANTITIES)}}
    return tables, summary


def test_scaling_axes_show_body_lengths():
    """The length axis of every panel is labelled with lengths in metres (8 … 25 m), not with
    10¹ and 2×10¹; axes spanning under two decades are labelled with values too."""
    from lunge_ocp.sweep.species_scaling import scaling_figure

    tables, summary = _scaling_tables()
    fig = scaling_figure(tables, summary)
    assert len(fig.axes) == 4
    fig.canvas.draw()
    for ax in fig.axes:
        ticks = [t.get_text() for t in ax.get_xticklabels()]
        values = [float(t.replace(",", "")) for t in ticks]  # plain numbers, no 10^k
        lo, hi = ax.get_xlim()
        assert [v for v in values if lo <= v <= hi] == values
        assert {10.0, 20.0} <= set(values) and len(values) >= 4
        assert ax.get_xlabel() == "body length L [m]"
        assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    time_ticks = [t.get_text() for t in fig.axes[1].get_yticklabels()]
    assert all("^" not in t for t in time_ticks) and len(time_ticks) >= 4
    # every panel has a line per species, and its legend names the species
    for ax in fig.axes:
        legend = [t.get_text() for t in ax.get_legend().get_texts()]
        assert all(any(t.startswith(f"{s}:") for t in legend) for s in tables)


def _committed_sweep(name):
    from lunge_ocp.sweep.design import load_sweep
    from lunge_ocp.sweep.runner import read_results

    return load_sweep(f"sweeps/{name}"), read_results(RESULTS / "sweeps" / name / "results.csv")


def test_gain_map_contour_labels_do_not_overlap():
    """One label per contour level at most, no two labels overlapping, each level of the
    map labelled at least once but for the crowded ones (clabel labelled every fragment)."""
    from lunge_ocp.sweep.sweep_figures import map_figure

    plan, data = _committed_sweep("shove_gains_map")
    fig = map_figure(plan, data)
    ax = fig.axes[0]
    (cs,) = [c for c in ax.collections if hasattr(c, "labelTexts")]
    texts = cs.labelTexts
    assert len(texts) >= 5
    values = [t.get_text() for t in texts]
    assert len(values) == len(set(values)), values
    renderer = _renderer(fig)
    boxes = [t.get_window_extent(renderer) for t in texts]
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            assert not boxes[i].overlaps(boxes[j]), (values[i], values[j])
    assert all(_inside_figure(fig, t) for t in texts)
    assert "slug-train length at the end, L (m)" in ax.get_title()
    assert "fin whale, 20 m" in ax.get_title()
    assert ax.get_xlabel() == "k_S1/tau^2 opening (s^-2)"


def test_kdp_range_draws_no_negative_slug_train():
    """The committed kdp_range table holds over-drained runs whose last step has L < 0
    (−0.43 m at k_DP = 2.11: L moves with the new speeds, Mw with the old); the figure draws
    them at 0 with open markers and says so, and every other point at its value."""
    from lunge_ocp.sweep.sweep_figures import line_figure

    plan, data = _committed_sweep("kdp_range")
    L = np.asarray(data["L_end_m"], float)
    negative = L < 0
    assert negative.any() and set(data["termination"][negative]) == {"overdrained"}
    fig = line_figure(plan, data)
    ax = fig.axes[0]
    assert ax.get_ylabel().replace("\n", " ") == "slug-train length at the end, L (m)"
    drawn = np.concatenate([c.get_offsets()[:, 1] for c in ax.collections])
    assert drawn.size == L.size and drawn.min() >= 0.0
    hollow = [c for c in ax.collections if c.get_label().endswith("drawn at 0")]
    assert hollow and sum(len(c.get_offsets()) for c in hollow) == negative.sum()
    assert np.sort(drawn).tolist() == pytest.approx(np.sort(np.where(negative, 0.0, L)).tolist())
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any("drawn at 0" in t for t in legend)
    assert "fin whale, 20 m" in fig._suptitle.get_text()
    assert [a.get_ylabel().split(",")[0] for a in fig.axes][1:] == [
        "engulfed mass at the end", "end of the run"]
