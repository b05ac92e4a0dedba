"""``lunge-ocp fit-report FOLDER``: ``REPORT.md`` of a fit-records folder, from its own files.

Everything the report states is read from the folder (``summary.json``,
``fits.csv``, ``residuals.csv``) or computed here: the profile of the fit
over fixed values of ``mouth.time_scale`` (τ held at each value — its box shrunk
to the value where the file frees it — and the other parameters fitted again), on
every ``profile_every``-th lunge.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import _NO_VALUE, ProblemError
from ..fit.config import load_template
from ..fit.optimal_compare import optimal_section
from ..fit.run import fit_records
from ..fit.start_scan import TIME_SCALE_PATH
from ..inputs.input_files import open_input, read_input_text
from ..inputs.output import MARKER, is_package_folder, write_into_package_folder
from ..inputs.problem import load_problem

__all__ = ["FitFolder", "read_fit_folder", "write_report", "time_scale_profile", "render"]

#: Published numbers the report compares with (each with its source, as quoted).
GOLDBOGEN_2011 = {"volume_m3": 80.0, "work_J": 945e3,
                  "source": "Goldbogen et al. 2011, J Exp Biol 214:131 (blue whale, a "
                            "different model: engulfment volume ≈ 80 m³, mechanical work "
                            "≈ 945 kJ per lunge)"}
#: The paper's run 1040 (fin whale, 50 t, 3 m/s): its shove gains and drag coefficients.
#: The paper's run the report compares the fits with: its inputs and its reported work are
#: read from the shipped problem file (:func:`paper_run`), not typed here.
PAPER_RUN = "potvin2009/run1040"


def paper_run(name: str | None = None) -> dict[str, Any]:
    """The paper's run: its inputs (problem-file paths → values, the whale's mass, the
    initial speed) and the work it reports (``paper.reports``: ``work_drag_total_J``).

    Parameters
    ----------
    name : a problem file or a named set (default :data:`PAPER_RUN`)

    Returns
    -------
    ``{path: value}`` for every numeric input, plus ``work_drag_total_J`` when reported.
    """
    problem = load_problem(PAPER_RUN if name is None else name)
    resolved = problem.resolved()
    out: dict[str, Any] = {}
    for section in ("wall_force", "drag", "whale", "initial"):
        for key, value in (resolved.get(section) or {}).items():
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                out[f"{section}.{key}"] = float(value)
    for rep in (resolved.get("paper") or {}).get("reports", []):
        if rep.get("quantity") == "work_drag_total_J" and "value" in rep:
            out["work_drag_total_J"] = float(rep["value"])
    return out


#: How the report looks for the end-of-opening signature in the residuals: samples within
#: this of each lunge's own end of opening, against the rest.
END_OF_OPENING_WINDOW_S = 0.25
#: ... and calls it a mark when their median |residual| exceeds this multiple of the rest's.
END_OF_OPENING_FACTOR = 1.5
#: The speed drop (m/s below the opening speed) that dates the start of a lunge's deceleration.
DROP_M_S = 0.3

#: What the report reads from a fit-records folder (validated before a line is written).
SUMMARY_KEYS = ("problem_file", "records", "template", "lunges", "status_counts", "rms_m_s",
                "free_parameters", "fit_window", "opening_rule", "replay_tolerances", "timing",
                "parameters", "Mw_end_kg", "work_J", "capacity_fraction")
FITS_COLUMNS = ("lunge", "status", "rms_m_s", "replay_dL_m", "replay_dVc_rel", "Vc_open_m_s")
RESIDUALS_COLUMNS = ("lunge", "t_since_open_s", "residual_m_s", "speed_m_s")
PREDICTIONS_COLUMNS = ("lunge", "model", "scheme", "rms_m_s")


@dataclass(frozen=True)
class FitFolder:
    """A fit-records folder, read and checked: its summary and its two tables."""

    folder: Path
    summary: dict[str, Any]
    fits: list[dict[str, str]]
    residuals: list[dict[str, str]]


def _read_csv(path: Path, columns: Sequence[str] = ()) -> list[dict[str, str]]:
    """A CSV table of the folder (a regular UTF-8 file with ``columns``), as rows."""
    what = f"a {path.name} of lunge-ocp fit-records"
    try:
        with open_input(path, what) as fh:
            reader = csv.DictReader(fh)
            names = reader.fieldnames or []
            missing = [c for c in columns if c not in names]
            if missing:
                raise ProblemError(str(path), "columns", ",".join(names)[:60],
                                   f"{what} (missing: {', '.join(missing)})")
            return list(reader)
    except UnicodeDecodeError:
        raise ProblemError(str(path), None, _NO_VALUE, f"{what} (not UTF-8 text)") from None
    except csv.Error as exc:
        raise ProblemError(str(path), None, _NO_VALUE, f"{what} ({exc})") from None


def read_fit_folder(folder: str | Path) -> FitFolder:
    """Check and read a fit-records output folder; every fault is one line (exit 2).

    The folder must be one lunge-ocp wrote (its marker: the report is written into
    it), hold ``summary.json`` (a mapping with :data:`SUMMARY_KEYS`), ``fits.csv``
    and ``residuals.csv`` (with :data:`FITS_COLUMNS`, :data:`RESIDUALS_COLUMNS`),
    each a regular file (a FIFO or a device is refused, never read).

    Parameters
    ----------
    folder : path
        The folder ``lunge-ocp fit-records`` wrote.

    Returns
    -------
    FitFolder
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise ProblemError(str(folder), None, _NO_VALUE,
                           "a fit-records output folder (it is not a folder)")
    if not is_package_folder(folder):
        raise ProblemError(str(folder), None, _NO_VALUE,
                           f"a fit-records output folder written by lunge-ocp (no {MARKER} "
                           "inside; the report is only written into lunge-ocp's folders)")
    path = folder / "summary.json"
    what = "a summary.json of lunge-ocp fit-records"
    try:
        summary = json.loads(read_input_text(path, what, limit=50_000_001))
    except ValueError as exc:
        raise ProblemError(str(path), None, _NO_VALUE, f"{what} (not JSON: {exc})") from None
    if not isinstance(summary, dict):
        raise ProblemError(str(path), None, summary, f"{what} (a JSON object at the top level)")
    missing = [k for k in SUMMARY_KEYS if k not in summary]
    if missing:
        raise ProblemError(str(path), missing[0], _NO_VALUE,
                           f"{what} (this key is missing)")
    fits = _read_csv(folder / "fits.csv", FITS_COLUMNS)
    residuals = _read_csv(folder / "residuals.csv", RESIDUALS_COLUMNS)
    return FitFolder(folder, summary, fits, residuals)


