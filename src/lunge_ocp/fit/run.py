"""``lunge-ocp fit-records``: every lunge fitted by every model, validated, written.

The template problem is loaded (and checked) once.  Each lunge's window
(opening by the configured rule, to closure) is fitted by the problem's
BLFm (``blfm``), by each variant of its ``fit:`` section and by each
baseline (:mod:`.baselines`), under the three schemes of
:data:`~.results.SCHEMES`.  The BLFm fits run on an executor of
:mod:`lunge_ocp.sweep.executors` (serial, local processes or Dask), each task
one (model, lunge); results come back in the file's order.  A lunge that
cannot be fitted is a row with its status and reason; the run goes on.  The
output folder is written completely or not at all.
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..inputs.output import atomic_directory, jsonable, write_json
from ..ocp.declaration import OcpProblem
from ..sweep.executors import make_executor, map_with_progress
from .baselines import BASELINES, fit_baseline
from .config import BLFM, FitConfig, load_template
from .lunge import (
    FIT_STATUSES,
    FORECAST_FRACTION,
    SHIFT_PATH,
    TIME_SCALE_PATH,
    FitSetup,
    fit_lunge,
)
from .nested import BOUND_TOL, fixed_at_zero, on_bound
from .opening import OPENING_RULES, find_opening
from .predict import predict_speeds, replay_fits
from .results import SCHEMES, ModelFit, Prediction, Window
from .tag_records import OPTIONAL_CHANNELS, RecordsFile, read_records_file, select_lunges
from .timing_spread import deceleration_time, rank_correlation

__all__ = ["FitRun", "fit_records", "write_fit_folder", "load_template", "make_window",
           "COMPARISON_COLUMNS", "BOUND_TOL"]

COMPARISON_COLUMNS = ("model", "scheme", "lunges", "n_params", "median_rms_m_s", "p25_rms_m_s",
                      "p75_rms_m_s", "median_aic")


def make_window(lunge: Any, config: FitConfig, t_close: float) -> Window:
    """The lunge's samples from opening (by ``config.rule``) to closure ``t_close``."""
    found = find_opening(lunge.t, lunge.speed, config.search_s, config.smooth_s,
                         rule=config.rule)
    empty = np.zeros(0)
    if found is None:
        return Window(lunge.id, lunge.deployment, math.nan, math.nan, empty, empty, empty, empty,
                      config.rule, status="no_opening",
                      reason=f"no sample within ±{config.search_s:g} s of the labelled time")
    t_open, v0 = found
    rel = lunge.t - t_open
    inside = (rel > 1e-9) & (rel <= t_close + 1e-9)
    at = {c: lunge.channel_at(c, t_open) for c in OPTIONAL_CHANNELS if c in lunge.channels}
    return Window(lunge.id, lunge.deployment, t_open, v0, rel[inside], lunge.speed[inside],
                  rel, lunge.speed, config.rule, at)


