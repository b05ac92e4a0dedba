"""Figures of a records fit: measured against fitted speed, parameters, residuals, comparison.

* ``fits_grid.png``: tag and fitted speed of up to :data:`MAX_PANELS` lunges spread over
  the file, the grid sized to them, every panel with its lunge, whale and axis units;
* ``parameters.png``: each free parameter's estimates, stacked by deployment (counts of
  lunges), with units;
* ``residuals.png``: median in-sample residual against time since opening, per model;
* ``comparison.png``: RMS per model and scheme (box: quartiles, line: median);
* ``timing.png``: fitted mouth-open time and opening shift against the species' median.
"""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..inputs.species import whale_label  # noqa: E402
from .results import SCHEMES  # noqa: E402

__all__ = ["plot_fits", "FIT_FIGURES", "MAX_PANELS", "grid_shape", "PARAMETER_UNITS",
           "time_scale_profile_png", "PROFILE_FIGURE"]

FIT_FIGURES = ("fits_grid.png", "parameters.png", "residuals.png", "comparison.png",
               "timing.png")
MAX_PANELS = 16
#: The figure of ``fit-report --time-scales`` (:func:`time_scale_profile_png`).
PROFILE_FIGURE = "time_scale_profile.png"
#: Units of the parameters a fit may free (axis labels).
PARAMETER_UNITS = {"wall_force.opening_gain": "s⁻²", "wall_force.closing_gain": "s⁻²",
                   "drag.CD1": "–", "drag.CD2": "–", "drag.CD34": "–", "drag.CDww": "–",
                   "mouth.time_scale": "–", "ocp.objective.tracking.shift": "s",
                   "whale.mass_kg": "kg", "thrust.opening_N": "N", "thrust.closing_N": "N"}


def _deployment_colours(run: Any) -> dict[str, Any]:
    deps = list(dict.fromkeys(w.deployment for w in run.windows))
    cmap = plt.get_cmap("tab10").colors
    return {d: cmap[i % 10] for i, d in enumerate(deps)}


def grid_shape(n: int) -> tuple[int, int]:
    """Rows and columns of a grid of ``n`` panels (at most 4 columns)."""
    cols = min(4, max(1, math.ceil(math.sqrt(n))))
    return max(1, math.ceil(n / cols)), cols


def plot_fits(run: Any, folder: Path) -> list[Path]:
    """Write :data:`FIT_FIGURES` into ``folder``.

    Parameters
    ----------
    run : lunge_ocp.fit.run.FitRun
        The fitted lunges; typed loosely so that this module does not import the one
        that calls it.
    folder : Path
        An existing folder.

    Returns
    -------
    list of Path
        The figures written.
    """
    folder = Path(folder)
    paths = [folder / n for n in FIT_FIGURES]
    for draw, path in zip((plot_grid, plot_parameters, plot_residuals, plot_comparison,
                           plot_timing), paths):
        draw(run, path)
    return paths


def _suptitle(fig: Any, run: Any, what: str) -> None:
    fig.suptitle(f"{run.problem.name}: {what}\n{whale_label(run.problem)}; "
                 f"{Path(run.records.path).name}", fontsize=10)