def _f(x: str | None) -> float:
    return float(x) if x not in (None, "") else float("nan")


#: The profile holds a free τ within this relative distance of each value (a box: the
#: schema's free parameters need lower < upper).
HELD_REL = 1e-9


def time_scale_profile(summary: dict[str, Any], time_scales: Sequence[float], every: int,
                       executor: str = "processes", template: Any = None
                       ) -> list[dict[str, Any]]:
    """Fit every ``every``-th lunge again at each fixed ``mouth.time_scale``.

    Parameters
    ----------
    summary : the folder's summary.json (problem file, overrides, records)
    time_scales : the τ values
    every : take every n-th lunge of the file
    executor : as ``fit-records``
    template : the fit's template problem (default: loaded from the summary's file)

    Returns
    -------
    Rows ``{time_scale, t_close_s, lunges, converged, median_rms_m_s, medians}``:
    ``medians`` the median of every other estimate at that τ (how they move with it).
    """
    fits = _read_csv(Path(summary["_folder"]) / "fits.csv")
    ids = [r["lunge"] for r in fits][::every]
    # τ is held at each value.  Where the file frees it, its box shrinks to the value (a
    # template value alone would only move the fit's start, and every row would be the
    # free fit again); the entry stays, so that the file's `sources:` still name it.
    problem = _template(summary) if template is None else template
    slot = next((i for i, fp in enumerate(problem.ocp.free_parameters)
                 if fp.path == TIME_SCALE_PATH), None)
    out = []
    for tau in time_scales:
        # The problem's BLFm alone, in sample: the profile asks only how τ moves its RMS.
        sets = [*summary.get("overrides", []), f"mouth.time_scale={float(tau)!r}",
                "fit.variants=[]"]
        if slot is not None:
            box = [float(tau) * (1 - HELD_REL), float(tau) * (1 + HELD_REL)]
            sets.append(f"ocp.free_parameters.{slot}.bounds={json.dumps(box)}")
        run = fit_records(summary["problem_file"], summary["records"], sets, ids, executor,
                          forecast=False)
        s = run.summary()
        fitted = {m.lunge: m for m in run.fits[run.setup.model]}
        out.append({"time_scale": float(tau), "t_close_s": run.setup.t_close_s,
                    "lunges": len(ids), "converged": s["status_counts"]["converged"],
                    "status_counts": dict(s["status_counts"]),
                    "median_rms_m_s": s["rms_m_s"].get("median"),
                    "medians": {path: st.get("median") for path, st in s["parameters"].items()
                                if path != TIME_SCALE_PATH},
                    "ids": [_profile_lunge(i, fitted.get(i)) for i in ids]})
    return out


def _profile_lunge(lunge: str, fit: Any) -> dict[str, Any]:
    """One lunge of a profile row: its status and in-sample RMS at that τ."""
    scheme = None if fit is None else fit.in_sample
    return {"lunge": lunge, "status": "failed" if fit is None else fit.status,
            "rms_m_s": None if scheme is None else scheme.rms_m_s}


def write_report(folder: str | Path, time_scales: Sequence[float] = (),
                 profile_every: int = 4, executor: str = "processes") -> Path:
    """Write ``REPORT.md`` into a fit-records output folder (:func:`read_fit_folder` first)."""
    data = read_fit_folder(folder)
    folder = data.folder
    summary = dict(data.summary)
    summary["_folder"] = str(folder)
    residuals = [r for r in data.residuals
                 if (r.get("model", "blfm"), r.get("scheme", "in_sample")) == ("blfm", "in_sample")]
    predictions = _read_csv(folder / "predictions.csv", PREDICTIONS_COLUMNS) \
        if (folder / "predictions.csv").is_file() else []
    template = _template(summary) if time_scales else None  # the profile's and its figure's
    profile = time_scale_profile(summary, time_scales, profile_every, executor, template) \
        if time_scales else []
    try:
        text = render(summary, data.fits, residuals, profile, predictions) + optimal_section(folder)
        figure = _profile_figure(summary, data.fits, profile, template) if profile else None
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
        # A hand-edited folder can hold any value under a known key.
        raise ProblemError(str(folder / "summary.json"), None, _NO_VALUE,
                           f"a fit-records folder as lunge-ocp wrote it (its values do not "
                           f"read: {type(exc).__name__} {exc})") from None
    if figure is not None:
        from ..fit.fit_figures import PROFILE_FIGURE  # deferred: core.lazy

        write_into_package_folder(folder, PROFILE_FIGURE, figure)
    return write_into_package_folder(folder, "REPORT.md", text)


def _profile_medians(summary: dict[str, Any], fits: list[dict[str, str]],
                     profile: list[dict[str, Any]]) -> dict[str, float] | None:
    """The free fit's median τ and median RMS on the profile's lunges (None: τ fixed)."""
    if TIME_SCALE_PATH not in summary["free_parameters"]:
        return None
    ids = {r["lunge"] for r in profile[0].get("ids", [])}
    ok = [r for r in fits if r["lunge"] in ids and r["status"] == "converged"]
    if not ok:
        return None
    return {"time_scale": float(np.median([_f(r["time_scale"]) for r in ok])),
            "median_rms_m_s": float(np.median([_f(r["rms_m_s"]) for r in ok]))}


def _template(summary: dict[str, Any]) -> Any:
    """The fit's template problem, from the summary's problem file and overrides."""
    problem, _config, _setups = load_template(summary["problem_file"],
                                              summary.get("overrides", []))
    return problem


def _profile_figure(summary: dict[str, Any], fits: list[dict[str, str]],
                    profile: list[dict[str, Any]], template: Any) -> bytes:
    """``time_scale_profile.png``: the profile's median RMS against τ, the free fit's."""
    from ..fit.fit_figures import time_scale_profile_png  # deferred: core.lazy

    return time_scale_profile_png(profile, summary, _profile_medians(summary, fits, profile),
                                  template)


def _q(stats: dict[str, Any], key: str = "median", fmt: str = ".3g") -> str:
    v = stats.get(key)
    return "–" if v is None else format(v, fmt)