@dataclass
class FitRun:
    """The fits of one records file: every model, every scheme."""

    config: FitConfig
    setups: list[FitSetup]
    problem: OcpProblem  # the validated template (the blfm model)
    records: RecordsFile
    windows: list[Window]
    fits: dict[str, list[ModelFit]]  # BLFm models, per lunge in the file's order
    predictions: list[Prediction]
    wall_s: float
    executor: str
    workers: int
    overrides: tuple[str, ...] = ()

    @property
    def setup(self) -> FitSetup:
        return self.setups[0]

    @property
    def models(self) -> list[str]:
        return [s.model for s in self.setups] + list(self.config.baselines)

    def n_params(self, model: str) -> int:
        for s in self.setups:
            if s.model == model:
                return s.n_params
        return BASELINES[model].n_params

    def prediction(self, lunge: str, model: str, scheme: str) -> Prediction | None:
        return self._index.get((lunge, model, scheme))

    @property
    def _index(self) -> dict[tuple[str, str, str], Prediction]:
        if not hasattr(self, "_idx"):
            self._idx = {(p.lunge, p.model, p.scheme): p for p in self.predictions}
        return self._idx

    # -- fits.csv ----------------------------------------------------------

    def at_bound(self, fit: ModelFit, setup: FitSetup) -> list[str]:
        """The free parameters within :data:`BOUND_TOL` of a bound of their box (in-sample
        fit), every bound counted: those on their physical floor too (:meth:`fixed_at_zero`
        says which, the nested model reported for them)."""
        s = fit.in_sample
        if s is None:
            return []
        return [path for path, v in s.values.items()
                if any(on_bound(v, b) for b in setup.bounds[path])]

    def at_assumed_bound(self, fit: ModelFit, setup: FitSetup) -> list[str]:
        """:meth:`at_bound` but for the parameters on their physical floor: the estimates an
        assumed bound stops (their value is censored, not a nested model)."""
        nested = set(self.fixed_at_zero(fit, setup))
        return [p for p in self.at_bound(fit, setup) if p not in nested]

    def fixed_at_zero(self, fit: ModelFit, setup: FitSetup) -> list[str]:
        """The parameters of the nested model AIC selects: estimated on their physical floor
        (:func:`lunge_ocp.fit.nested.fixed_at_zero`; in-sample fit)."""
        s = fit.in_sample
        return fixed_at_zero(s.values, setup.bounds) if s is not None else []

    def quality(self, lunge: str, model: str = BLFM) -> tuple[str, float | None]:
        """``(fit_quality, best baseline RMS)`` of a lunge's in-sample fit (report states it)."""
        own = self.prediction(lunge, model, "in_sample")
        base = [p.rms_m_s for b in self.config.baselines
                if (p := self.prediction(lunge, b, "in_sample")) is not None]
        if own is None or not base:
            return "", min(base) if base else None
        best = min(base)
        return ("good" if own.rms_m_s <= self.config.quality_factor * best else "poor"), best

    def columns(self) -> list[str]:
        free = [c for p in self.setup.free if p not in (TIME_SCALE_PATH, SHIFT_PATH)
                for c in (p, f"{p}_se")]
        chans = [f"{c}_at_open" for c in OPTIONAL_CHANNELS if c in self.records.channels]
        others = [f"rms_{m}_m_s" for m in self.models if m != BLFM]
        return ["lunge", "deployment", "status", "fit_quality", "rms_m_s", "best_baseline_rms_m_s",
                "at_bound", "fixed_at_zero", "n_params", "opening_rule", "t_open_s",
                "Vc_open_m_s", "time_scale",
                "time_scale_se", "opening_shift_s", "opening_shift_s_se",
                "deceleration_time_s", *free, "fill",
                "n_samples", "L_end_m", "Mw_end_kg", "capacity_kg", "capacity_fraction",
                "Vc_end_m_s", *chans, *others, "forecast_rms_m_s", "work_thrust_J",
                "work_engulfment_J", "work_shape_drag_J", "work_drag_total_J",
                "replay_termination", "replay_dL_m", "replay_dVc_rel", "attempts", "starts",
                "starts_at_best", "iterations",
                "wall_s", "reason"]

    def row(self, i: int) -> dict[str, Any]:
        """Row ``i`` of fits.csv (the ``blfm`` fit of lunge ``i`` and its comparison)."""
        w, fit = self.windows[i], self.fits[BLFM][i]
        s = fit.in_sample
        assert s is not None
        quality, best = self.quality(w.lunge) if s.converged else ("", None)
        fc = self.prediction(w.lunge, BLFM, "forecast")
        row: dict[str, Any] = {
            "lunge": w.lunge, "deployment": w.deployment, "status": s.status,
            "fit_quality": quality, "rms_m_s": s.rms_m_s, "best_baseline_rms_m_s": best,
            "at_bound": ";".join(self.at_bound(fit, self.setup)),
            "fixed_at_zero": ";".join(self.fixed_at_zero(fit, self.setup)),
            "n_params": self.setup.n_params - len(self.fixed_at_zero(fit, self.setup)),
            "opening_rule": w.rule,
            "t_open_s": w.t_open_s, "Vc_open_m_s": w.v0,
            "time_scale": s.values.get(TIME_SCALE_PATH, self.setup.time_scale),
            "time_scale_se": s.std_errors.get(TIME_SCALE_PATH),
            # The fitted opening after the rule's (the OCP's shift is model − record time).
            "opening_shift_s": -s.values.get(SHIFT_PATH, 0.0) + 0.0,
            "opening_shift_s_se": s.std_errors.get(SHIFT_PATH),
            # Model-free: the record's own time to 90 % of its fall (fit.timing_spread).
            "deceleration_time_s": (deceleration_time(w.t_trace, w.v_trace, w.v0,
                                                      self.config.smooth_s)
                                    if not w.status else None),
            "fill": self.setup.fill, "n_samples": s.n_samples, "L_end_m": s.L_end_m,
            "Mw_end_kg": s.Mw_end_kg, "capacity_kg": s.capacity_kg,
            "capacity_fraction": s.capacity_fraction, "Vc_end_m_s": s.Vc_end_m_s,
            "forecast_rms_m_s": fc.rms_m_s if fc else None,
            "work_thrust_J": s.work_thrust_J, "work_engulfment_J": s.work_engulfment_J,
            "work_shape_drag_J": s.work_shape_drag_J, "work_drag_total_J": s.work_drag_total_J,
            "replay_termination": s.replay_termination, "replay_dL_m": s.replay_dL_m,
            "replay_dVc_rel": s.replay_dVc_rel, "attempts": s.attempts,
            "starts": s.starts, "starts_at_best": s.starts_at_best,
            "iterations": s.iterations, "wall_s": fit.wall_s, "reason": s.reason}
        for p in self.setup.free:
            row[p], row[f"{p}_se"] = s.values.get(p), s.std_errors.get(p)
        for c, v in w.at_opening.items():
            row[f"{c}_at_open"] = v
        for m in self.models:
            if m != BLFM:
                p = self.prediction(w.lunge, m, "in_sample")
                row[f"rms_{m}_m_s"] = p.rms_m_s if p else None
        return row

    @property
    def rows(self) -> list[dict[str, Any]]:
        return [self.row(i) for i in range(len(self.windows))]

    # -- comparison.csv ------------------------------------------------------

    def comparison(self) -> list[dict[str, Any]]:
        """One row per (model, scheme): :data:`COMPARISON_COLUMNS`."""
        out = []
        for m in self.models:
            for scheme in SCHEMES:
                ps = [p for p in self.predictions if p.model == m and p.scheme == scheme]
                if not ps:
                    continue
                rms = np.array([p.rms_m_s for p in ps])
                q = np.percentile(rms, [25, 50, 75])
                out.append({"model": m, "scheme": scheme, "lunges": len(ps),
                            # the full model's count (a nested fit of a lunge counts fewer)
                            "n_params": max(p.n_params for p in ps),
                            "median_rms_m_s": float(q[1]),
                            "p25_rms_m_s": float(q[0]), "p75_rms_m_s": float(q[2]),
                            "median_aic": float(np.median([p.aic for p in ps]))})
        return out

    def solver_timing(self) -> dict[str, Any]:
        """Where the model fits' time went, summed over every model, scheme and start (each
        worker's own wall time): ``solves`` Ipopt runs, ``solver_s`` inside Ipopt,
        ``session_build_s`` building NLP sessions, ``model_fit_s`` the fits in all (the rest:
        the guesses' simulations, the start scan, the standard errors, Python)."""
        schemes = [sf for fits in self.fits.values() for f in fits
                   for sf in (f.in_sample, f.forecast) if sf is not None]
        return {"solves": int(sum(sf.attempts for sf in schemes)),
                "solver_s": float(sum(sf.solver_s for sf in schemes)),
                "session_build_s": float(sum(sf.build_s for sf in schemes)),
                "model_fit_s": float(sum(f.wall_s for fits in self.fits.values()
                                         for f in fits))}

    def summary(self) -> dict[str, Any]:
        """summary.json: status counts, per-model statistics, parameters, comparison."""
        rows = self.rows
        counts = {s: sum(r["status"] == s for r in rows) for s in FIT_STATUSES}
        ok = [r for r in rows if r["status"] == "converged"]
        params: dict[str, Any] = {}
        bounds = dict(self.setup.bounds)
        if self.setup.shift_bounds is not None:  # reported as the opening after the rule's
            lo, hi = self.setup.shift_bounds
            bounds[SHIFT_PATH] = (-hi, -lo)
        for path in bounds:
            vals = np.array([r.get(path) for r in ok], float)
            ses = np.array([r[f"{path}_se"] for r in ok if r.get(f"{path}_se") is not None])
            params[path] = _stats(vals) | {
                "median_se": float(np.median(ses)) if ses.size else None,
                "bounds": list(bounds[path]),
                "n_at_bound": sum(path in r["at_bound"].split(";") for r in ok),
                "n_fixed_at_zero": sum(path in r["fixed_at_zero"].split(";") for r in ok),
                "n_without_se": sum(r.get(f"{path}_se") is None for r in ok),
                "by_deployment": {d: _stats(np.array([r[path] for r in ok
                                                      if r["deployment"] == d], float))
                                  for d in dict.fromkeys(r["deployment"] for r in ok)}}
        corr = None
        if len(ok) > 2 and self.setup.n_params > 1:
            m = np.array([[r[p] for p in self.setup.free] for r in ok], float)
            # A parameter equal on every lunge (held, or on one bound everywhere) has no
            # correlation: None, not NaN and numpy's warning.
            with np.errstate(invalid="ignore", divide="ignore"):
                c = np.corrcoef(m.T)
            corr = [[float(x) if np.isfinite(x) else None for x in row] for row in c]
        models = {}
        for s in self.setups:
            fits = self.fits[s.model]
            n_ok = sum(f.status == "converged" for f in fits)
            n_bound = sum(bool(self.at_bound(f, s)) for f in fits if f.status == "converged")
            n_nested = sum(bool(self.fixed_at_zero(f, s)) for f in fits
                           if f.status == "converged")
            n_assumed = sum(bool(self.at_assumed_bound(f, s)) for f in fits
                            if f.status == "converged")
            models[s.model] = {"kind": "blfm" if s.model == "blfm" else "variant",
                               "description": s.description,
                               "free_parameters": list(s.free), "fill": s.fill,
                               "converged": n_ok, "lunges": len(fits),
                               "lunges_at_bound": n_bound,
                               "lunges_fixed_at_zero": n_nested,
                               "lunges_at_assumed_bound": n_assumed,
                               "wall_law": s.raw["wall_force"]["law"]}
        for b in self.config.baselines:
            models[b] = {"kind": "baseline", "description": BASELINES[b].description,
                         "free_parameters": list(BASELINES[b].params)}
        return {
            "problem": self.problem.name,
            "problem_file": self.setup.source,
            "overrides": list(self.overrides),
            "records": self.records.path,
            "records_channels": list(self.records.channels),
            "records_unknown_columns": list(self.records.unknown_columns),
            "lunges": len(rows),
            "status_counts": counts,
            "converged_fraction": counts["converged"] / max(len(rows), 1),
            "fit_quality": {q: sum(r["fit_quality"] == q for r in ok) for q in ("good", "poor")},
            "fit_quality_rule": (f"good when the in-sample RMS of blfm is at most "
                                 f"{self.config.quality_factor:g} × that of the best baseline "
                                 f"({', '.join(self.config.baselines)}) on the same samples"),
            "lunges_at_bound": sum(bool(r["at_bound"]) for r in ok),
            "lunges_fixed_at_zero": sum(bool(r["fixed_at_zero"]) for r in ok),
            "lunges_at_assumed_bound": sum(
                bool(set(filter(None, r["at_bound"].split(";")))
                     - set(filter(None, r["fixed_at_zero"].split(";")))) for r in ok),
            "rms_m_s": _stats(np.array([r["rms_m_s"] for r in ok], float)),
            "free_parameters": list(self.setup.free),
            "fill": self.setup.fill,
            "parameters": params,
            # The records' own deceleration time beside the fitted mouth-open time: a fitted
            # time that measured the mouth's closure would rise with it.
            "deceleration_time_s": _stats(np.array(
                [r["deceleration_time_s"] for r in ok if r["deceleration_time_s"] is not None],
                float)) | {"rank_correlation_with_time_scale": rank_correlation(
                    np.array([r["deceleration_time_s"] if r["deceleration_time_s"] is not None
                              else np.nan for r in ok], float),
                    np.array([r["time_scale"] for r in ok], float))},
            "parameter_correlation_across_lunges": corr,
            "models": models,
            "schemes": SCHEMES,
            "forecast_fraction": FORECAST_FRACTION,
            "comparison": self.comparison(),
            "work_J": {k: _stats(np.array([r[k] for r in ok if r.get(k) is not None], float))
                       for k in ("work_thrust_J", "work_engulfment_J", "work_shape_drag_J",
                                 "work_drag_total_J")},
            "Mw_end_kg": _stats(np.array([r["Mw_end_kg"] for r in ok], float)),
            "capacity_fraction": _stats(np.array([r["capacity_fraction"] for r in ok
                                                  if r.get("capacity_fraction") is not None])),
            "opening_rule": {"rule": OPENING_RULES[self.config.rule].description,
                             "name": self.config.rule, "search_s": self.config.search_s,
                             "smooth_s": self.config.smooth_s},
            "fit_window": {"from": "mouth opening", "to": "mouth closure (the model's t_close)",
                           "t_close_s": self.setup.t_close_s},
            "replay_tolerances": {
                "L_end_m": self.problem.ocp.solver.tolerances.replay_L_m,
                "Vc_rel": self.problem.ocp.solver.tolerances.replay_Vc_rel},
            "timing": {"wall_s": self.wall_s, "executor": self.executor, "workers": self.workers,
                       "load_average_1min": os.getloadavg()[0] if hasattr(os, "getloadavg")
                       else None,
                       "lunges_per_s": len(rows) / self.wall_s if self.wall_s > 0 else None,
                       "median_fit_s": float(np.median([f.wall_s for f in self.fits[BLFM]])),
                       **self.solver_timing()},
            "template": self.problem.resolved(),
        }