def plot_grid(run: Any, path: Path) -> Any:
    """Measured and fitted speed of up to :data:`MAX_PANELS` lunges spread over the file.

    Returns the figure's axes (closed figure), for tests.
    """
    have = [(w, f) for w, f in zip(run.windows, run.fits["blfm"])
            if f.in_sample is not None and f.in_sample.t_model is not None]
    n = min(MAX_PANELS, len(have))
    pick = [have[int(i)] for i in np.linspace(0, len(have) - 1, n)] if n else []
    rows, cols = grid_shape(max(n, 1))
    fig, axes = plt.subplots(rows, cols, figsize=(3.3 * cols, 2.6 * rows + 0.8),
                             squeeze=False)
    t_close = run.setup.t_close_s
    for ax in axes.flat[n:]:
        ax.remove()
    if not pick:
        axes.flat[0].text(0.5, 0.5, "no lunge fitted", ha="center", transform=axes.flat[0]
                          .transAxes)
    for ax, (w, f) in zip(axes.flat, pick):
        s = f.in_sample
        # On the fitted clock: the record is read at model time − shift (OCP convention).
        shift = s.values.get("opening_shift_s", 0.0)
        ax.plot(w.t_trace + shift, w.v_trace, ".", color="0.6", ms=2, label="tag speed")
        ax.plot(s.t_model, s.Vc_model, "-", color="tab:red", lw=1.4, label="BLFm fit Vc")
        ax.axvline(0.0, color="0.3", lw=0.6, ls=":")
        ax.axvline(s.t_close_s or t_close, color="0.3", lw=0.6, ls=":")
        rms = f"RMS {s.rms_m_s:.3f} m/s" if s.rms_m_s is not None else "no fit"
        ax.set_title(f"lunge {w.lunge} (whale {w.deployment})\n{s.status}, {rms}", fontsize=7)
        ax.set_xlim(-3, t_close + 4)
        ax.set_xlabel("t from fitted mouth opening [s]", fontsize=7)
        ax.set_ylabel("speed [m/s]", fontsize=7)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    if pick:
        axes.flat[0].legend(fontsize=6, loc="lower left")
    _suptitle(fig, run, "tag speed and fitted whale speed (dotted: opening, closure)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return list(fig.axes)


def plot_parameters(run: Any, path: Path) -> Any:
    """Histogram (counts of lunges) of each estimate over the converged lunges, by deployment.

    Returns the figure's axes (closed figure), for tests.
    """
    rows = [r for r in run.rows if r["status"] == "converged"]
    names = [*run.setup.free, "rms_m_s"]
    units = {**PARAMETER_UNITS, "rms_m_s": "m/s"}
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.8), squeeze=False)
    colours = _deployment_colours(run)
    for ax, name in zip(axes[0], names):
        vals = np.array([r[name] for r in rows], float)
        if vals.size:
            bins = np.histogram_bin_edges(vals, bins=min(20, max(5, int(math.sqrt(vals.size)))))
            stacks = [np.array([r[name] for r in rows if r["deployment"] == d], float)
                      for d in colours]
            ax.hist(stacks, bins=bins, stacked=True, color=list(colours.values()),
                    label=list(colours))
            ax.axvline(float(np.median(vals)), color="k", lw=1, ls="--", label="median")
        ax.set_xlabel(f"{name} [{units.get(name, '–')}]")
        ax.set_ylabel("number of lunges")
        ax.yaxis.get_major_locator().set_params(integer=True)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    _suptitle(fig, run, f"fitted parameters per deployment, {len(rows)} converged lunges")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return list(axes[0])