def best_out_of_sample(comparison: list[dict[str, Any]]) -> str:
    """One sentence: which model predicts best out of sample, and by how much (with figures)."""
    parts = []
    for scheme in ("forecast", "leave_one_deployment_out"):
        rows = sorted((r for r in comparison if r["scheme"] == scheme),
                      key=lambda r: r["median_rms_m_s"])
        if not rows:
            continue
        best = rows[0]
        blfm = next((r for r in rows if r["model"] == "blfm"), None)
        nxt = rows[1] if len(rows) > 1 else None
        text = (f"under `{scheme}` **{best['model']}** predicts best, median RMS "
                f"{best['median_rms_m_s']:.3f} m/s")
        if best["model"] != "blfm" and blfm is not None:
            text += (f" against the BLFm's {blfm['median_rms_m_s']:.3f} m/s "
                     f"({blfm['median_rms_m_s'] / best['median_rms_m_s']:.2f}× larger)")
        elif nxt is not None:
            text += (f", ahead of {nxt['model']} at {nxt['median_rms_m_s']:.3f} m/s "
                     f"({nxt['median_rms_m_s'] / best['median_rms_m_s']:.2f}× larger)")
        parts.append(text)
    if not parts:
        return "No out-of-sample scheme ran."
    return "Out of sample, " + "; ".join(parts) + "."


def _comparison_table(s: dict[str, Any]) -> list[str]:
    rows = s.get("comparison", [])
    lines = ["| model | scheme | lunges | parameters | median RMS (m/s) | quartiles (m/s) | "
             "median AIC |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['model']} | {r['scheme']} | {r['lunges']} | {r['n_params']} | "
                     f"{r['median_rms_m_s']:.3f} | {r['p25_rms_m_s']:.3f}–{r['p75_rms_m_s']:.3f}"
                     f" | {r['median_aic']:.1f} |")
    return lines


def _models_section(s: dict[str, Any]) -> list[str]:
    lines = ["| model | kind | description | free parameters | converged | with a parameter "
             "at a bound | nested (a parameter at 0) |", "|---|---|---|---|---|---|---|"]
    for name, m in s.get("models", {}).items():
        conv = f"{m['converged']}/{m['lunges']}" if "converged" in m else "–"
        bound = str(m.get("lunges_at_bound", "–"))
        nested = str(m.get("lunges_fixed_at_zero", "–"))
        lines.append(f"| {name} | {m['kind']} | {m['description']} | "
                     + ", ".join(f"`{p}`" for p in m["free_parameters"])
                     + f" | {conv} | {bound} | {nested} |")
    return lines


def _by_deployment(fits: list[dict[str, str]], predictions: list[dict[str, str]]
                   ) -> list[str]:
    deps = list(dict.fromkeys(r["deployment"] for r in fits))
    dep_of = {r["lunge"]: r["deployment"] for r in fits}
    models = list(dict.fromkeys(p["model"] for p in predictions))
    lines = ["| deployment | lunges | converged | at a bound | good | " + " | ".join(
        f"{m} in / fc / lodo (m/s)" for m in models) + " |",
        "|---|---|---|---|---|" + "---|" * len(models)]
    for d in deps:
        rows = [r for r in fits if r["deployment"] == d]
        ok = [r for r in rows if r["status"] == "converged"]
        cells = []
        for m in models:
            meds = []
            for scheme in ("in_sample", "forecast", "leave_one_deployment_out"):
                v = [_f(p["rms_m_s"]) for p in predictions if p["model"] == m
                     and p["scheme"] == scheme and dep_of.get(p["lunge"]) == d]
                meds.append(f"{np.median(v):.3f}" if v else "–")
            cells.append(" / ".join(meds))
        lines.append(f"| {d} | {len(rows)} | {len(ok)} | {sum(bool(r['at_bound']) for r in ok)}"
                     f" | {sum(r['fit_quality'] == 'good' for r in ok)} | " + " | ".join(cells)
                     + " |")
    return lines


def _timing_line(s: dict[str, Any]) -> str:
    """The fitted timing against the species' median (``timing.png``)."""
    p = s["parameters"]
    tau0 = s["template"]["mouth"]["time_scale"]
    t_close = s["fit_window"]["t_close_s"]
    tau = p.get("mouth.time_scale", {})
    sh = p.get("opening_shift_s", {})
    text = (f"- **Timing** (estimated per lunge, `timing.png`): mouth-open time median "
            f"{_q(tau) if not tau.get('n') else format(tau['median'] / tau0 * t_close, '.2f')} s "
            f"(IQR {tau.get('p25', float('nan')) / tau0 * t_close:.2f}–"
            f"{tau.get('p75', float('nan')) / tau0 * t_close:.2f} s; bounds "
            f"{tau['bounds'][0] / tau0 * t_close:.2f}–{tau['bounds'][1] / tau0 * t_close:.2f} s)"
            f" against the species' median {t_close:.2f} s; {tau.get('n_at_bound', 0)} at a "
            "bound." if tau.get("bounds") else "- **Timing**: mouth-open time fixed.")
    dec = s.get("deceleration_time_s") or {}
    if tau.get("bounds") and dec.get("n"):
        text += (f" The records' own deceleration time (opening to 90 % of the speed's fall, "
                 f"`deceleration_time_s`) has median {_q(dec, 'median', '.2f')} s (IQR "
                 f"{_q(dec, 'p25', '.2f')}–{_q(dec, 'p75', '.2f')} s); its rank correlation "
                 "with the fitted mouth-open time is "
                 f"{_fmt(dec.get('rank_correlation_with_time_scale'), '+.2f')} (a fitted time "
                 "that measured the mouth's closure would rise with it; – with too few "
                 "lunges).")
    if sh.get("bounds"):
        text += (f" Opening {_q(sh, 'median', '+.2f')} s after the rule's instant (median; "
                 f"IQR {_q(sh, 'p25', '+.2f')} … {_q(sh, 'p75', '+.2f')} s, bounds "
                 f"{sh['bounds'][0]:+.1f} … {sh['bounds'][1]:+.1f} s); "
                 f"{sh.get('n_at_bound', 0)} at a bound.")
    return text