def _stats(a: np.ndarray) -> dict[str, Any]:
    a = np.asarray(a, float)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return {"n": 0}
    q = np.percentile(a, [10, 25, 50, 75, 90])
    return {"n": int(a.size), "mean": float(a.mean()), "sd": float(a.std(ddof=1)) if a.size > 1
            else 0.0, "p10": q[0], "p25": q[1], "median": q[2], "p75": q[3], "p90": q[4]}


# -- predictions ------------------------------------------------------------

def _others(windows: Sequence[Window], w: Window) -> list[Window]:
    """The lunges ``w`` may learn from: other deployments' (other lunges' with only one)."""
    other = [x for x in windows if x.deployment != w.deployment and not x.status]
    return other or [x for x in windows if x.lunge != w.lunge and not x.status]


def blfm_predictions(setup: FitSetup, windows: Sequence[Window], fits: Sequence[ModelFit]
                     ) -> list[Prediction]:
    """The three schemes' predictions of one BLFm model (forecast and LODO simulated)."""
    out = []
    t_fc = FORECAST_FRACTION * setup.t_close_s
    fc_in, fc_t, fc_w = [], [], []
    for w, f in zip(windows, fits):
        s = f.in_sample
        if s is not None and s.converged:
            k = setup.n_params - len(fixed_at_zero(s.values, setup.bounds))  # the nested model's
            out.append(Prediction(w.lunge, w.deployment, setup.model, "in_sample",
                                  k, s.t, s.measured, s.fitted, dict(s.values)))
        g = f.forecast
        if g is not None and g.status in ("replay_pending", "converged") and g.inputs:
            later = w.t > t_fc + 1e-9
            if later.any():
                fc_in.append(g.inputs)
                # The rule's clock to the model's: the record is read at model time − shift.
                fc_t.append(w.t[later] + g.values.get(SHIFT_PATH, 0.0))
                fc_w.append((w, later, dict(g.values)))
    dt = fits[0].in_sample.replay_tol.get("dt", 0.002) if fits and fits[0].in_sample and \
        fits[0].in_sample.replay_tol else 0.002
    for (w, later, vals), pred in zip(fc_w, predict_speeds(setup, fc_in, fc_t, dt)):
        k = setup.n_params - len(fixed_at_zero(vals, setup.bounds))
        out.append(Prediction(w.lunge, w.deployment, setup.model, "forecast", k,
                              w.t[later], w.v[later], pred, vals))
    ok = {w.lunge: f.in_sample for w, f in zip(windows, fits)
          if f.in_sample is not None and f.in_sample.converged}
    lo_in, lo_t, lo_w = [], [], []
    for w in windows:
        if w.status or len({x.deployment for x in windows}) < 2:
            continue
        donors = [ok[x.lunge] for x in windows if x.deployment != w.deployment and x.lunge in ok]
        if not donors:
            continue
        keys = [k for k in donors[0].inputs if k != "Vc0"]
        med = {k: float(np.median([d.inputs[k] for d in donors])) for k in keys}
        vals = {p: float(np.median([d.values[p] for d in donors])) for p in donors[0].values}
        lo_in.append({"Vc0": w.v0, **med})
        lo_t.append(w.t + vals.get(SHIFT_PATH, 0.0))
        lo_w.append((w, vals))
    for (w, vals), pred in zip(lo_w, predict_speeds(setup, lo_in, lo_t, dt)):
        out.append(Prediction(w.lunge, w.deployment, setup.model, "leave_one_deployment_out", 0,
                              w.t, w.v, pred, vals))
    return out


