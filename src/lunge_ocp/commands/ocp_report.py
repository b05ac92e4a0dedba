"""``lunge-ocp ocp-report``: the optimal lunges, checked, against the paper's runs 1040 and 1050.

Solves every problem file of ``problems/ocp`` (with the replay, robustness and
mesh checks), a few variants that switch one constraint or bound, the
re-acceleration-charged variants of the headline comparison, the numbers that
show how the old free-force answer (``exploit_plug.yaml``) was an artefact,
simulates the paper's prescribed runs, and writes ``REPORT.md``,
``report.json``, ``comparison.png`` and one folder per problem.  Every number
is computed here; the prose lives in ``report_template.md`` (package data)
and only names what the numbers show.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from ..core.nested_mappings import get_by_path
from ..core.progress import note
from ..forward.api import simulate
from ..inputs.output import atomic_directory, write_json
from ..inputs.problem import load_problem, load_raw
from ..inputs.species import capacity_check
from ..ocp.declaration import Tolerances, load_ocp_problem
from ..ocp.optimum_figures import plot_comparison
from ..ocp.replay import Replayer
from ..ocp.solve import solve_ocp, solve_to_folder
from ..sweep.executors import make_executor
from ..sweep.ocp_sweep import objective_sensitivity

__all__ = ["write_report", "VARIANTS", "PROBLEMS"]

#: Problem files solved, in the order of the report (every file of problems/ocp).
PROBLEMS = ("min_energy_shove", "min_energy_force", "min_energy_full_lunge", "fit_drag",
            "prescribed_1040", "exploit_plug", "infeasible_fill30")
#: Files that must converge with every check passed (the others show a failure on purpose).
MUST_CONVERGE = ("min_energy_shove", "min_energy_force", "min_energy_full_lunge", "fit_drag",
                 "prescribed_1040")
OPTIMA = ("min_energy_shove", "min_energy_force", "min_energy_full_lunge")
REACCEL = ("ocp.objective.reacceleration_work=1",)
REACCEL_WATER = ("ocp.objective.reacceleration_work_with_water=1",)

#: Variants: (label, problem, overrides, what the switch tests).
VARIANTS: tuple[tuple[str, str, tuple[str, ...], str], ...] = (
    ("shove_reacceleration", "min_energy_shove", REACCEL,
     "shove gain, re-acceleration work charged"),
    ("force_reacceleration", "min_energy_force", REACCEL,
     "free force, re-acceleration work charged"),
    ("full_lunge_reacceleration", "min_energy_full_lunge", REACCEL,
     "whole lunge, re-acceleration work charged"),
    ("shove_reacceleration_water", "min_energy_shove", REACCEL_WATER,
     "shove gain, re-acceleration of the whale and the engulfed water charged"),
    ("force_reacceleration_water", "min_energy_force", REACCEL_WATER,
     "free force, re-acceleration of the whale and the engulfed water charged"),
    ("force_no_rate_limit", "min_energy_force", ("ocp.controls.wall.rate_limit=null",),
     "free force without the rate limit"),
    ("force_no_inflow", "min_energy_force", ("ocp.constraints.inflow.enabled=false",),
     "free force without Vc − Vw ≥ 0.5 Vc"),
    ("force_no_rate_no_inflow", "min_energy_force",
     ("ocp.controls.wall.rate_limit=null", "ocp.constraints.inflow.enabled=false"),
     "free force with only the 40 kN bound"),
    ("force_no_buffer", "min_energy_force", ("initial.buffer_mass_kg=0",),
     "free force, the cavity filling from empty (no suction buffer)"),
    ("force_no_buffer_steps", "min_energy_force",
     ("initial.buffer_mass_kg=0", "ocp.controls.wall.hold=interval",
      "ocp.constraints.wall_mass.exponent=1", "ocp.solver.replay_dt_s=0.001"),
     "no buffer, the force held per interval, F_BC <= 40 kN Mw/500 kg, replay at 1 ms"),
    ("shove_per_phase", "min_energy_shove",
     ("ocp.controls.wall.hold=phase", "ocp.controls.thrust.hold=phase"),
     "the paper's parametrisation: one shove gain and one thrust per phase"),
    ("shove_reflux_half", "min_energy_shove", ("ocp.constraints.reflux.enabled=true",),
     "shove gain with terminal reflux Vw(t_close) ≥ 0.5 Vc(t_close)"),
    ("shove_end_speed", "min_energy_shove",
     ("ocp.constraints.terminal_speed={enabled: true, relation: at_least, value_m_s: 1.6}",),
     "shove gain ending at Vc(t_close) ≥ 1.6 m/s"),
)

#: The bounds and modelling constants each headline optimum rests on: (key, problem, what,
#: paths moved together, plausible values swept).  Why each value: the file's ``sources:``.
HEADLINE_BOUNDS: tuple[tuple[str, str, str, tuple[str, ...], tuple[float, ...]], ...] = (
    ("kappa_max", "min_energy_shove", "shove-gain bound κ_max (s⁻²)",
     ("ocp.controls.wall.bounds.opening.1", "ocp.controls.wall.bounds.closing.1"),
     (0.5, 0.75, 1.0, 1.5, 2.0)),
    ("shove_thrust", "min_energy_shove", "thrust bound (N)",
     ("ocp.controls.thrust.bounds_N.opening.1", "ocp.controls.thrust.bounds_N.closing.1"),
     (10000, 20000, 40000)),
    ("shove_buffer", "min_energy_shove", "suction buffer (kg)", ("initial.buffer_mass_kg",),
     (250, 500, 1000)),
    ("delta", "min_energy_force", "inflow bound δ in Vc − Vw ≥ δ·Vc",
     ("ocp.constraints.inflow.delta",), (0.3, 0.4, 0.5, 0.6, 0.7)),
    ("force_max", "min_energy_force", "force bound F_BC,max (N)",
     ("ocp.controls.wall.bounds.opening.1", "ocp.controls.wall.bounds.closing.1",
      "ocp.constraints.wall_mass.force_N"), (10000, 20000, 30000, 40000)),
    ("rate", "min_energy_force", "force-rate bound (N/s)", ("ocp.controls.wall.rate_limit",),
     (80000, 160000, 320000)),
    ("force_buffer", "min_energy_force", "suction buffer (kg)", ("initial.buffer_mass_kg",),
     (250, 500, 1000)),
    ("wall_exponent", "min_energy_force", "wall-mass law exponent",
     ("ocp.constraints.wall_mass.exponent",), (1, 2, 3)),
    ("force_thrust", "min_energy_force", "thrust bound (N)",
     ("ocp.controls.thrust.bounds_N.opening.1", "ocp.controls.thrust.bounds_N.closing.1"),
     (10000, 20000, 40000)),
)
#: The headline optima and the run they are compared with.
HEADLINES = ("min_energy_shove", "min_energy_force")

TEMPLATE = Path(__file__).with_name("report_template.md")


def _plug_time(t: np.ndarray, L: np.ndarray, threshold: float = 1.0) -> float:
    """Time at which the slug train first reaches ``threshold`` m: how long the mouth is sealed."""
    idx = np.nonzero(L >= threshold)[0]
    return float(t[idx[0]]) if idx.size else float("nan")


def _reacceleration(Mc: float, vc0: float, vc_end: float) -> float:
    return 0.5 * Mc * (vc0 * vc0 - vc_end * vc_end)


def _water_reacceleration(Mw: float, vc0: float, vw_end: float) -> float:
    """The engulfed water's share: ½ Mw(t_close) (Vc(0)² − Vw(t_close)²)."""
    return 0.5 * Mw * (vc0 * vc0 - vw_end * vw_end)