def render(s: dict[str, Any], fits: list[dict[str, str]], residuals: list[dict[str, str]],
           profile: list[dict[str, Any]], predictions: list[dict[str, str]] | None = None
           ) -> str:
    """The report's Markdown (numbers from the folder's files and the profile)."""
    predictions = predictions or []
    t = s["template"]
    w = t["whale"]
    c = s["status_counts"]
    n = s["lunges"]
    ok = [r for r in fits if r["status"] == "converged"]
    closures = list(_closures(ok, s).values())
    rms = s["rms_m_s"]
    free = s["free_parameters"]
    rho = t["water"]["density_kg_m3"]
    t_close = s["fit_window"]["t_close_s"]
    t_max = t_close * _t_max_fraction(t)
    lines = [
        f"# The BLFm against {n} tagged blue-whale lunges",
        "",
        f"Generated by `lunge-ocp fit-records {s['problem_file']} {s['records']}"
        + "".join(f" --set '{o}'" for o in s.get("overrides", []))
        + (" --compare-optimal" if "_folder" in s and (Path(s["_folder"]) / "optimal.csv")
           .is_file() else "") + " --out "
        "<this folder>` and `lunge-ocp fit-report <this folder>"
        + (" --time-scales " + ",".join(f"{r['time_scale']:g}" for r in profile) if profile
           else "")
        + "`; every number below is read "
        "from `fits.csv`, `comparison.csv`, `predictions.csv`, `residuals.csv` and "
        "`summary.json` beside this file.",
        "",
        "## Which model predicts these lunges (`comparison.csv`)",
        "",
        *_comparison_table(s),
        "",
        best_out_of_sample(s.get("comparison", [])),
        "",
        "Schemes: " + "; ".join(f"`{k}`: {v}" for k, v in s.get("schemes", {}).items())
        + ". AIC = n ln(SSR/n) + 2k over the samples each scheme scores (k = 0 for "
        "leave-one-deployment-out, whose parameters are not fitted to the lunge). "
        "Figures: `comparison.png` (RMS per model and scheme), `residuals.png` (median "
        "residual against time since opening per model), `timing.png`, `parameters.png` "
        "(per deployment).",
        "",
        "### Models",
        "",
        *_models_section(s),
        "",
        "### By deployment (median RMS: in sample / forecast / leave one deployment out)",
        "",
        *_by_deployment(fits, predictions),
        "",
        f"- **Fit quality** ({s.get('fit_quality_rule', '')}): "
        f"{s.get('fit_quality', {}).get('good', 0)} good, "
        f"{s.get('fit_quality', {}).get('poor', 0)} poor of {c['converged']} converged lunges. "
        "`status` says only that the optimizer and the replay agree.",
        f"- **At a bound** (within 1e-6 of a bound of its box, `at_bound` in `fits.csv`): "
        f"{s.get('lunges_at_bound', 0)} of {c['converged']} converged lunges have at least one "
        f"such parameter; {s.get('lunges_at_assumed_bound', 0)} of them at a bound that is an "
        "assumption (not the parameter's physical floor): that estimate is censored by the "
        "bound and its standard error is not meaningful.",
        _starts_line(fits),
        f"- **Nested models** (`fixed_at_zero` in `fits.csv`): {s.get('lunges_fixed_at_zero', 0)}"
        f" of {c['converged']} converged lunges have a gain or drag coefficient estimated on "
        "its physical floor 0 (no wall push in that phase, or no shape drag): the same fit is "
        "the model with that parameter fixed at 0, whose AIC is lower by 2 per parameter, so "
        "the nested model is reported (`n_params` and the AIC count the parameter out; the "
        "other standard errors are the nested model's).",
        f"- **Fill**: `{s.get('fill', 'exact')}`; engulfed mass at closure median "
        f"{_q(s['capacity_fraction'], 'median', '.0%')} of the species' allometric capacity "
        f"(largest {_q(s['capacity_fraction'], 'p90', '.0%')} at the 90th percentile); a lunge "
        "over its capacity is `overfilled`, not `converged`.",
        f"- **Timing**: mouth-open time fixed at the species median "
        f"({s['fit_window']['t_close_s']:.2f} s) and opening by the rule "
        f"`{s['opening_rule'].get('name', 'speed_peak')}`"
        if "mouth.time_scale" not in free else
        _timing_line(s),
        f"- **Channels read**: {', '.join(s.get('records_channels', [])) or 'none optional'}"
        + (f"; not read: {', '.join(s['records_unknown_columns'])}"
           if s.get("records_unknown_columns") else "") + ".",
        "",
        "## What was fitted",
        "",
        f"- Whale: {w.get('species')} whale, {w.get('length_m')} m, "
        f"{w['mass_kg'] / 1000:.1f} t, L_fill = {w['fill_length_m']:.2f} m, mouth closure "
        f"{t_close:.2f} s after opening at the template's τ = {t['mouth']['time_scale']:.3g} "
        f"(end of opening {t_max:.2f} s)"
        + (f", each lunge's from its fitted τ (median {np.median(closures):.2f} s)"
           if "mouth.time_scale" in free and closures else "")
        + f"; all derived from the species and length (`lunge-ocp validate "
        f"{s['problem_file']} --explain`).",
        f"- Wall law `{t['wall_force']['law']}`; free parameters: "
        + ", ".join(f"`{p}`" for p in free)
        + f"; fill `{s.get('fill', 'exact')}` and no water leaving before closure (`Vw ≤ Vc`).",
        f"- Mouth opening: {s['opening_rule']['rule']} (search ±{s['opening_rule']['search_s']:g}"
        f" s, running mean {s['opening_rule']['smooth_s']:g} s). Fitted window: every sample "
        "from opening to the lunge's closure.",
        f"- A fit counts as `converged` only when Ipopt succeeded **and** the Euler–Cromer "
        f"replay of the estimates reaches closure with |ΔL(t_close)| ≤ "
        f"{s['replay_tolerances']['L_end_m']} m and |ΔVc|/Vc ≤ "
        f"{s['replay_tolerances']['Vc_rel']:.0%} at the samples' instants.",
        "",
        "## Fit statistics",
        "",
        f"- **{c['converged']} of {n} lunges converged with the replay confirmed** "
        + (", ".join(f"{v} {k}" for k, v in c.items() if v and k != "converged") or
           "(no other status)") + ".",
        f"- RMS residual over the fitted window: median **{_q(rms)} m/s** (quartiles "
        f"{_q(rms, 'p25')}–{_q(rms, 'p75')}, 90th percentile {_q(rms, 'p90')}); "
        f"{sum(_f(r['rms_m_s']) <= 0.1 for r in ok)} lunges below 0.10 m/s, "
        f"{sum(_f(r['rms_m_s']) > 0.2 for r in ok)} above 0.20 m/s, against the tag "
        f"speed's own scatter of a median {_record_scatter(residuals):.3f} m/s (RMS) about "
        "its 1-s running mean (below).",
        f"- Replay: largest |ΔL(t_close)| {max(abs(_f(r['replay_dL_m'])) for r in ok):.4f} m, "
        f"largest |ΔVc|/Vc {max(_f(r['replay_dVc_rel']) for r in ok):.2%}." if ok else "",
        f"- Time: {s['timing']['wall_s']:.1f} s for {n} lunges on {s['timing']['workers']} "
        f"{s['timing']['executor']} workers (the problem's model: median "
        f"{s['timing']['median_fit_s']:.2f} s of a worker's time a lunge, every start of "
        "every scheme and the covariance; the variants and the baselines come on top)"
        + _solver_share(s["timing"])
        + (f"; load average {s['timing']['load_average_1min']:.1f} on the machine at the end"
           if s["timing"].get("load_average_1min") is not None else "") + ".",
        "",
        "## What the BLFm explains, and what it does not",
        "",
    ]
    lines += _residual_section(residuals, ok, s, _t_max_fraction(t))
    lines += ["", "## Fitted parameters across lunges and whales", ""]
    paper = paper_run()  # read once: the parameter table and the comparison quote it
    lines += _parameter_table(s, free, paper)
    lines += ["", _identifiability(s, free, profile), ""]
    if profile:
        # The other estimates' medians beside the RMS: how they move with the held τ.
        others = [q for q in s["parameters"] if q != TIME_SCALE_PATH]
        lines += ["### Mouth time scale, profiled", "",
                  "Figure: `time_scale_profile.png` (the median RMS against τ, with the free "
                  "fit's and τ's bounds). The other columns are the medians of the other "
                  "estimates at each τ.", "",
                  "| mouth.time_scale | t_close (s) | lunges | converged | median RMS (m/s) | "
                  + " | ".join(f"`{q}`" for q in others) + " |",
                  "|---|---|---|---|---|" + "---|" * len(others)]
        ids = {r["lunge"] for r in profile[0].get("ids", [])}
        kept = [r for r in fits if r["lunge"] in ids and r["status"] == "converged"]
        same = [_f(r["rms_m_s"]) for r in kept]
        own = " | ".join(_fmt(_finite_median([_f(r.get(q)) for r in kept]), ".3g")
                         for q in others)
        fitted = _profile_medians(s, fits, profile)
        if same and fitted is not None:
            # The fit's own τ differs lunge by lunge: its median, and the median closure.
            tau0 = s["template"]["mouth"]["time_scale"]
            lines.append(f"| fitted per lunge (median {fitted['time_scale']:.3g}) | "
                         f"{s['fit_window']['t_close_s'] * fitted['time_scale'] / tau0:.2f} "
                         f"| {len(ids)} | {len(same)} | {fitted['median_rms_m_s']:.3f} | "
                         f"{own} |")
        elif same:
            lines.append(f"| {s['template']['mouth']['time_scale']:.3g} (this fit) | "
                         f"{s['fit_window']['t_close_s']:.2f} | {len(ids)} | {len(same)} | "
                         f"{float(np.median(same)):.3f} | {own} |")
        for p in profile:
            med = p.get("medians", {})
            lines.append(f"| {p['time_scale']:g} | {p['t_close_s']:.2f} | {p['lunges']} | "
                         f"{p['converged']} | {_fmt(p['median_rms_m_s'], '.3f')} | "
                         + " | ".join(_fmt(med.get(q), ".3g") for q in others) + " |")
        lines.append("")
    lines += ["## Against the paper's fin whale and the blue-whale energy budget", ""]
    lines += _comparison(s, ok, rho, paper)
    return "\n".join(x for x in lines if x is not None) + "\n"