def baseline_references(name: str, windows: Sequence[Window]) -> dict[str, Any]:
    """Per lunge, what baseline ``name`` learns from the lunges it may see (its
    ``reference``: the other deployments' template), ``None`` for a baseline without one."""
    b = BASELINES[name]
    refs: dict[str, Any] = {}
    out: dict[str, Any] = {}
    for w in windows:
        if w.status:
            continue
        ref = None
        if b.reference is not None:
            key = w.deployment if any(x.deployment != w.deployment for x in windows) else w.lunge
            if key not in refs:
                refs[key] = b.reference(_others(windows, w))
            ref = refs[key]
        out[w.lunge] = ref
    return out


def fit_baseline_lunge(name: str, w: Window, ref: Any, t_close: float
                       ) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Baseline ``name`` fitted to one lunge in sample and on its forecast samples
    (:data:`~.lunge.FORECAST_FRACTION` of the mouth-open time): the two parameter vectors."""
    b = BASELINES[name]
    theta = fit_baseline(b, w.t, w.v, w.v0, t_close, ref)
    if theta is None:
        return None, None
    first = w.t <= FORECAST_FRACTION * t_close + 1e-9
    return theta, fit_baseline(b, w.t[first], w.v[first], w.v0, t_close, ref)


def baseline_predictions(name: str, windows: Sequence[Window], t_close: float,
                         fitted: dict[str, tuple[Any, Any]] | None = None) -> list[Prediction]:
    """The three schemes' predictions of one baseline (:mod:`.baselines`).

    ``fitted``: each lunge's :func:`fit_baseline_lunge` (computed here when not given; the
    run fits them on its executor beside the BLFm fits).
    """
    b = BASELINES[name]
    out = []
    t_fc = FORECAST_FRACTION * t_close
    refs = baseline_references(name, windows)
    if fitted is None:
        fitted = {w.lunge: fit_baseline_lunge(name, w, refs[w.lunge], t_close)
                  for w in windows if not w.status}
    in_sample: dict[str, np.ndarray] = {}
    for w in windows:
        if w.status:
            continue
        ref = refs[w.lunge]
        theta, th_fc = fitted[w.lunge]
        if theta is None:
            continue
        in_sample[w.lunge] = theta
        out.append(Prediction(w.lunge, w.deployment, name, "in_sample", b.n_params, w.t, w.v,
                              b.curve(w.t, w.v0, theta, ref), dict(zip(b.params, theta))))
        later = w.t > t_fc + 1e-9
        if th_fc is not None and later.any():
            out.append(Prediction(w.lunge, w.deployment, name, "forecast", b.n_params,
                                  w.t[later], w.v[later], b.curve(w.t[later], w.v0, th_fc, ref),
                                  dict(zip(b.params, th_fc))))
    if len({w.deployment for w in windows}) >= 2:
        for w in windows:
            donors = [in_sample[x.lunge] for x in windows
                      if x.deployment != w.deployment and x.lunge in in_sample]
            if w.status or not donors:
                continue
            theta = np.median(np.array(donors), axis=0)
            ref = refs[w.lunge]
            out.append(Prediction(w.lunge, w.deployment, name, "leave_one_deployment_out", 0,
                                  w.t, w.v, b.curve(w.t, w.v0, theta, ref),
                                  dict(zip(b.params, theta))))
    return out


def fit_records(problem_path: str | Path, records_path: str | Path,
                overrides: Sequence[str] = (), lunge_ids: Sequence[str] | None = None,
                executor: str = "serial", workers: int | None = None,
                search_s: float | None = None, smooth_s: float | None = None,
                forecast: bool = True) -> FitRun:
    """Fit every lunge (or those of ``lunge_ids``) of a records file by every model.

    Parameters
    ----------
    problem_path : the fit's problem file (an ``ocp:`` section with a tracking term, and
        optionally a ``fit:`` section: :mod:`.config`)
    records_path : CSV with at least the columns ``lunge, t_s, speed_m_s``
    overrides : ``PATH=VALUE`` on the problem file
    lunge_ids : only these lunges
    executor, workers : ``serial``, ``processes`` or ``dask``, and how many workers
    search_s, smooth_s : the opening rule's widths (default: the file's ``fit.opening``)
    forecast : also run the ``forecast`` scheme (a second BLFm fit per lunge and model)

    Returns
    -------
    A :class:`FitRun`; bad input raises :class:`~lunge_ocp.inputs.problem.ProblemError`.
    """
    problem, config, setups = load_template(problem_path, overrides, search_s, smooth_s)
    records = read_records_file(records_path,
                                min_samples=max(s.n_params for s in setups))
    lunges = select_lunges(records.lunges, lunge_ids, str(records_path))
    windows = [make_window(lu, config, setups[0].t_close_s) for lu in lunges]
    engine = make_executor(executor, workers)
    t0 = time.perf_counter()
    t_close = setups[0].t_close_s
    # The BLFm fits, then the baselines' (cheap: they fill the pool's tail), all on the
    # executor; the baselines' references (other deployments' medians) are the parent's.
    tasks: list[tuple[Any, ...]] = [(_BLFM_TASK, s, w, forecast) for s in setups for w in windows]
    refs = {b: baseline_references(b, windows) for b in config.baselines}
    baseline_tasks = [(b, w) for b in config.baselines for w in windows if not w.status]
    tasks += [(_BASELINE_TASK, b, w, refs[b][w.lunge], t_close) for b, w in baseline_tasks]
    done = map_with_progress(engine, _fit_task, tasks, "fit-records", "fits")
    fits: dict[str, list[ModelFit]] = {}
    predictions: list[Prediction] = []
    for k, s in enumerate(setups):
        fits[s.model] = done[k * len(windows):(k + 1) * len(windows)]
        replay_fits(s, [f.in_sample for f in fits[s.model] if f.in_sample is not None])
        predictions += blfm_predictions(s, windows, fits[s.model])
    fitted = dict(zip(((b, w.lunge) for b, w in baseline_tasks),
                      done[len(setups) * len(windows):]))
    for b in config.baselines:
        predictions += baseline_predictions(b, windows, t_close, {
            lunge: v for (name, lunge), v in fitted.items() if name == b})
    wall = time.perf_counter() - t0
    return FitRun(config, setups, problem, records, windows, fits, predictions, wall,
                  engine.name, engine.workers, tuple(overrides))


_BLFM_TASK, _BASELINE_TASK = "blfm", "baseline"


def _fit_task(item: tuple[Any, ...]) -> Any:
    """One task of the executor: a BLFm model's fit of one lunge, or a baseline's."""
    if item[0] == _BLFM_TASK:
        _kind, setup, window, forecast = item
        return fit_lunge(setup, window, forecast=forecast)
    _kind, name, window, ref, t_close = item
    return fit_baseline_lunge(name, window, ref, t_close)


def write_fit_folder(run: FitRun, out: str | Path, figures: bool = True, overwrite: bool = False,
                     inputs: Sequence[str | Path] = (),
                     extra: Callable[[Path], Any] | None = None) -> Path:
    """fits.csv, comparison.csv, predictions.csv, residuals.csv, summary.json, figures.

    Parameters
    ----------
    run : the fits
    out : output folder (new or empty, or written by lunge-ocp with ``overwrite``)
    figures : draw the PNG figures
    overwrite, inputs : as :func:`lunge_ocp.inputs.output.atomic_directory`
    extra : writes more files into the temporary folder before it is renamed into place
        (``--compare-optimal``'s ``optimal.csv``), so that they too are all or nothing

    Returns
    -------
    The folder (written atomically).
    """
    out = Path(out)
    with atomic_directory(out, overwrite, inputs, kind="fit-records") as tmp:
        cols = run.columns()
        _write_csv(tmp / "fits.csv", cols, ([row.get(c) for c in cols] for row in run.rows))
        _write_csv(tmp / "comparison.csv", COMPARISON_COLUMNS,
                   ([r[c] for c in COMPARISON_COLUMNS] for r in run.comparison()))
        _write_csv(tmp / "predictions.csv", ("lunge", "model", "scheme", "n_samples",
                                             "n_params", "rms_m_s", "aic"),
                   ([p.lunge, p.model, p.scheme, p.n, p.n_params, p.rms_m_s, p.aic]
                    for p in run.predictions))
        _write_csv(tmp / "residuals.csv", ("lunge", "model", "scheme", "t_since_open_s",
                                           "speed_m_s", "fitted_m_s", "residual_m_s"),
                   ([p.lunge, p.model, p.scheme, t, m, f, m - f] for p in run.predictions
                    for t, m, f in zip(p.t, p.measured, p.predicted)))
        write_json(tmp / "summary.json", run.summary())
        if figures:
            from .fit_figures import plot_fits
            plot_fits(run, tmp)
        if extra is not None:
            extra(tmp)
    return out


def _write_csv(path: Path, header: Sequence[str], rows: Any) -> None:
    with open(path, "w", encoding="utf-8", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(header)
        for row in rows:
            w.writerow([_cell(v) for v in row])


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, (float, np.floating)):
        return "" if not math.isfinite(float(v)) else f"{float(v):.6g}"
    return str(v)


def summary_json(run: FitRun) -> str:
    """The summary as JSON text (for tests and the report)."""
    return json.dumps(jsonable(run.summary()), indent=2)
