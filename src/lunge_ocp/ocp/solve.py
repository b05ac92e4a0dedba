"""Solving an optimal lunge: transcription, Ipopt, the checks, the verdict, the folder.

:func:`solve_ocp` is the one entry point: it builds the guess and the
transcription, runs Ipopt, and then the checks that decide the status
(:mod:`.replay`): the replay in the simulator, the robustness replays and the
mesh doubling.  A problem Ipopt cannot solve is re-solved in *elastic* mode
(every switchable constraint of :data:`~.terms.CONSTRAINTS` relaxed by ℓ1
slacks, their sum minimised) to name the constraint that cannot hold.
:func:`solve_to_folder` writes ``summary.json``, ``solution.csv`` and the
figures, whatever the status.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from ..inputs.output import atomic_directory, write_csv, write_json
from ..physics.forces import WALL_FORCE_LAWS
from .declaration import OcpProblem, wall_law_of
from .fine_mesh import FineMesh, FineMeshInAdvance, can_fork, fine_intervals
from .guess import Guess, initial_guess
from .names import FRAGILE, MESH_UNCONVERGED, REPLAY_MISMATCH, SOLUTION_COLUMNS
from .replay import Replayer, mesh_control_change, replay, robustness
from .session import OcpSession
from .solution import OcpSolution

__all__ = ["solve_ocp", "diagnose_infeasibility", "solve_to_folder", "mesh_check",
           "write_solution"]


def _solve_once(problem: OcpProblem, guess: Guess, intervals: int | None = None,
                factor: int = 1, print_level: int | None = None,
                log: str | Path | None = None) -> OcpSolution:
    return OcpSession(problem, guess, intervals, factor, print_level=print_level,
                      log=log).solve()


def solve_ocp(problem: OcpProblem, intervals: int | None = None, print_level: int | None = None,
              log: str | Path | None = None, checks: bool = True,
              guess: Guess | None = None, parallel: bool = False) -> OcpSolution:
    """Transcribe and solve one problem, then the checks that decide its status.

    With ``checks`` (and the switches of ``ocp.solver``) a solution Ipopt
    accepted is replayed (``replay_mismatch``), perturbed (``fragile``) and
    solved on twice the intervals (``mesh_unconverged``); ``check_failure``
    is then the one-line reason.  Without ``checks`` the status is Ipopt's.

    ``parallel``: build the mesh check's NLP in a forked process while this one solves
    (:class:`~.fine_mesh.FineMeshInAdvance`; the same numbers, sooner on two cores).
    """
    guess = initial_guess(problem) if guess is None else guess
    ahead = None
    if parallel and checks and problem.ocp.solver.mesh_check and can_fork():
        ahead = FineMeshInAdvance(problem, guess, fine_intervals(problem, intervals))
    try:
        sol = _solve_once(problem, guess, intervals, print_level=print_level, log=log)
        if not sol.ipopt_converged:
            sol.diagnosis = diagnose_infeasibility(problem, intervals, guess)
            return sol
        if checks:
            run_checks(sol, ahead)
        return sol
    finally:
        if ahead is not None:
            ahead.close()


def run_checks(sol: OcpSolution, ahead: FineMeshInAdvance | None = None) -> None:
    """Replay, robustness and mesh check; the first that fails sets the status.

    ``ahead``: the fine NLP being built elsewhere (:func:`solve_ocp` with ``parallel``)."""
    opts = sol.problem.ocp.solver
    t0 = time.perf_counter()
    rp = Replayer(sol)
    failures: list[tuple[str, str]] = []
    if opts.replay:
        rep = replay(sol, rp)
        sol.replay_series = rep.pop("series")
        sol.replay = rep
        if not rep["ok"]:
            failures.append((REPLAY_MISMATCH, rep["reason"]))
    t1 = time.perf_counter()
    if opts.robustness:
        sol.robustness = robustness(sol, rp)
        sol.robustness["time_s"] = time.perf_counter() - t1
        if not sol.robustness["ok"]:
            failures.append((FRAGILE, sol.robustness["reason"]))
    if opts.replay:
        sol.replay["time_s"] = t1 - t0
    if opts.mesh_check:
        sol.mesh = mesh_check(sol, ahead)
        if not sol.mesh["ok"]:
            failures.append((MESH_UNCONVERGED, sol.mesh["reason"]))
    if failures:
        status, reason = failures[0]
        sol.status = status
        sol.check_failure = f"{status}: {reason}"


def control_integral_unit(problem: OcpProblem, kind: str) -> str:
    """The unit of a control's integral over time (the mesh check's measure of change):
    N·s for the thrust and a wall force, the wall law's gain unit times s for a gain."""
    if kind == "thrust":
        return "N·s"
    par = problem.ocp.controls.wall.parametrisation
    unit = WALL_FORCE_LAWS[wall_law_of(par)].gain_unit.split(" ")[0]
    if unit in ("(none)", "dimensionless"):
        return "s"
    return {"N": "N·s", "s^-2": "s^-1"}.get(unit, f"{unit}·s")