def _fmt(v: Any, fmt: str) -> str:
    return "–" if v is None else format(v, fmt)


def _finite_median(values: list[float]) -> float | None:
    """The median of the finite values, None when there is none."""
    a = np.asarray(values, float)
    a = a[np.isfinite(a)]
    return float(np.median(a)) if a.size else None


def _t_max_fraction(t: dict[str, Any]) -> float:
    from_poly = t["mouth"].get("area_polynomial_m2")
    if not from_poly:
        return float("nan")
    p = np.polynomial.Polynomial(from_poly)
    crit = sorted(r.real for r in p.deriv().roots() if abs(r.imag) < 1e-9 and r.real > 0
                  and p.deriv(2)(r.real) < 0)
    zeros = sorted(r.real for r in p.roots() if abs(r.imag) < 1e-9 and r.real > crit[0])
    return crit[0] / zeros[0]


def _closures(ok: list[dict[str, str]], s: dict[str, Any]) -> dict[str, float]:
    """Per converged lunge: its mouth-closure instant (s after opening), from its fitted τ.

    The model's clock runs on ``t/τ`` (``mouth.time_scale``), so a lunge fitted at τ
    closes at ``t_close · τ / τ_template``; a template with τ fixed closes every lunge at
    the template's ``t_close``.
    """
    t_close = s["fit_window"]["t_close_s"]
    tau0 = s["template"]["mouth"]["time_scale"]
    out = {}
    for r in ok:
        tau = r.get("time_scale")
        out[r["lunge"]] = t_close * _f(tau) / tau0 if tau not in (None, "") else t_close
    return out


def _starts_line(fits: list[dict[str, str]]) -> str:
    """How many converged lunges' kept optimum more than one start reached
    (``starts_at_best``; a folder written before it was counted: nothing)."""
    ok = [r for r in fits if r["status"] == "converged" and r.get("starts_at_best")]
    if not ok:
        return ""
    starts = max(int(r["starts"]) for r in ok)
    several = sum(int(r["starts_at_best"]) > 1 for r in ok)
    return (f"- **Starts** (`starts_at_best` in `fits.csv`): the kept optimum was reached from "
            f"more than one of the {starts} starts in {several} of {len(ok)} converged lunges "
            f"and from one start only in {len(ok) - several}, where the other starts ended at "
            "other local optima (the fit is not convex in the timing; starts that agree are "
            "evidence, not proof, that the optimum is the lunge's best).")