def plot_residuals(run: Any, path: Path) -> None:
    """Median in-sample residual (tag − model) against time since opening, per model."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    edges = np.linspace(0, run.setup.t_close_s, 23)
    mids = 0.5 * (edges[1:] + edges[:-1])
    for m in run.models:
        ps = [p for p in run.predictions if p.model == m and p.scheme == "in_sample"]
        if not ps:
            continue
        t = np.concatenate([p.t for p in ps])
        res = np.concatenate([p.measured - p.predicted for p in ps])
        med = [np.median(res[(t > a) & (t <= b)]) if np.any((t > a) & (t <= b)) else np.nan
               for a, b in zip(edges[:-1], edges[1:])]
        ax.plot(mids, med, "-", lw=2 if m == "blfm" else 1.2, label=f"{m} ({len(ps)} lunges)")
    ax.axhline(0, color="0.3", lw=0.6)
    ax.set_xlabel("t from mouth opening [s]")
    ax.set_ylabel("median residual: tag speed − model [m/s]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    _suptitle(fig, run, "in-sample residuals against time since opening, per model")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_comparison(run: Any, path: Path) -> None:
    """RMS per lunge of every model under every scheme (boxes over lunges)."""
    fig, axes = plt.subplots(1, len(SCHEMES), figsize=(4.5 * len(SCHEMES), 4.2), squeeze=False,
                             sharey=True)
    for ax, scheme in zip(axes[0], SCHEMES):
        data, labels = [], []
        for m in run.models:
            rms = [p.rms_m_s for p in run.predictions if p.model == m and p.scheme == scheme]
            if rms:
                data.append(rms)
                labels.append(m)
        if data:
            ax.boxplot(data, showfliers=False)
            ax.set_xticks(range(1, len(labels) + 1), labels, rotation=30, fontsize=8)
        ax.set_title(scheme, fontsize=9)
        ax.set_ylabel("RMS per lunge [m/s]")
        ax.grid(alpha=0.3)
    _suptitle(fig, run, "RMS per model and validation scheme (box: quartiles over lunges)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_timing(run: Any, path: Path) -> None:
    """Fitted mouth-open time and opening shift of the converged lunges vs the species median."""
    rows = [r for r in run.rows if r["status"] == "converged"]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8), squeeze=False)
    t_close, tau0 = run.setup.t_close_s, run.setup.time_scale
    dur = np.array([t_close * r["time_scale"] / tau0 for r in rows], float)
    shift = np.array([r["opening_shift_s"] for r in rows], float)
    for ax, vals, ref, label in ((axes[0][0], dur, t_close, "mouth-open time [s]"),
                                 (axes[0][1], shift, 0.0, "opening shift from the rule [s]")):
        if vals.size:
            ax.hist(vals, bins=15, color="tab:blue")
        ax.axvline(ref, color="k", ls="--", lw=1,
                   label="species median" if ref else "the rule's opening")
        ax.set_xlabel(label)
        ax.set_ylabel("number of lunges")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    free = [p for p in run.setup.free if p in ("mouth.time_scale", "ocp.objective.tracking.shift")]
    _suptitle(fig, run, "fitted timing" + ("" if free else " (fixed in this fit: not estimated)"))
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def time_scale_profile_png(profile: list[dict[str, Any]], summary: dict[str, Any],
                           fitted: dict[str, float] | None, problem: Any) -> bytes:
    """The fit profiled over the mouth's time scale (``fit-report --time-scales``), as PNG.

    Parameters
    ----------
    profile : rows of :func:`lunge_ocp.commands.fit_report.time_scale_profile`
        (``time_scale, t_close_s, lunges, converged, median_rms_m_s``)
    summary : the folder's ``summary.json`` (the template's τ and closure, τ's bounds)
    fitted : ``{"time_scale", "median_rms_m_s"}`` of the free fit on the same lunges
        (medians), or None where τ is fixed
    problem : the fit's template problem (the whale of the title)

    Returns
    -------
    The PNG's bytes (written by the caller into the fit's folder, atomically).
    """
    rows = sorted((r for r in profile if r["median_rms_m_s"] is not None),
                  key=lambda r: r["time_scale"])
    tau0 = float(summary["template"]["mouth"]["time_scale"])
    t_close = float(summary["fit_window"]["t_close_s"])
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    x = np.array([r["time_scale"] for r in rows], float)
    y = np.array([r["median_rms_m_s"] for r in rows], float)
    ax.plot(x, y, "o-", color="tab:blue", label="τ held at the value (the others fitted)")
    for r in rows:
        if r["converged"] < r["lunges"]:
            ax.annotate(f"{r['converged']}/{r['lunges']} converged",
                        (r["time_scale"], r["median_rms_m_s"]), fontsize=7,
                        textcoords="offset points", xytext=(4, 6))
    if fitted is not None:
        ax.plot([fitted["time_scale"]], [fitted["median_rms_m_s"]], "s", color="tab:red",
                label=f"τ fitted per lunge (medians: τ {fitted['time_scale']:.3g})")
    ax.axvline(tau0, color="k", ls="--", lw=1, label=f"template's τ = {tau0:.3g}")
    bounds = (summary.get("parameters", {}).get("mouth.time_scale") or {}).get("bounds")
    if bounds:
        for b in bounds:
            ax.axvline(float(b), color="0.5", ls=":", lw=1)
        ax.plot([], [], color="0.5", ls=":", lw=1, label="τ's bounds in the fit")
    ax.set_xlabel("mouth.time_scale τ [–]")
    ax.set_ylabel("median RMS over each fit's window [m/s]")
    top = ax.secondary_xaxis("top", functions=(lambda t: t * t_close / tau0,
                                               lambda c: c * tau0 / t_close))
    top.set_xlabel("mouth closure after opening [s]")
    ax.margins(y=0.12)  # room for the notes on the points
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    n = rows[0]["lunges"] if rows else 0
    fig.suptitle(f"{getattr(problem, 'name', '')}: the fit profiled over the mouth's time "
                 f"scale\n{whale_label(problem)}; {n} lunges", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()