def mesh_check(sol: OcpSolution, ahead: FineMeshInAdvance | None = None) -> dict[str, Any]:
    """Solve again on twice the intervals (warm-started); objective and controls compared.

    ``ahead``: the fine NLP built in advance elsewhere; where it gives no result, the fine
    NLP is built here (the same numbers either way)."""
    tr = sol.transcription
    tol = sol.problem.ocp.solver.tolerances
    n_eng = sum(m.n for m in tr.meshes if m.name != "pre")
    fine = ahead.result(sol.as_guess()) if ahead is not None and ahead.n_eng == n_eng else None
    if fine is None:
        fine = FineMesh.of(_solve_once(sol.problem, sol.as_guess(), n_eng, factor=2))
    denom = max(abs(sol.objective_J), 1e-12)
    rel = float((fine.objective_J - sol.objective_J) / denom)
    controls = mesh_control_change(sol, fine)
    reason = None
    if not fine.ipopt_converged:
        reason = f"the doubled mesh ({2 * n_eng} intervals) did not converge ({fine.ipopt_status})"
    elif abs(rel) > tol.mesh_objective_rel:
        reason = (f"the objective changes by {rel:+.3g} (relative) from {n_eng} to {2 * n_eng} "
                  f"intervals: {sol.objective_J:.6g} J -> {fine.objective_J:.6g} J (tolerance "
                  f"{tol.mesh_objective_rel:g})")
    else:
        for kind, c in controls.items():
            if c["relative"] > tol.mesh_control_rel:
                unit = control_integral_unit(sol.problem, kind)
                reason = (f"the {kind} control changes by {c['max_interval_change']:.4g} {unit} "
                          f"over the interval {c['t0_s']:.3f}-{c['t1_s']:.3f} s from {n_eng} to "
                          f"{2 * n_eng} intervals, {100 * c['relative']:.3g} % of its integral "
                          f"(tolerance {100 * tol.mesh_control_rel:g} %)")
                break
    return {
        "ok": reason is None,
        "reason": reason,
        "intervals": fine.intervals_count,
        "status": fine.status,
        "iterations": fine.iterations,
        "objective_J": fine.objective_J,
        "relative_change": rel,
        "controls": controls,
        "L_end_m": fine.L_end_m,
        "free_parameters": fine.free_parameters,
    }


def diagnose_infeasibility(problem: OcpProblem, intervals: int | None, guess: Guess
                           ) -> dict[str, Any]:
    """Elastic re-solve: which switchable constraints need slack, by how much."""
    r = OcpSession(problem, guess, intervals, elastic=True, print_level=0).solve()
    tr = r.transcription
    out = {"elastic_status": r.status,
           "relaxed": tr.slack_report(r.z) if r.ipopt_converged else [],
           "note": "switchable constraints (" + ", ".join(tr.active) + ") relaxed by l1 "
                   "slacks; the dynamics, the model's domain (Vc ≥ 0, Mw ≥ 0) and the control "
                   "bounds kept hard"}
    if r.ipopt_converged:
        out["L_end_reachable_m"] = r.end_state()["L"]
    return out


def write_solution(sol: OcpSolution, folder: Path, figures: bool = True) -> None:
    """Write summary.json, solution.csv and figures into an existing folder."""
    write_json(folder / "summary.json", sol.summary())
    write_csv(folder / "solution.csv", {c: sol.table[c] for c in SOLUTION_COLUMNS})
    if figures:
        from .optimum_figures import plot_solution
        plot_solution(sol, folder)


def solve_to_folder(problem: OcpProblem, out: Path, intervals: int | None = None,
                    print_level: int | None = None, log: Path | None = None,
                    figures: bool = True, checks: bool = True,
                    overwrite: bool = False, parallel: bool = False) -> OcpSolution:
    """Solve, check and write the output folder atomically (whatever the status);
    ``parallel`` as :func:`solve_ocp`."""
    sol = solve_ocp(problem, intervals, print_level, log, checks, parallel=parallel)
    with atomic_directory(out, overwrite, kind="solve") as tmp:
        write_solution(sol, tmp, figures)
    return sol