def _solver_share(timing: dict[str, Any]) -> str:
    """Where the workers' time in the model fits went (a summary written before these were
    counted: nothing)."""
    if not timing.get("model_fit_s"):
        return ""
    return (f"; of the workers' {timing['model_fit_s']:.1f} s in model fits, "
            f"{timing['solver_s']:.1f} s ({timing['solver_s'] / timing['model_fit_s']:.0%}) "
            f"inside Ipopt over {timing['solves']:,} solves and "
            f"{timing['session_build_s']:.1f} s building NLP sessions")


def _record_scatter(residuals: list[dict[str, str]], width_s: float = 1.0) -> float:
    """Median over lunges of the tag speed's RMS deviation from its own running mean."""
    by: dict[str, list[tuple[float, float]]] = {}
    for r in residuals:
        by.setdefault(r["lunge"], []).append((_f(r["t_since_open_s"]), _f(r["speed_m_s"])))
    out = []
    for rows in by.values():
        a = np.array(sorted(rows))
        if a.shape[0] < 5:
            continue
        dt = float(np.median(np.diff(a[:, 0])))
        k = max(3, int(round(width_s / dt)) | 1)
        if a.shape[0] <= k:
            continue
        mean = np.convolve(a[:, 1], np.ones(k) / k, mode="valid")
        dev = a[k // 2: k // 2 + mean.size, 1] - mean
        out.append(float(np.sqrt(np.mean(dev ** 2))))
    return float(np.median(out)) if out else float("nan")


def _residual_section(residuals: list[dict[str, str]], ok: list[dict[str, str]],
                      s: dict[str, Any], frac: float) -> list[str]:
    """The residual pattern: by time since opening, and around each lunge's end of opening."""
    closures = _closures(ok, s)
    keep = [r for r in residuals if r["lunge"] in closures]
    t = np.array([_f(r["t_since_open_s"]) for r in keep])
    res = np.array([_f(r["residual_m_s"]) for r in keep])
    t_end = max(closures.values()) if closures else s["fit_window"]["t_close_s"]
    edges = np.linspace(0.0, t_end, 9)
    rows = ["| t since opening (s) | samples | median residual (m/s) | "
            "10th–90th percentile (m/s) |", "|---|---|---|---|"]
    peak = (0.0, 0.0, 0.0)
    for a, b in zip(edges[:-1], edges[1:]):
        sel = (t > a) & (t <= b) if a > 0 else (t >= a) & (t <= b)
        if not sel.any():
            continue
        m = float(np.median(res[sel]))
        lo, hi = np.percentile(res[sel], [10, 90])
        rows.append(f"| {a:.2f}–{b:.2f} | {int(sel.sum())} | {m:+.3f} | {lo:+.3f} … {hi:+.3f} |")
        if abs(m) > abs(peak[2]):
            peak = (a, b, m)
    vc0 = [_f(r["Vc_open_m_s"]) for r in ok]
    vc1 = [_f(r["Vc_end_m_s"]) for r in ok if r.get("Vc_end_m_s") not in (None, "")]
    # The parameters each lunge's fit estimates (the timing shift included when it is free).
    n_free = next((r["n_params"] for r in s.get("comparison", [])
                   if (r["model"], r["scheme"]) == ("blfm", "in_sample")),
                  len(s["free_parameters"]))
    text = [
        f"The model reproduces the deceleration of a lunge — from the speed at opening (median "
        f"{np.median(vc0):.2f} m/s) to a median {np.median(vc1) if vc1 else float('nan'):.2f} "
        f"m/s at closure — through the engulfed water's momentum and the wall force, with "
        f"{n_free} numbers per lunge. The residuals (tag − fit, `residuals.png`), by time since "
        "opening:",
        "",
        *rows,
        "",
        f"- The largest median residual by time since opening is {peak[2]:+.3f} m/s, between "
        f"{peak[0]:.2f} and {peak[1]:.2f} s.",
    ]
    if np.isfinite(frac) and closures:
        t_max = np.array([frac * closures[r["lunge"]] for r in keep])
        near = np.abs(t - t_max) <= END_OF_OPENING_WINDOW_S
        if near.any() and (~near).any():
            a_near = float(np.median(np.abs(res[near])))
            a_away = float(np.median(np.abs(res[~near])))
            verdict = ("larger there than elsewhere: the switch of the drag area from "
                       "CD2·Ac(t) to CD34·Amax (eq. 3.5 → 3.6) leaves a mark the tag speed "
                       "does not share" if a_near > END_OF_OPENING_FACTOR * a_away else
                       "not larger there than elsewhere (by the rule: more than "
                       f"{END_OF_OPENING_FACTOR:g}× the median elsewhere): the switch of the "
                       "drag area (eq. 3.5 → 3.6) leaves no mark in these residuals")
            text.append(
                f"- Within ±{END_OF_OPENING_WINDOW_S:g} s of each lunge's own end of opening "
                f"({frac:.0%} of its mouth-open time) the median residual is "
                f"{float(np.median(res[near])):+.3f} m/s (median |residual| {a_near:.3f} m/s, "
                f"{int(near.sum())} samples) against {float(np.median(res[~near])):+.3f} m/s "
                f"elsewhere (median |residual| {a_away:.3f} m/s): {verdict}.")
    worst = sorted(ok, key=lambda r: -_f(r["rms_m_s"]))[:5]
    drop = _drop_times(residuals)
    if worst and drop:
        med_all = float(np.median(list(drop.values())))
        worst_drops = [drop[r["lunge"]] for r in worst if r["lunge"] in drop]
        med_worst = float(np.median(worst_drops)) if worst_drops else float("nan")
        later = np.isfinite(med_worst) and med_worst > med_all
        text.append(
            "- The lunges fitted worst: " + ", ".join(
                f"{r['lunge']} {_f(r['rms_m_s']):.2f} m/s ("
                + (f"speed {DROP_M_S:g} m/s below its opening value after "
                   f"{drop[r['lunge']]:.1f} s" if r["lunge"] in drop else
                   f"never {DROP_M_S:g} m/s below its opening value in the window") + ")"
                for r in worst)
            + f". Over all lunges the speed is {DROP_M_S:g} m/s below its opening value after a "
            f"median {med_all:.1f} s; "
            + ("these decelerate later (median "
               f"{med_worst:.1f} s): the speed stays near its peak after the point the rule "
               "calls opening (`fits_grid.png`)." if later else
               f"these do not decelerate later (median {med_worst:.1f} s)."))
    scatter = _record_scatter(residuals)
    text.append(f"- The tag speed scatters by a median {scatter:.3f} m/s (RMS) about its own "
                "1-s running mean over the fitted window: residuals well above that measure the "
                "model, not the tag.")
    return text


def _drop_times(residuals: list[dict[str, str]], drop: float = DROP_M_S) -> dict[str, float]:
    """Per lunge: time after opening when the tag speed is ``drop`` m/s below its first sample."""
    by: dict[str, list[tuple[float, float]]] = {}
    for r in residuals:
        by.setdefault(r["lunge"], []).append((_f(r["t_since_open_s"]), _f(r["speed_m_s"])))
    out = {}
    for lunge, rows in by.items():
        a = np.array(rows)
        below = np.nonzero(a[:, 1] <= a[0, 1] - drop)[0]
        if below.size:
            out[lunge] = float(a[below[0], 0])
    return out


def _parameter_table(s: dict[str, Any], free: list[str], paper: dict[str, Any]
                     ) -> list[str]:
    deps = list(s["parameters"][free[0]]["by_deployment"]) if free else []
    head = "| parameter | all lunges: median (IQR) | median SE | " + " | ".join(
        f"{d}: median (n)" for d in deps) + " | paper's run 1040 |"
    head = head.replace(" | paper's run 1040 |", " | at a bound | paper's run 1040 |")
    lines = [head, "|" + "---|" * (5 + len(deps))]
    for p in free:
        st = s["parameters"][p]
        by = st["by_deployment"]
        ref = paper.get(p)
        lines.append(
            f"| `{p}` | {_q(st)} ({_q(st, 'p25')}–{_q(st, 'p75')}) | {_fmt(st['median_se'], '.2g')}"
            " | " + " | ".join(f"{_q(by[d])} ({by[d]['n']})" for d in deps)
            + f" | {st.get('n_at_bound', 0)}"
            + (f" ({st['n_fixed_at_zero']} at 0: nested)" if st.get("n_fixed_at_zero") else "")
            + f" | {ref if ref is not None else '–'} |")
    corr = s.get("parameter_correlation_across_lunges")
    if corr:
        lines += ["", "Correlation of the estimates across lunges: " + "; ".join(
            f"{free[i]} / {free[j]} "
            + (f"{corr[i][j]:+.2f}" if corr[i][j] is not None
               else "– (one is equal on every lunge)")
            for i in range(len(free)) for j in range(i + 1, len(free))) + "."]
    return lines


def _identifiability(s: dict[str, Any], free: list[str], profile: list[dict[str, Any]]) -> str:
    fill = s.get("fill", "exact")
    text = (
        "**Identifiability from one speed trace.** "
        + ("With the cavity full at closure (fill `exact`), the wall gains of the two phases "
           "are tied by one equation, so the speed trace fixes how the wall force is shared "
           "between opening and closing and, with CD2, how the deceleration is split between "
           "the shape drag on the opening mouth and the wall. " if fill == "exact" else
           f"The fill is `{fill}`: the engulfed volume is not fixed, so the wall gains are "
           "tied only by the speed trace. ")
        + "Where an estimate is interior its standard error is small against the spread "
        "between lunges (the errors are rescaled by the residual variance and are lower "
        "bounds: 10 Hz residuals are correlated); an estimate at a bound (column above) has "
        "no standard error. " + _tradeoff(s, free) + _bound_note(s, free)
        + _variant_note(s)
    )
    rows = [p for p in profile if p["median_rms_m_s"] is not None]
    if rows:
        best = min(rows, key=lambda p: p["median_rms_m_s"])
        worst = max(rows, key=lambda p: p["median_rms_m_s"])
        tau = s["template"]["mouth"]["time_scale"]
        at_tau = next((p for p in rows if abs(p["time_scale"] - tau) <= 1e-3 * tau), None)
        failed = [p for p in profile if p["converged"] < p["lunges"]]
        text += (
            (" **How the data fix τ**: held at each value of the profile"
             if "mouth.time_scale" in free else
             f" `mouth.time_scale` is fixed in this fit (τ = {tau:.3g}, closure "
             f"{s['fit_window']['t_close_s']:.2f} s); held at each value of the profile")
            + f" (table below, the same {rows[0]['lunges']} lunges, the other parameters "
            f"fitted again), the median RMS runs from {best['median_rms_m_s']:.3f} m/s at "
            f"τ = {best['time_scale']:g} (closure {best['t_close_s']:.2f} s) to "
            f"{worst['median_rms_m_s']:.3f} m/s at τ = {worst['time_scale']:g} (closure "
            f"{worst['t_close_s']:.2f} s)"
            + (f"; at the template's τ = {tau:.3g} it is "
               f"{at_tau['median_rms_m_s']:.3f} m/s" if at_tau else "")
            + ("; not every fit converged at τ = "
               + ", ".join(f"{p['time_scale']:g} ({p['converged']} of {p['lunges']})"
                           for p in failed) if failed else "")
            + ". Each RMS is over that τ's own window (opening to its closure): a shorter "
            "window leaves out the end of the deceleration, so a lower RMS at a shorter τ "
            "is not by itself a better account of the whole lunge."
            + _beyond_bounds(s, profile))
    return text


def _beyond_bounds(s: dict[str, Any], profile: list[dict[str, Any]]) -> str:
    """What the profile finds outside a free τ's box: is the estimate censored by a bound?

    For each held τ outside the box, against the profile's row at the nearer bound (when
    the profile has one): the median RMS, and of the lunges converged at both how many fit
    better outside (a bound that censors a better fit shows as most of them)."""
    box = (s.get("parameters", {}).get(TIME_SCALE_PATH) or {}).get("bounds")
    if not box:
        return ""
    lo, hi = (float(b) for b in box)
    parts = []
    for p in profile:
        tau = p["time_scale"]
        if lo * (1 - 1e-6) <= tau <= hi * (1 + 1e-6):
            continue
        bound = lo if tau < lo else hi
        ref = next((q for q in profile if abs(q["time_scale"] - bound) <= 1e-3 * bound), None)
        fails = {k: v for k, v in p.get("status_counts", {}).items() if k != "converged" and v}
        text = (f"at τ = {tau:g} (closure {p['t_close_s']:.2f} s), {p['converged']} of "
                f"{p['lunges']} converge" + (" (" + ", ".join(f"{v} `{k}`" for k, v in
                                                            sorted(fails.items())) + ")"
                                             if fails else ""))
        if p["median_rms_m_s"] is not None:
            text += f", median RMS {p['median_rms_m_s']:.3f} m/s"
        if ref is not None and ref["median_rms_m_s"] is not None:
            text += f" against {ref['median_rms_m_s']:.3f} m/s at the bound τ = {bound:g}"
            mine = {r["lunge"]: r for r in p.get("ids", [])}
            both = [(mine[r["lunge"]]["rms_m_s"], r["rms_m_s"]) for r in ref.get("ids", [])
                    if r.get("status") == "converged" and r["lunge"] in mine
                    and mine[r["lunge"]].get("status") == "converged"]
            if both:
                better = sum(a < b for a, b in both)
                text += (f"; of the {len(both)} lunges converged at both, {better} have a "
                         "lower RMS there (over their own window) than at the bound")
        parts.append(text)
    if not parts:
        return ""
    return (f" Outside τ's box ({lo:g}–{hi:g}, the range the per-lunge fits search): "
            + "; ".join(parts) + ".")


def _tradeoff(s: dict[str, Any], free: list[str]) -> str:
    """The strongest correlation of the estimates across lunges, in words."""
    corr = s.get("parameter_correlation_across_lunges")
    if not corr or len(free) < 2:
        return ""
    pairs = [(abs(corr[i][j]), corr[i][j], free[i], free[j]) for i in range(len(free))
             for j in range(i + 1, len(free)) if corr[i][j] is not None]
    if not pairs:
        return ""
    _a, r, p, q = max(pairs)
    return (f"The estimates most correlated across lunges are `{p}` and `{q}` "
            f"({r:+.2f}: they {'trade off' if r < 0 else 'move together'}). ")


def _variant_note(s: dict[str, Any]) -> str:
    """The variants fitted beside the model: convergence, bounds and in-sample RMS."""
    rms = {(r["model"], r["scheme"]): r["median_rms_m_s"] for r in s.get("comparison", [])}
    parts = []
    for name, m in s.get("models", {}).items():
        if m.get("kind") != "variant":
            continue
        parts.append(f"`{name}` ({m['description']}): {m.get('converged', 0)}/{m['lunges']} "
                     f"converged, {m.get('lunges_at_bound', 0)} with a parameter at a bound, "
                     f"in-sample median RMS {_fmt(rms.get((name, 'in_sample')), '.3f')} m/s "
                     f"against the BLFm's {_fmt(rms.get(('blfm', 'in_sample')), '.3f')}")
    return (" Variants on the same samples: " + "; ".join(parts) + ".") if parts else ""


def _bound_note(s: dict[str, Any], free: list[str]) -> str:
    parts = []
    for p in free:
        st = s["parameters"][p]
        n, n0 = st.get("n_at_bound", 0), st.get("n_fixed_at_zero", 0)
        if n:
            parts.append(f"`{p}` is at a bound in {n} lunges"
                         + (f" ({n0} of them at 0: the nested model)" if n0 else ""))
    n_se = max((s["parameters"][p].get("n_without_se", 0) for p in free), default=0)
    text = ("; ".join(parts) if parts else "every estimate is interior")
    return text + (f"; {n_se} lunges have no standard error of a parameter (on its bound, or "
                   "a singular curvature)." if n_se else ".")


def _comparison(s: dict[str, Any], ok: list[dict[str, str]], rho: float,
                ref: dict[str, Any]) -> list[str]:
    mw = s["Mw_end_kg"]
    wk = s["work_J"]
    mass = s["template"]["whale"]["mass_kg"]
    vol = mw.get("median", float("nan")) / rho
    drag = wk["work_drag_total_J"].get("median", float("nan"))
    cap = s["capacity_fraction"].get("median", float("nan"))
    vopen = np.median([_f(r["Vc_open_m_s"]) for r in ok]) if ok else float("nan")
    paper_specific = ref["work_drag_total_J"] / ref["whale.mass_kg"]
    w = s["template"]["whale"]
    more = drag / mass > paper_specific
    return [
        f"- **Engulfed water**: median {mw.get('median', float('nan')) / 1000:.1f} t "
        f"({vol:.0f} m³) at closure, {cap:.0%} of the engulfment capacity that "
        f"Kahane-Rapport & Goldbogen (2018) give for a {w.get('length_m')} m "
        f"{w.get('species')} whale; "
        f"{GOLDBOGEN_2011['source']} — the BLFm's cavity (L_fill of slugs of area ≤ Amax) "
        f"holds {vol / GOLDBOGEN_2011['volume_m3']:.0%} of that volume: the derived cavity "
        "(mouth area scaled from the fin whale with the mandible, L_fill from the ventral "
        "grooves) is smaller than that estimate's.",
        f"- **Work per lunge**: shape drag + engulfment drag median {drag / 1000:.0f} kJ "
        f"(engulfment {_q(wk['work_engulfment_J']) } J, shape {_q(wk['work_shape_drag_J'])} J; "
        f"thrust while opening {_q(wk['work_thrust_J'])} J), against ≈ "
        f"{GOLDBOGEN_2011['work_J'] / 1000:.0f} kJ in Goldbogen et al. (2011): "
        f"{drag / GOLDBOGEN_2011['work_J']:.0%} of it, consistent with the smaller engulfed "
        "volume (work scales with the mass accelerated).",
        f"- **Mass-specific**: {drag / mass:.2f} J/kg of whale (median opening speed "
        f"{vopen:.2f} m/s) against {paper_specific:.2f} J/kg for the paper's fin whale in "
        f"run 1040 ({ref['whale.mass_kg'] / 1000:g} t, {ref['initial.speed_m_s']:g} m/s, "
        f"{ref['work_drag_total_J'] / 1000:g} kJ): "
        + ("the fitted whale pays more per kg, the direction Potvin et al. (2012, PLoS ONE "
           "7:e44854) report for larger rorquals." if more else
           "the fitted whale pays less per kg."),
        f"- **Drag coefficients and gains**: the paper's CD2 = {ref['drag.CD2']:g} against a "
        f"fitted median of {_median(s, 'drag.CD2')}; run 1040's shove gains "
        f"{ref['wall_force.opening_gain']:g} / {ref['wall_force.closing_gain']:g} s⁻² (half "
        f"circle, opening / closing) against fitted medians "
        f"{_median(s, 'wall_force.opening_gain')} / "
        f"{_median(s, 'wall_force.closing_gain')} s⁻².",
    ]


def _median(s: dict[str, Any], p: str) -> str:
    m = s["parameters"].get(p, {}).get("median")
    return "– (not fitted)" if m is None else f"{m:.3g}"