def _row_solution(name: str, sol: Any) -> dict[str, Any]:
    s = sol.summary()
    tb = sol.table
    eng = tb["phase"] >= 2
    t = s["terms"]
    rep = s["replay"] or {}
    rob = s["robustness"] or {}
    mesh = s["mesh"] or {}
    Mc = float(sol.transcription.base.Mc)
    reacc = _reacceleration(Mc, s["Vc_opening_m_s"], s["Vc_end_m_s"])
    return {
        "name": name, "status": sol.status, "why": sol.check_failure or "",
        "iterations": sol.iterations, "solve_s": sol.solve_s, "J": sol.objective_J,
        "thrust": t["thrust_work_J"], "engulfment": t["engulfment_work_J"],
        "shape": t["shape_drag_work_J"], "relative": t["relative_wall_work_J"],
        "reacceleration": reacc,
        "water_reacceleration": _water_reacceleration(s["Mw_end_kg"], s["Vc_opening_m_s"],
                                                      s["Vw_end_m_s"]),
        "L_end": s["L_end_m"], "Mw_end": s["Mw_end_kg"], "Vc_end": s["Vc_end_m_s"],
        "Vw_end": s["Vw_end_m_s"], "Vc_open": s["Vc_opening_m_s"],
        "plug_s": _plug_time(tb["t_s"][eng], tb["L_m"][eng]),
        "F_BC_max": s["F_BC_max_N"],
        "replay_dL": rep.get("L_end_difference_m"),
        "replay_dVc": (rep.get("differences") or {}).get("Vc", {}).get("max"),
        "replay_dVw": (rep.get("differences") or {}).get("Vw", {}).get("max"),
        "replay_stages": rep.get("stages_entered_s"),
        "robust": rob.get("max_abs_deviation_m"), "robust_s": rob.get("time_s"),
        "mesh": mesh.get("relative_change"),
        "mesh_wall": ((mesh.get("controls") or {}).get("wall") or {}).get("relative"),
    }


def _row_run(name: str, res: Any) -> dict[str, Any]:
    s = res.summary()
    se = res.series
    eng = se["t"] >= 0
    w = s["work_J"]
    rel = float(np.sum(se["F_BC"][1:] * np.diff(se["Xc"] - se["Xw"])))  # ∫F_BC (Vc − Vw) dt
    vc0 = float(se["Vc"][eng][0])
    return {
        "name": f"{name} (paper, prescribed)", "status": s["termination"], "why": "",
        "J": w["thrust"] + w["engulfment_drag"], "thrust": w["thrust"],
        "engulfment": w["engulfment_drag"], "shape": w["shape_drag"], "relative": rel,
        "reacceleration": _reacceleration(float(res.params.Mc), vc0, s["Vc_end_m_s"]),
        "water_reacceleration": _water_reacceleration(s["Mw_end_kg"], vc0, s["Vw_end_m_s"]),
        "L_end": s["L_end_m"], "Mw_end": s["Mw_end_kg"], "Vc_end": s["Vc_end_m_s"],
        "Vw_end": s["Vw_end_m_s"], "Vc_open": vc0,
        "plug_s": _plug_time(se["t"][eng], se["L"][eng]), "F_BC_max": float(np.max(se["F_BC"])),
    }


def _fmt(x: Any, spec: str = ".0f") -> str:
    if x is None:
        return "–"
    if isinstance(x, float) and not np.isfinite(x):
        return "–"
    if isinstance(x, float) and spec == ".0f" and abs(x) < 0.5:
        x = 0.0  # no "-0" for a control at its lower bound
    return format(x, spec) if isinstance(x, (int, float)) else str(x)


