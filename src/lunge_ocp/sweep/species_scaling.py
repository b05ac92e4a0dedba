"""One length sweep per species, power laws fitted (``lunge-ocp species-scaling SWEEP``).

Runs the sweep file once per species of the allometry (``sweep.set`` names the
species and a valid base length; lengths outside a species' range are failed
rows), each through the normal sweep path into ``<out>/<species>/``, then fits
``y = c·L^k`` by least squares on the logarithms for engulfed mass, engulfment
time, work per lunge and mass-specific work, and draws them on log axes with
the exponents and the published ones (engulfment volume ∝ L^3.57, Kahane-Rapport
et al. 2020; mass-specific engulfment cost rising with size, Potvin et al. 2012).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter  # noqa: E402

from ..core.progress import note  # noqa: E402
from ..inputs.output import atomic_directory, check_output, write_json  # noqa: E402
from ..inputs.species import ALLOMETRY_SETS  # noqa: E402
from .design import load_sweep  # noqa: E402
from .runner import read_results, run_sweep  # noqa: E402

__all__ = ["species_scaling", "scaling_figure", "QUANTITIES"]

#: Plotted quantity → (label, unit, function of a results table and the species' masses).
QUANTITIES = ("engulfed mass Mw_max [kg]", "engulfment time t_end [s]",
              "work per lunge (shape + engulfment drag) [J]", "mass-specific work [J/kg]")
PUBLISHED = {0: ("volume ∝ L^3.57 (Kahane-Rapport et al. 2020)", 3.57),
             3: ("rises with size (Potvin et al. 2012)", None)}


def _fit(L: np.ndarray, y: np.ndarray) -> tuple[float, float] | None:
    ok = np.isfinite(L) & np.isfinite(y) & (y > 0)
    if ok.sum() < 2:
        return None
    k, c = np.polyfit(np.log(L[ok]), np.log(y[ok]), 1)
    return float(k), float(np.exp(c))


def species_scaling(sweep_path: Path, out: Path, overwrite: bool = False,
                    allometry: str = "kahane_rapport2018") -> dict[str, Any]:
    """Every species through the sweep; ``summary.json`` and ``scaling.png`` in ``out``.

    Parameters
    ----------
    sweep_path : a sweep file over ``whale.length_m`` whose base names a species preset
    out : output folder
    overwrite : replace a folder lunge-ocp wrote
    allometry : the allometric set whose species are run

    Returns
    -------
    The summary: per species the fitted exponent and prefactor of each quantity.
    """
    check_output(out, [sweep_path], overwrite)
    sets = ALLOMETRY_SETS[allometry].species
    summary: dict[str, Any] = {"sweep": str(sweep_path), "species": {}, "published": {
        "engulfment_volume_exponent": ALLOMETRY_SETS[allometry].volume_exponent,
        "mass_specific_cost": "rises with body size (Potvin et al. 2012, PLoS ONE 7:e44854)"}}
    tables: dict[str, dict[str, np.ndarray]] = {}
    with atomic_directory(out, overwrite, [sweep_path], kind="species-scaling") as tmp:
        for i, (name, sp) in enumerate(sets.items(), 1):
            plan = load_sweep(sweep_path, [
                f"sweep.set=[whale.species={name}, whale.length_m={sp.typical_length_m!r}]"])
            note(f"species-scaling: {name} ({i}/{len(sets)})")  # after the file is checked
            run_sweep(plan, tmp / name, executor="serial", progress=None, figures=False)
            data = read_results(tmp / name / "results.csv")
            L = np.asarray(data["whale.length_m"], float)
            mass = np.array([sp.body_mass_kg(x) for x in L])
            work = np.asarray(data["work_drag_total_J"], float)
            q = [np.asarray(data["Mw_max_kg"], float), np.asarray(data["t_end_s"], float),
                 work, work / mass]
            tables[name] = {"L": L, **{str(i): v for i, v in enumerate(q)}}
            fits = {}
            for i, y in enumerate(q):
                f = _fit(L, y)
                fits[QUANTITIES[i]] = None if f is None else {"exponent": f[0], "prefactor": f[1]}
            ok = np.isfinite(q[0])
            summary["species"][name] = {"lengths_m": L[ok].tolist(), "fits": fits,
                                        "runs": int(L.size), "valid": int(ok.sum())}
        _plot(tables, summary, tmp / "scaling.png")
        write_json(tmp / "summary.json", summary)
    return summary


#: Tick values of a log axis that spans less than two decades: 1, 1.5, 2, 2.5, 3, 4, 5, 6, 8 × 10^k.
_NICE = (1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0)


def _plain(value: float, _pos: int | None = None) -> str:
    return f"{value:,.0f}" if value >= 1000 else f"{value:.3g}"


def _plain_log_ticks(ax: Any, axis: str, lo: float, hi: float) -> None:
    """Label a log axis with real values (8, 10, 15, 20 m) instead of 10¹ and 2×10¹.

    Used on the length axis and on any axis spanning under two decades, where the default
    log locator shows one or two powers of ten and leaves the rest unlabelled.
    """
    exps = range(int(np.floor(np.log10(lo))), int(np.ceil(np.log10(hi))) + 1)
    # The densest set of mantissas that leaves at most eight labels (over a decade and more,
    # 1-2-3-5 keeps four or more where 1-2-5 alone would leave three).
    for mantissas in (_NICE, (1.0, 2.0, 3.0, 5.0), (1.0, 2.0, 5.0), (1.0,)):
        ticks = [m * 10.0**e for e in exps for m in mantissas if lo <= m * 10.0**e <= hi]
        if len(ticks) <= 8:
            break
    target = ax.xaxis if axis == "x" else ax.yaxis
    target.set_major_locator(FixedLocator(ticks))
    target.set_major_formatter(FuncFormatter(_plain))
    target.set_minor_formatter(NullFormatter())


def _plot(tables: dict[str, dict[str, np.ndarray]], summary: dict[str, Any], path: Path) -> None:
    fig = scaling_figure(tables, summary)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def scaling_figure(tables: dict[str, dict[str, np.ndarray]], summary: dict[str, Any]) -> Any:
    """Four log–log panels against body length, one line per species (``scaling.png``)."""
    fig, axes = plt.subplots(2, 2, figsize=(12, 9))
    colours = plt.get_cmap("tab10").colors
    for i, ax in enumerate(axes.flat):
        for j, (name, t) in enumerate(tables.items()):
            L, y = t["L"], t[str(i)]
            ok = np.isfinite(y) & (y > 0)
            f = summary["species"][name]["fits"][QUANTITIES[i]]
            label = f"{name}: L^{f['exponent']:.2f}" if f else name
            ax.loglog(L[ok], y[ok], "o-", color=colours[j], ms=3, lw=1, label=label)
        if i in PUBLISHED and PUBLISHED[i][1] is not None:
            # The published slope through the middle of the fin whale's points.
            t = tables.get("fin")
            if t is not None:
                ok = np.isfinite(t[str(i)])
                L0, y0 = np.exp(np.mean(np.log(t["L"][ok]))), np.exp(np.mean(np.log(t[str(i)][ok])))
                Ls = t["L"][ok][[0, -1]]  # across the fin whale's own lengths
                ax.loglog(Ls, y0 * (Ls / L0) ** PUBLISHED[i][1], "k--", lw=1,
                          label=f"published: {PUBLISHED[i][0]}")
        elif i in PUBLISHED:
            ax.plot([], [], " ", label=f"published: {PUBLISHED[i][0]}")
        ax.set_xlabel("body length L [m]")
        ax.set_ylabel(QUANTITIES[i])
        lengths = np.concatenate([t["L"] for t in tables.values()])
        _plain_log_ticks(ax, "x", float(np.nanmin(lengths)), float(np.nanmax(lengths)))
        ys = np.concatenate([t[str(i)] for t in tables.values()])
        ys = ys[np.isfinite(ys) & (ys > 0)]
        if ys.size and ys.max() / ys.min() < 100:
            _plain_log_ticks(ax, "y", float(ys.min()), float(ys.max()))
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle("Rorqual presets against body length (Kahane-Rapport & Goldbogen 2018 "
                 "allometry; paper's compliant wall, 3 m/s; fitted exponents in the legends)",
                 fontsize=10)
    fig.tight_layout()
    return fig