def _energy_table(rows: list[dict[str, Any]]) -> str:
    out = ["| problem | status | thrust work W_T (J) | engulfment work W_E = ∫F_BC·Vc (J) | "
           "re-acceleration ½Mc(Vc(0)²−Vc(t_close)²) (J) | W_E + W_SD − W_T (J) | "
           "engulfed water's ½Mw(Vc(0)²−Vw(t_close)²) (J) | thrust + engulfment (J) | "
           "thrust + engulfment + re-acceleration (J) | shape-drag work W_SD (J) | "
           "L(t_close) (m) | Mw end (kg) | Vc end (m/s) | Vw end (m/s) | L ≥ 1 m at (s) | "
           "max F_BC (kN) |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        te = r["thrust"] + r["engulfment"]
        out.append(
            f"| {r['name']} | {r['status']} | {_fmt(r['thrust'])} | {_fmt(r['engulfment'])} | "
            f"{_fmt(r['reacceleration'])} | {_fmt(_balance(r))} | "
            f"{_fmt(r['water_reacceleration'])} | {_fmt(te)} | "
            f"{_fmt(te + r['reacceleration'])} | "
            f"{_fmt(r['shape'])} | {_fmt(r['L_end'], '.3f')} | {_fmt(r['Mw_end'])} | "
            f"{_fmt(r['Vc_end'], '.2f')} | {_fmt(r['Vw_end'], '.2f')} | "
            f"{_fmt(r['plug_s'], '.2f')} | {_fmt(r['F_BC_max'] / 1000, '.1f')} |")
    return "\n".join(out)


def _balance(r: dict[str, Any]) -> float:
    """W_E + W_SD − W_T: what the whale's energy equation (eq. 3.1 times Vc, integrated)
    says ½Mc(Vc(0)² − Vc(t_close)²) is over the engulfment."""
    return r["engulfment"] + r["shape"] - r["thrust"]


def _inflow_ratio(res: Any) -> dict[str, float]:
    """(Vc − Vw)/Vc while the mouth opens (0 < t ≤ t_max) of a simulated run: its minimum,
    when, and its mean over time (the numbers the inflow bound δ is compared with)."""
    se = res.series
    m = (se["t"] > 0) & (se["t"] <= float(res.params.t_max))
    q = (se["Vc"][m] - se["Vw"][m]) / se["Vc"][m]
    i = int(np.argmin(q))
    return {"min": float(q[i]), "t_min_s": float(se["t"][m][i]), "mean": float(np.mean(q)),
            "t_max_s": float(res.params.t_max)}


def _total(r: dict[str, Any]) -> float:
    """Thrust + engulfment + re-acceleration work: equal end-speed accounting."""
    return r["thrust"] + r["engulfment"] + r["reacceleration"]


def _headline_study(problems_dir: Path, progress: bool) -> dict[str, Any]:
    """Each headline at the file's bounds, dJ*/d(bound) from the multipliers, and re-solves
    over each bound's plausible range; every optimum compared with run 1040 simulated with
    the optimum's own buffer (its row carries the same re-acceleration accounting)."""
    runs: dict[float, dict[str, Any]] = {}

    def run_with(buffer: float) -> dict[str, Any]:
        if buffer not in runs:
            res = simulate(load_problem(problems_dir.parent / "potvin2009" / "run1040.yaml",
                                        [f"initial.buffer_mass_kg={buffer!r}"]), 0.001)
            runs[buffer] = _row_run(f"run1040, {buffer:g} kg buffer", res)
        return runs[buffer]

    out: dict[str, Any] = {"headlines": {}, "bounds": []}
    for name in HEADLINES:
        problem = load_ocp_problem(problems_dir / f"{name}.yaml")
        paths = sorted({p for _, n, _, ps, _ in HEADLINE_BOUNDS if n == name for p in ps})
        sens = objective_sensitivity(problem, paths=paths)
        base = _row_solution(name, solve_ocp(problem, checks=False))
        ref = run_with(float(problem.initial.buffer_mass_kg))
        out["headlines"][name] = {
            "J": base["J"], "total": _total(base), "run_total": _total(ref),
            "saving": 1 - _total(base) / _total(ref), "status": base["status"],
            "derivatives": sens["derivatives"], "sources": dict(problem.sources)}
    for key, name, what, paths, values in HEADLINE_BOUNDS:
        problem = load_ocp_problem(problems_dir / f"{name}.yaml")
        head = out["headlines"][name]
        points = []
        for v in values:
            sets = [f"{p}={v!r}" for p in paths] + ["ocp.solver.mesh_check=false"]
            sol = solve_ocp(load_ocp_problem(problems_dir / f"{name}.yaml", sets))
            row = _row_solution(f"{key}={v:g}", sol)
            buffer = v if paths == ("initial.buffer_mass_kg",) else \
                float(problem.initial.buffer_mass_kg)
            ref = run_with(float(buffer))
            points.append({"value": float(v), "status": sol.status, "J": row["J"],
                           "saving": 1 - _total(row) / _total(ref),
                           "why": sol.check_failure or ""})
            if progress:
                note(f"ocp-report: headline sweep {key} = {v:g}: {sol.status}, "
                     f"J = {row['J']:.0f} J")
        d = [head["derivatives"].get(p) for p in paths]
        out["bounds"].append({
            "key": key, "problem": name, "what": what, "paths": list(paths),
            "file_value": float(get_by_path(problem.resolved(), paths[0])),
            "dJ": float(sum(d)) if all(x is not None for x in d) else None,
            "source": head["sources"].get(paths[0], "(none in the file)"),
            "points": points})
    out["runs"] = {f"{k:g}": v for k, v in runs.items()}
    return out


def _range(points: list[dict[str, Any]], key: str) -> tuple[float, float]:
    ok = [p[key] for p in points if p["status"] == "converged"]
    return (min(ok), max(ok)) if ok else (float("nan"), float("nan"))


def _sensitivity_table(study: dict[str, Any]) -> str:
    out = ["| headline | bound or constant | file's value | dJ*/d(bound) from the multipliers | "
           "re-solves over the plausible range: value → J* (J) | J* range (J) | "
           "saving vs run 1040 (same buffer, re-acceleration charged) | statuses | source |",
           "|---|---|---|---|---|---|---|---|---|"]
    for b in study["bounds"]:
        pts = b["points"]
        lo, hi = _range(pts, "J")
        slo, shi = _range(pts, "saving")
        sweep = ", ".join(f"{p['value']:g} → {p['J']:.0f}" for p in pts)
        statuses = ", ".join(sorted({p["status"] for p in pts}))
        out.append(f"| {b['problem']} | {b['what']} | {b['file_value']:g} | "
                   f"{_fmt(b['dJ'], '.4g')} | {sweep} | {lo:.0f}–{hi:.0f} | "
                   f"{100 * slo:.0f}–{100 * shi:.0f} % | {statuses} | "
                   f"{b['source'].replace('|', '/')} |")
    return "\n".join(out)


def _headline_values(study: dict[str, Any]) -> dict[str, Any]:
    """The headline ranges the template states (one bound at a time over its range)."""
    vals: dict[str, Any] = {"sensitivity_table": _sensitivity_table(study)}
    for name, tag in (("min_energy_shove", "hs"), ("min_energy_force", "hf")):
        h = study["headlines"][name]
        pts = [p for b in study["bounds"] if b["problem"] == name for p in b["points"]]
        lo, hi = _range(pts, "J")
        slo, shi = _range(pts, "saving")
        widest = max((b for b in study["bounds"] if b["problem"] == name),
                     key=lambda b: np.ptp([p["J"] for p in b["points"]]))
        vals.update({f"{tag}_J": h["J"], f"{tag}_saving": 100 * h["saving"],
                     f"{tag}_J_lo": min(lo, h["J"]), f"{tag}_J_hi": max(hi, h["J"]),
                     f"{tag}_s_lo": 100 * min(slo, h["saving"]),
                     f"{tag}_s_hi": 100 * max(shi, h["saving"]),
                     f"{tag}_run_total": h["run_total"], f"{tag}_total": h["total"],
                     f"{tag}_widest": widest["what"]})
    return vals


def _checks_table(rows: list[dict[str, Any]]) -> str:
    out = ["| problem | status | iterations | solve (s) | replay ΔL(t_close) (m) | replay max "
           "ΔVc/Vc | replay max ΔVw (m/s) | stages the replay entered | robustness: max "
           "ΔL(t_close) (m) | robustness replays (s) | mesh ×2: ΔJ/J | mesh ×2: wall control | "
           "why not converged |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        stages = ", ".join(f"{k} at {v:.2f} s" for k, v in (r["replay_stages"] or {}).items())
        out.append(f"| {r['name']} | {r['status']} | {r['iterations']} | "
                   f"{_fmt(r['solve_s'], '.3f')} | {_fmt(r['replay_dL'], '+.4f')} | "
                   f"{_fmt(r['replay_dVc'], '.2e')} | {_fmt(r['replay_dVw'], '.2e')} | "
                   f"{stages or '–'} | {_fmt(r['robust'], '.4f')} | {_fmt(r['robust_s'], '.2f')} | "
                   f"{_fmt(r['mesh'], '+.2e')} | {_fmt(r['mesh_wall'], '.2e')} | "
                   f"{r['why'].replace('|', '/') or '–'} |")
    return "\n".join(out)


def _tolerances_text() -> str:
    tol = Tolerances()
    return "; ".join(f"`{name}` = {getattr(tol, name):g} ({f.description})"
                     for name, f in Tolerances.model_fields.items())


def _plug_artefact(problems_dir: Path) -> dict[str, Any]:
    """The old free-force optimum, taken apart: impulse, buffer, knife edge, mesh, replay."""
    path = problems_dir / "exploit_plug.yaml"
    impulse = []
    for n in (60, 120, 240, 480):
        sol = solve_ocp(load_ocp_problem(path), intervals=n, checks=False)
        t0, t1, _, u = sol.intervals["opening"]
        h = float(sol.edges("opening")[1] - t0)  # the first interval
        impulse.append({"n": n, "F0_kN": float(u[0]) / 1000, "impulse_Ns": float(u[0]) * h,
                        "J": sol.objective_J, "status": sol.status})
    buffers = []
    for kg in (250, 500, 1000, 2000):
        sol = solve_ocp(load_ocp_problem(path, [f"initial.buffer_mass_kg={kg}"]), checks=False)
        buffers.append({"kg": kg, "J": sol.objective_J})
    base = solve_ocp(load_ocp_problem(path, ["ocp.solver.mesh_check=false"]))
    rp = Replayer(base)
    knife = base.robustness["L_end_m"]
    replay_dt = {dt: float(rp.run(dt)["L"][-1]) for dt in (1e-3, 1e-4)}
    zero = []
    for n in (60, 120, 240):
        sol = solve_ocp(load_ocp_problem(path, ["initial.buffer_mass_kg=0"]), intervals=n)
        zero.append({"n": n, "J": sol.objective_J, "status": sol.status,
                     "mesh": (sol.mesh or {}).get("relative_change"),
                     "why": sol.check_failure or ""})
    return {"impulse": impulse, "buffers": buffers, "knife_edge_L_m": knife,
            "replay_L_m": replay_dt, "zero_buffer": zero, "L_opt": base.end_state()["L"]}


def _early_push(sol: Any) -> dict[str, float]:
    """The largest force of the first second without a buffer: when, how much, on what water."""
    tb = sol.table
    early = np.nonzero((tb["phase"] == 2) & (tb["t_s"] <= 1.0))[0]
    i = early[int(np.argmax(tb["F_BC_N"][early]))]
    on = np.nonzero(tb["F_BC_N"] > 0.01 * tb["F_BC_N"].max())[0]
    return {"nb_push_kN": float(tb["F_BC_N"][i] / 1000), "nb_push_t": float(tb["t_s"][i]),
            "nb_Fmax_kN": float(tb["F_BC_N"].max() / 1000), "nb_off": float(tb["t_s"][on[-1]]),
            "nb_push_Mw": float(tb["Mw_kg"][i]), "nb_Mw500_t": float(np.interp(
                500.0, tb["Mw_kg"][early], tb["t_s"][early]))}


def _first_pulse(sol: Any) -> dict[str, float]:
    """The free force's first act: its first peak after opening and the first minimum after
    it (where the pulse on the buffer is over), on the solution's table."""
    tb = sol.table
    eng = np.nonzero(tb["phase"] == 2)[0]
    f, t = tb["F_BC_N"][eng], tb["t_s"][eng]
    rise = np.nonzero(np.diff(f) < 0)[0]  # the first fall ends the rise: the first peak
    if not rise.size:
        return {"fo_pulse_peak_kN": float("nan"), "fo_pulse_peak_t": float("nan"),
                "fo_pulse_end": float("nan")}
    k = int(rise[0])
    after = np.nonzero(np.diff(f[k:]) > 0)[0]  # the first rise after it: the first minimum
    end = k + int(after[0]) if after.size else len(f) - 1
    return {"fo_pulse_peak_kN": float(f[k]) / 1000, "fo_pulse_peak_t": float(t[k]),
            "fo_pulse_end": float(t[end])}


#: The study's row of min_energy_force on an ungraded (equal-interval) mesh.
EQUAL_MESH_ROW = "buffer (file), 60 equal intervals"


def _force_mesh_study(problems_dir: Path) -> list[dict[str, Any]]:
    """``min_energy_force`` at 60/120/240 intervals with its buffer and without one, and at 60
    equal intervals (``opening_grading = 1``)."""
    out = []
    for buffer in (None, 0):
        sets = [] if buffer is None else [f"initial.buffer_mass_kg={buffer}"]
        for n in (60, 120, 240):
            sol = solve_ocp(load_ocp_problem(problems_dir / "min_energy_force.yaml", sets), n)
            label = "buffer (file)" if buffer is None else f"buffer {buffer} kg"
            out.append(_row_solution(f"{label}, {n} intervals", sol))
    # The same problem on equal intervals: the check that the grading is what converges it.
    sol = solve_ocp(load_ocp_problem(problems_dir / "min_energy_force.yaml",
                                     ["ocp.transcription.opening_grading=1"]), 60)
    out.append(_row_solution(EQUAL_MESH_ROW, sol))
    return out


def _prescribed_check(problems_dir: Path) -> dict[str, float]:
    """Run 1040's controls through the collocation against the simulator (dt = 0.001 s)."""
    sol = solve_ocp(load_ocp_problem(problems_dir / "prescribed_1040.yaml"), checks=False)
    tb = sol.table
    out = {}
    for key, overrides in (("off", ["stages.ejection_area_fraction=0"]), ("on", [])):
        problem = load_problem(problems_dir.parent / "potvin2009" / "run1040.yaml", overrides)
        sim = simulate(problem, 0.001)
        vc = np.interp(tb["t_s"], sim.series["t"], sim.series["Vc"])
        out[f"dL_{key}"] = abs(float(sim.series["L"][-1]) - sol.end_state()["L"])
        out[f"dVc_{key}"] = float(np.max(np.abs(vc - tb["Vc_m_s"]) / vc))
    return out


def _species_presets(problems_dir: Path) -> list[tuple[str, str, float]]:
    """(preset stem, species, length) of every shipped species preset."""
    out = []
    for path in sorted((problems_dir.parent / "species").glob("*.yaml")):
        whale = load_raw(path).get("whale") or {}
        if "species" in whale and "length_m" in whale:
            out.append((path.stem, str(whale["species"]), float(whale["length_m"])))
    return out


def _species_study(problems_dir: Path, out: Path, progress: bool) -> list[dict[str, Any]]:
    """``min_energy_shove`` for every species preset: its gain bounds rescaled by the whale's
    mouth clock (the file's ``bounds_reference``), and with the fin whale's as written."""
    rows = []
    for stem, species, length in _species_presets(problems_dir):
        sets = [f"whale.species={species}", f"whale.length_m={length:g}"]
        problem = load_ocp_problem(problems_dir / "min_energy_shove.yaml", sets)
        sol = solve_to_folder(problem, out / "species" / stem)
        as_written = solve_ocp(load_ocp_problem(
            problems_dir / "min_energy_shove.yaml",
            [*sets, "ocp.controls.wall.bounds_reference=null", "ocp.solver.mesh_check=false"]))
        limits = sol.transcription.wall_limits
        row = _row_solution(stem, sol)
        kappa, _ = _wall_steps(sol)
        row.update({
            "species": species, "length_m": length, "Mc": float(sol.transcription.base.Mc),
            "t_close": float(sol.transcription.base.t_close), "scale": limits.scale,
            "kappa_hi": float(limits.control.bounds.opening[1]), "kappa_max": float(kappa.max()),
            "kappa_written": float(problem.ocp.controls.wall.bounds.opening[1]),
            "t_close_ref": limits.t_close_ref_s,
            "L_fill": float(sol.transcription.base.L_fill),
            **_species_inputs(problem, row["Mw_end"]),
            "written_status": as_written.status, "written_J": as_written.objective_J,
            "written_why": (as_written.most_violated() or {}).get("constraint")
            if as_written.status == "infeasible" else (as_written.check_failure or ""),
        })  # fmt: skip
        rows.append(row)
        if progress:
            note(f"ocp-report: species {stem}: {sol.status} (bounds as written: "
                 f"{as_written.status})")
    return rows


def _species_inputs(problem: Any, mw_end: float) -> dict[str, Any]:
    """What the species table shows of a whale's derived inputs, with where each came from."""
    d = problem.whale.derived
    cap = capacity_check(problem.resolved(), mw_end) or {}

    def how(path: str) -> str:
        e = d.get(path)
        if e is None:
            return "–"
        src = e.source
        return ("given" if e.formula == "given explicitly" else
                "borrowed" if "BORROWED" in e.formula else
                "derived (no measurement)" if "derived (no measurement)" in src else "measured")

    return {"skull_w": problem.whale.skull_width_m, "skull_how": how("whale.skull_width_m"),
            "tau_how": how("mouth.time_scale"), "buffer": problem.initial.buffer_mass_kg,
            "thrust_max": float(problem.ocp.controls.thrust.bounds_N.opening[1]),
            "capacity": cap.get("capacity_kg"), "fill_fraction": cap.get("fraction"),
            "length_note": d["length_check"].formula if "length_check" in d else "",
            "length_source": d["length_check"].source if "length_check" in d else ""}


def _species_table(rows: list[dict[str, Any]]) -> str:
    out = ["| preset | Mc (kg) | skull width (m) | t_close (s) | buffer (kg) | thrust bound "
           "(kN) | rescaled κ bound (s⁻²) | max κ (s⁻²) | "
           "status | J (J) | L_fill (m) | Mw(t_close) / capacity | replay ΔL (m) | "
           "robustness (m) | mesh ×2: ΔJ/J | "
           "bound as written: status | J (J) | why |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(
            f"| {r['name']} | {_fmt(r['Mc'])} | {_fmt(r['skull_w'], '.2f')} ({r['skull_how']}) "
            f"| {_fmt(r['t_close'], '.2f')} ({r['tau_how']}) | {_fmt(r['buffer'])} | "
            f"{_fmt(r['thrust_max'] / 1000, '.1f')} | "
            f"{_fmt(r['kappa_hi'], '.2f')} | {_fmt(r['kappa_max'], '.2f')} | {r['status']} | "
            f"{_fmt(r['J'])} | {_fmt(r['L_fill'], '.2f')} | {_fmt(r['fill_fraction'], '.2f')} | "
            f"{_fmt(r['replay_dL'], '+.4f')} | "
            f"{_fmt(r['robust'], '.4f')} | {_fmt(r['mesh'], '+.2e')} | {r['written_status']} | "
            f"{_fmt(r['written_J'])} | {(r['written_why'] or '–').replace('|', '/')} |")
    return "\n".join(out)


def _species_values(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The numbers the template's "Every rorqual" section names."""
    at_bound = [r["name"] for r in rows if r["kappa_max"] >= r["kappa_hi"] * (1 - 1e-6)]
    unused = [r["name"] for r in rows if r["kappa_max"] <= 1e-6 * r["kappa_hi"]]
    return {
        "species_table": _species_table(rows), "species_n": len(rows),
        "species_converged": sum(r["status"] == "converged" for r in rows),
        "species_written_ok": sum(r["written_status"] == "converged" for r in rows),
        "species_written_failed": ", ".join(
            f"{r['name']} ({r['written_status']}: {r['written_why'] or '–'})"
            for r in rows if r["written_status"] != "converged") or "none",
        "species_at_bound": ", ".join(at_bound) or "none", "species_n_at_bound": len(at_bound),
        "species_unused": ", ".join(unused) or "none",
        "species_fill_lo": min((r["fill_fraction"] for r in rows if r["fill_fraction"]),
                               default=float("nan")),
        "species_fill_hi": max((r["fill_fraction"] for r in rows if r["fill_fraction"]),
                               default=float("nan")),
        "species_borrowed": ", ".join(r["name"] for r in rows if r["tau_how"] == "borrowed")
        or "none",
        "species_lengths": "; ".join(r["length_note"].split(";")[0] for r in rows),
        "species_fitted": rows[0]["length_note"].split(";", 1)[-1].strip() if rows else "",
        "species_length_source": " | ".join(
            f"{', '.join(r['species'] for r in rows if r['length_source'] == src)}: {src}"
            for src in dict.fromkeys(r["length_source"] for r in rows)),
        # File constants, the same on every row: the reference's closure and the bound as written.
        "species_t_ref": rows[0]["t_close_ref"] if rows else float("nan"),
        "species_kappa_written": rows[0]["kappa_written"] if rows else float("nan"),
    }  # fmt: skip


def write_report(problems_dir: Path, out: Path, progress: bool = True,
                 overwrite: bool = False, executor: str = "processes",
                 workers: int | None = None) -> bool:
    """Solve, compare, write ``out/REPORT.md``; True when every reference problem converged.

    Parameters
    ----------
    problems_dir : the reference OCP files (``problems/ocp``)
    out : the report's folder (written whole or not at all)
    progress : one line on stderr per solve
    overwrite : replace a folder lunge-ocp wrote
    executor, workers : where the studies (:data:`STUDIES`) run beside this process's
        solves of the problem files and variants (``serial``: one after another here)

    Returns
    -------
    True when every problem of :data:`MUST_CONVERGE` and every species preset converged.
    """
    # The whole folder is built aside and renamed into place: complete or absent.
    with atomic_directory(out, overwrite, [problems_dir], kind="ocp-report") as tmp:
        studies = _Studies(problems_dir, tmp, progress, executor, workers)
        try:
            return _write_report_into(problems_dir, tmp, progress, studies)
        finally:
            studies.close()


#: The report's studies that return plain data (JSON-ready), by name: each re-solves its
#: own problems, so they run on the executor beside the reference solves.
STUDIES: dict[str, Callable[[Path, Path, bool], Any]] = {}


def _study(task: tuple[str, Path, Path, bool]) -> Any:
    """One study (module level: picklable for the process and Dask executors)."""
    name, problems_dir, out, progress = task
    return STUDIES[name](problems_dir, out, progress)


class _Studies:
    """The studies, started on an executor; :meth:`results` waits for them.

    On ``serial`` they run when :meth:`results` is called, in this process (CasADi is not
    shared across threads); otherwise a thread of this process collects them from the
    workers while this process solves the problem files.  :meth:`close` ends the workers,
    at once when the report failed.
    """

    def __init__(self, problems_dir: Path, out: Path, progress: bool, executor: str,
                 workers: int | None) -> None:
        self.tasks = [(name, problems_dir, out, progress) for name in STUDIES]
        self.engine = None if executor == "serial" else make_executor(executor, workers)
        self.pool: ThreadPoolExecutor | None = None
        if self.engine is not None:
            engine = self.engine
            self.pool = ThreadPoolExecutor(1)
            self.future = self.pool.submit(lambda: list(engine.map_ordered(_study, self.tasks)))

    def results(self) -> dict[str, Any]:
        done = ([_study(t) for t in self.tasks] if self.engine is None
                else self.future.result())
        return {t[0]: r for t, r in zip(self.tasks, done)}

    def close(self) -> None:
        if self.engine is not None:
            self.engine.close()  # terminates the workers when closing on an error
        if self.pool is not None:
            self.pool.shutdown(wait=True)


def _write_report_into(problems_dir: Path, out: Path, progress: bool,
                       studies: _Studies) -> bool:
    sols: dict[str, Any] = {}
    for name in PROBLEMS:
        problem = load_ocp_problem(problems_dir / f"{name}.yaml")
        sols[name] = solve_to_folder(problem, out / name)
        if progress:
            note(f"ocp-report: {name}: {sols[name].status}, J = {sols[name].objective_J:.6g}")
    variants: dict[str, Any] = {}
    for label, base, overrides, _ in VARIANTS:
        problem = load_ocp_problem(problems_dir / f"{base}.yaml", list(overrides))
        variants[label] = solve_to_folder(problem, out / "variants" / label, figures=False)
        if progress:
            note(f"ocp-report: variant {label}: {variants[label].status}")
    runs = {name: simulate(load_problem(problems_dir.parent / "potvin2009" / f"{name}.yaml"),
                           0.001) for name in ("run1040", "run1050")}
    # The runs with the optima's suction buffer: the comparison on equal terms.
    buffer = float(load_ocp_problem(problems_dir / "min_energy_shove.yaml")
                   .initial.buffer_mass_kg)
    buffered = {name: simulate(load_problem(
        problems_dir.parent / "potvin2009" / f"{name}.yaml",
        [f"initial.buffer_mass_kg={buffer!r}"]), 0.001) for name in ("run1040", "run1050")}
    done = studies.results()
    headline, plug, study = done["headline"], done["plug"], done["force_mesh"]
    consistency, species = done["prescribed"], done["species"]
    if progress:
        note("ocp-report: min_energy_force mesh study: " + ", ".join(r["status"] for r in study))
    plot_comparison({k: sols[k] for k in OPTIMA}, runs, out / "comparison.png")
    rows = {k: _row_solution(k, v) for k, v in sols.items()}
    vrows = {k: _row_solution(k, v) for k, v in variants.items()}
    rrows = {k: _row_run(k, v) for k, v in runs.items()}
    brows = {k: _row_run(f"{k}, {buffer:g} kg buffer", v) for k, v in buffered.items()}
    inflow = {k: _inflow_ratio(v) for k, v in runs.items()}
    values = _values(sols, rows, vrows, rrows, variants, plug, consistency)
    values["force_mesh_study"] = _checks_table(study)
    values.update(_species_values(species))
    values.update(_headline_values(headline))
    values.update(_fairness_values(sols, rows, vrows, rrows, brows, variants, inflow, buffer))
    # Every number REPORT.md names is in report.json too ("values"), so that a page quoting
    # the report reads it from there instead of typing it.
    numbers = {k: v for k, v in values.items()
               if isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool)}
    write_json(out / "report.json", {"problems": rows, "variants": vrows, "runs": rrows,
                                     "runs_with_buffer": brows, "runs_inflow_ratio": inflow,
                                     "headline_study": headline,
                                     "plug_artefact": plug, "prescribed_1040": consistency,
                                     "force_mesh_study": study, "species": species,
                                     "fit_drag": sols["fit_drag"].free_parameters,
                                     "values": {k: float(v) for k, v in numbers.items()}})
    text = TEMPLATE.read_text(encoding="utf-8").format(**values)
    (out / "REPORT.md").write_text(text, encoding="utf-8")
    return (all(r["status"] == "converged" for r in species)
            and all(sols[k].converged for k in MUST_CONVERGE))


def _fairness_values(sols: dict[str, Any], rows: dict[str, Any], vrows: dict[str, Any],
                     rrows: dict[str, Any], brows: dict[str, Any], variants: dict[str, Any],
                     inflow: dict[str, Any], buffer: float) -> dict[str, Any]:
    """The comparison on equal terms: the runs with the optima's buffer, the re-acceleration
    identity at η = 1, the engulfed water's share, the runs' own inflow ratios."""
    sh, fo = rows["min_energy_shove"], rows["min_energy_force"]
    b40, b50 = brows["run1040"], brows["run1050"]
    balance = [abs(r["reacceleration"] - _balance(r)) / max(abs(r["reacceleration"]), 1.0)
               for r in (sh, fo, rrows["run1040"], rrows["run1050"], b40, b50)]

    def control_change(a: str, b: str) -> float:
        """Largest change of the wall control between two optima, relative to its range."""
        ua, _ = _wall_steps(sols[a] if a in sols else variants[a])
        ub, _ = _wall_steps(variants[b])
        return float(np.max(np.abs(ua - ub)) / max(float(np.max(np.abs(ua))), 1e-12))

    delta = float(sols["min_energy_force"].problem.ocp.constraints.inflow.delta)
    mins = [inflow["run1040"]["min"], inflow["run1050"]["min"]]
    delta_vs_runs = ("above both runs' minima: the runs themselves would violate it"
                     if delta > max(mins) else "below both runs' minima" if delta < min(mins)
                     else "between the two runs' minima")
    return {
        "delta": delta, "delta_vs_runs": delta_vs_runs,
        "buffer_kg": buffer,
        "buffered_table": _energy_table([sh, fo, b40, b50]),
        "b40_total": _total(b40), "b50_total": _total(b50), "b40_L": b40["L_end"],
        "b50_L": b50["L_end"], "r40_L": rrows["run1040"]["L_end"],
        "sh_saving_fair": 100 * (1 - _total(sh) / _total(b40)),
        "fo_saving_fair": 100 * (1 - _total(fo) / _total(b40)),
        "balance_max": max(balance),
        "sh_reacc_change": control_change("min_energy_shove", "shove_reacceleration"),
        "fo_reacc_change": control_change("min_energy_force", "force_reacceleration"),
        "shw_status": vrows["shove_reacceleration_water"]["status"],
        "fow_status": vrows["force_reacceleration_water"]["status"],
        "shw_change": control_change("min_energy_shove", "shove_reacceleration_water"),
        "fow_change": control_change("min_energy_force", "force_reacceleration_water"),
        "sh_water": sh["water_reacceleration"], "fo_water": fo["water_reacceleration"],
        "b40_water": b40["water_reacceleration"],
        "water_table": _energy_table([vrows["shove_reacceleration_water"],
                                      vrows["force_reacceleration_water"]]),
        "shw_J": vrows["shove_reacceleration_water"]["J"],
        "fow_J": vrows["force_reacceleration_water"]["J"],
        "b40_total_water": _total(b40) + b40["water_reacceleration"],
        "i40_min": inflow["run1040"]["min"], "i40_t": inflow["run1040"]["t_min_s"],
        "i40_mean": inflow["run1040"]["mean"], "i50_min": inflow["run1050"]["min"],
        "i50_t": inflow["run1050"]["t_min_s"], "i50_mean": inflow["run1050"]["mean"],
        "i_tmax": inflow["run1040"]["t_max_s"],
    }


def _wall_steps(sol: Any) -> tuple[np.ndarray, np.ndarray]:
    """The wall control over the engulfment intervals, and the interval edges."""
    u = sol.intervals
    values = np.concatenate([u["opening"][3], u["closing"][3]])
    edges = np.concatenate([sol.edges("opening"), sol.edges("closing")[1:]])
    return values, edges


#: How close to a bound a control counts as on it (relative to the bound's span).
ON_BOUND_REL = 1e-3


def _on_bounds_share(sol: Any) -> float:
    """The share of the engulfment time over which the wall control sits on one of its
    phase's bounds (within :data:`ON_BOUND_REL` of its span): 1 for a bang–bang control."""
    bounds = sol.transcription.wall_limits.control.bounds
    on = total = 0.0
    for phase in ("opening", "closing"):
        lo, hi = getattr(bounds, phase)
        u = np.asarray(sol.intervals[phase][3], float)
        h = np.diff(sol.edges(phase))
        tol = ON_BOUND_REL * max(hi - lo, 1e-12)
        on += float(np.sum(h[(np.abs(u - lo) <= tol) | (np.abs(u - hi) <= tol)]))
        total += float(np.sum(h))
    return on / total if total else float("nan")


def _values(sols: dict[str, Any], rows: dict[str, Any], vrows: dict[str, Any],
            rrows: dict[str, Any], variants: dict[str, Any], plug: dict[str, Any],
            consistency: dict[str, float]) -> dict[str, Any]:
    """The numbers the template names (every one computed above)."""
    sh, fo, fl = rows["min_energy_shove"], rows["min_energy_force"], rows["min_energy_full_lunge"]
    r40, r50 = rrows["run1040"], rrows["run1050"]
    v = vrows
    kappa, edges = _wall_steps(sols["min_energy_shove"])
    on = np.nonzero(kappa > 0.5 * kappa.max())[0] if kappa.max() > 0 else np.array([0])
    force, fedges = _wall_steps(sols["min_energy_force"])
    f_on = np.nonzero(force > 0.01 * force.max())[0]
    ftb = sols["min_energy_force"].table
    fop = (ftb["phase"] == 2) & (ftb["t_s"] > 0)
    ratio = ftb["Vw_m_s"][fop] / ftb["Vc_m_s"][fop]
    at_bound = np.nonzero(ratio >= ratio.max() - 0.01)[0]
    fu = sols["min_energy_full_lunge"].intervals
    pre_t0, pre_t1, pre_u, _ = fu["pre"]
    pre_edges = sols["min_energy_full_lunge"].edges("pre")
    on_pre = np.nonzero(pre_u > 0.01 * max(float(pre_u.max()), 1.0))[0]
    pp = variants["shove_per_phase"].intervals
    fit = sols["fit_drag"]
    fit_rows = []
    for path, true in (("drag.CD2", 0.9), ("drag.CD34", 0.6)):
        fp = fit.free_parameters[path]
        se = fp["std_error"]
        z = (fp["value"] - true) / se if se else float("nan")
        fit_rows.append(f"| {path} | {true} | {fp['value']:.4f} | {_fmt(se, '.4f')} | {z:+.2f} |")
    imp = plug["impulse"]
    zb = plug["zero_buffer"]
    fair = [v["shove_reacceleration"], v["force_reacceleration"], v["full_lunge_reacceleration"]]

    def total(r: dict[str, Any]) -> float:
        return r["thrust"] + r["engulfment"] + r["reacceleration"]

    best_fair = min(fair, key=total)
    return {
        "tolerances": _tolerances_text(),
        "checks_table": _checks_table(list(rows.values())),
        "energy_table": _energy_table([sh, fo, fl, r40, r50]),
        "fair_table": _energy_table([*fair, r40, r50]),
        "variants_table": _checks_table(list(vrows.values())),
        "variants_energy": _energy_table(list(vrows.values())),
        "sh_J": sh["J"], "fo_J": fo["J"], "fl_J": fl["J"], "r40_J": r40["J"], "r50_J": r50["J"],
        "sh_status": sh["status"], "fo_status": fo["status"], "fl_status": fl["status"],
        "kappa_max": float(kappa.max()), "kappa_on": float(edges[on[0]]),
        "kappa_off": float(edges[on[-1] + 1]), "sh_thrust": sh["thrust"],
        "sh_on_bounds": _on_bounds_share(sols["min_energy_shove"]),
        "sh_plug": sh["plug_s"], "r40_plug": r40["plug_s"],
        "fo_Fmax": fo["F_BC_max"] / 1000, "fo_on": float(fedges[f_on[0]]) if f_on.size else 0.0,
        "fo_off": float(fedges[f_on[-1] + 1]) if f_on.size else 0.0,
        "fo_vw_ratio": float(ratio.max()),
        "fo_t_bound": float(ftb["t_s"][fop][at_bound[0]]) if at_bound.size else float("nan"),
        "fo_Vc_end": fo["Vc_end"], "fo_Mw_end": fo["Mw_end"], "fo_plug": fo["plug_s"],
        "sh_Vc_end": sh["Vc_end"], "r40_Vc_end": r40["Vc_end"], "r50_Vc_end": r50["Vc_end"],
        "fl_Vc_open": fl["Vc_open"], "fl_thrust": fl["thrust"], "fl_engulfment": fl["engulfment"],
        "fl_pre_on": float(pre_edges[on_pre[0]]) if on_pre.size else float("nan"),
        "fl_pre_max": float(pre_u.max()) / 1000,
        "sh_total": total(sh), "fo_total": total(fo), "r40_total": total(r40),
        "r50_total": total(r50),
        "shf_total": total(fair[0]), "fof_total": total(fair[1]), "flf_total": total(fair[2]),
        "shf_Vc_end": fair[0]["Vc_end"], "fof_Vc_end": fair[1]["Vc_end"],
        "best_fair": best_fair["name"], "best_fair_total": total(best_fair),
        "best_fair_saving": 100 * (1 - total(best_fair) / total(r40)),
        "nr_status": v["force_no_rate_limit"]["status"], "nr_J": v["force_no_rate_limit"]["J"],
        "nr_why": v["force_no_rate_limit"]["why"] or "all checks passed",
        **_early_push(variants["force_no_buffer"]),
        **_first_pulse(sols["min_energy_force"]),
        "nb_status": v["force_no_buffer"]["status"], "nb_J": v["force_no_buffer"]["J"],
        "nb_why": v["force_no_buffer"]["why"] or "all checks passed",
        "ns_status": v["force_no_buffer_steps"]["status"],
        "ns_why": v["force_no_buffer_steps"]["why"] or "all checks passed",
        "ni_status": v["force_no_inflow"]["status"], "ni_J": v["force_no_inflow"]["J"],
        "ni_plug": v["force_no_inflow"]["plug_s"],
        "ni_why": v["force_no_inflow"]["why"] or "all checks passed",
        "nn_status": v["force_no_rate_no_inflow"]["status"],
        "nn_J": v["force_no_rate_no_inflow"]["J"],
        "nn_why": v["force_no_rate_no_inflow"]["why"] or "all checks passed",
        "pp_k_open": float(pp["opening"][3][0]), "pp_k_close": float(pp["closing"][3][0]),
        "pp_J": v["shove_per_phase"]["J"],
        "pp_saving": 100 * (1 - sh["J"] / v["shove_per_phase"]["J"]),
        "rf_Vw": v["shove_reflux_half"]["Vw_end"], "rf_J": v["shove_reflux_half"]["J"],
        "sh_Vw_end": sh["Vw_end"],
        "es_J": v["shove_end_speed"]["J"], "es_status": v["shove_end_speed"]["status"],
        "imp_F": ", ".join(f"{r['F0_kN']:.1f}" for r in imp),
        "imp_n": "/".join(str(r["n"]) for r in imp),
        "imp_Ns": ", ".join(f"{r['impulse_Ns']:.0f}" for r in imp),
        "buf_kg": "/".join(str(b["kg"]) for b in plug["buffers"]),
        "buf_J": "/".join(f"{b['J']:.0f}" for b in plug["buffers"]),
        "knife": ", ".join(f"{v:.2f} m ({k})" for k, v in plug["knife_edge_L_m"].items()),
        "knife_spread": max(plug["knife_edge_L_m"].values())
        - min(plug["knife_edge_L_m"].values()),
        "plug_replay_1e3": plug["replay_L_m"][1e-3], "plug_replay_1e4": plug["replay_L_m"][1e-4],
        "plug_status": rows["exploit_plug"]["status"], "plug_why": rows["exploit_plug"]["why"],
        "plug_J": rows["exploit_plug"]["J"],
        "zb_J": " → ".join(f"{r['J']:.0f}" for r in zb),
        "zb_status": ", ".join(f"{r['n']}: {r['status']}" for r in zb),
        "zb_mesh": ", ".join(_fmt(r["mesh"], "+.0%") for r in zb),
        "inf_why": (sols["infeasible_fill30"].most_violated() or {}).get("constraint", "–"),
        "inf_status": rows["infeasible_fill30"]["status"],
        "dL_on": consistency["dL_on"], "dVc_on": 100 * consistency["dVc_on"],
        "dL_off": consistency["dL_off"], "dVc_off": 100 * consistency["dVc_off"],
        "fit_rows": "\n".join(fit_rows), "fit_chi2": fit.terms["tracking"],
    }


STUDIES.update({
    # Longest first: the workers take them in this order.
    "headline": lambda problems_dir, out, progress: _headline_study(problems_dir, progress),
    "force_mesh": lambda problems_dir, out, progress: _force_mesh_study(problems_dir),
    "species": _species_study,
    "plug": lambda problems_dir, out, progress: _plug_artefact(problems_dir),
    "prescribed": lambda problems_dir, out, progress: _prescribed_check(problems_dir),
})
