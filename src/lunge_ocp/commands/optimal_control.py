"""``lunge-ocp solve``, ``lunge-ocp make-record`` and ``lunge-ocp ocp-report``.

Exit status of ``solve``: 0 converged (Ipopt ``Solve_Succeeded`` or
``Solved_To_Acceptable_Level``); 3 not converged or infeasible — the output
folder is still written, ``summary.json`` naming the most violated
constraint; 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from ..core.errors import EXIT_NOT_CONVERGED, EXIT_OK, UsageError, one_line
from ..core.limits import collocation_cap_message
from ..core.parameter_sets import shipped_folder
from ..inputs.input_files import check_input_file
from .arguments import (
    add_executor_arguments,
    add_output_arguments,
    add_problem_arguments,
    check_workers,
)

__all__ = ["add_commands", "reference_problems"]


def _cmd_solve(args: argparse.Namespace) -> int:
    overrides = list(args.overrides)
    if args.warm_start is not None:
        # On the command line a relative path means the current folder (inside a problem
        # file, ocp.initial_guess.warm_start is relative to that file).
        check_input_file(args.warm_start, "a solution.csv of an earlier solve (a path "
                         "relative to the current folder)", "--warm-start")
        # Quoted (JSON is YAML 1.2): a path with ": " or " #" stays one string.
        overrides.append(f"ocp.initial_guess.warm_start={json.dumps(str(args.warm_start.resolve()))}")
    if args.intervals is not None and not 4 <= args.intervals <= 5000:
        raise UsageError(f"--intervals = {args.intervals}: expected an integer in [4, 5000]")
    # The loader (pydantic) and the solver (CasADi) load when the command runs: core.lazy.
    from ..inputs.output import check_output, default_output
    from ..ocp.declaration import load_ocp_problem
    from ..ocp.solve import solve_to_folder

    problem = load_ocp_problem(args.file, overrides)
    too_many = collocation_cap_message(problem.ocp.transcription, args.intervals)
    if args.intervals is not None and too_many:
        raise UsageError(f"--intervals = {args.intervals}: expected {too_many}")
    # --intervals and --warm-start change the answer as --set does: they name the folder too.
    named = [*overrides, *([f"ocp.transcription.intervals={args.intervals}"]
                           if args.intervals is not None else [])]  # fmt: skip
    out = args.out if args.out is not None else default_output(Path("out") / "ocp",
                                                               args.file.stem, named)
    check_output(out, [args.file, *([args.warm_start] if args.warm_start else [])],
                 args.overwrite)  # before the solve, not after
    if args.log is not None and (args.log.is_dir() or not args.log.parent.is_dir()):
        raise UsageError(f"--log {args.log}: expected a file path in an existing folder")
    print_level = 5 if args.verbose else None
    sol = solve_to_folder(problem, out, args.intervals, print_level, args.log,
                          figures=not args.no_figures, checks=not args.no_checks,
                          overwrite=args.overwrite, parallel=True)
    s = sol.summary()
    line = (f"{problem.name}: {sol.status} ({sol.ipopt_status}) in {sol.iterations} iterations, "
            f"{sol.solve_s:.3f} s; J = {sol.objective_J:.6g} J, L(t_close) = {s['L_end_m']:.3f} m, "
            f"Vc = {s['Vc_end_m_s']:.3f} m/s, Vw = {s['Vw_end_m_s']:.3f} m/s")
    if sol.replay:
        line += f"; replay L = {sol.replay['L_end_m']:.3f} m"
        if "L_end_extrapolated_m" in sol.replay:  # dt → 0 limit, and the dt replay's own error
            line += (f" (dt → 0: {sol.replay['L_end_extrapolated_m']:.3f} m, replay error "
                     f"{sol.replay['L_end_replay_error_m']:+.3f} m)")
    if sol.robustness:
        line += f"; robustness spread {sol.robustness['max_abs_deviation_m']:.3g} m"
    if sol.mesh:
        line += f"; mesh x2: ΔJ/J = {sol.mesh['relative_change']:+.2e}"
    for path, fp in sol.free_parameters.items():
        se = fp["std_error"]
        line += f"; {path} = {fp['value']:.4f}" + (f" ± {se:.4f}" if se is not None else "")
    print(f"{line} -> {out}")
    if sol.converged:
        return EXIT_OK
    if sol.check_failure:
        print(one_line(f"lunge-ocp: {problem.name}: {sol.check_failure}"), file=sys.stderr)
    else:
        worst = sol.most_violated()
        what = (f"most violated constraint: {worst['constraint']} (by {worst['violation']:.4g} "
                f"{worst['unit']})" if worst else "no constraint violated at the last iterate")
        print(one_line(f"lunge-ocp: {problem.name} did not converge ({sol.ipopt_status}); "
                       f"{what}"),
              file=sys.stderr)
    return EXIT_NOT_CONVERGED


def reference_problems(given: Path | None) -> Path:
    """``--problems``, or the shipped ``problems/ocp`` (found from any folder, installed or not)."""
    if given is not None:
        return Path(given)
    return shipped_folder("ocp") or Path("problems/ocp")


def _cmd_report(args: argparse.Namespace) -> int:
    problems = reference_problems(args.problems)
    check_workers(args.workers)
    from ..inputs.output import check_output  # deferred: core.lazy

    check_output(args.out, [problems], args.overwrite)  # before the report's imports
    from .ocp_report import write_report

    ok = write_report(problems, Path(args.out), progress=not args.quiet,
                      overwrite=args.overwrite, executor=args.executor, workers=args.workers)
    print(f"-> {Path(args.out) / 'REPORT.md'}")
    return EXIT_OK if ok else EXIT_NOT_CONVERGED


def _cmd_make_record(args: argparse.Namespace) -> int:
    for flag, v, ok, what in (("--sd", args.sd, math.isfinite(args.sd) and args.sd > 0,
                               "a finite noise standard deviation > 0 m/s"),
                              ("--dt", args.dt, math.isfinite(args.dt) and 0 < args.dt <= 0.05,
                               "a time step in (0, 0.05] s (the record is sampled at 1 s)"),
                              ("--seed", args.seed, 0 <= args.seed < 2**63,
                               "an integer seed >= 0")):
        if not ok:
            raise UsageError(f"{flag} = {v}: expected {what}")
    from ..inputs.output import check_output_file  # deferred: core.lazy
    from ..ocp.speed_record import make_speed_record

    check_output_file(args.out, [args.file], args.overwrite)

    rec = make_speed_record(args.file, args.out, sd_m_s=args.sd, seed=args.seed, dt_s=args.dt,
                            overrides=args.overrides)
    print(f"{len(rec['t_s'])} speeds (sd {args.sd:g} m/s, seed {args.seed}) -> {args.out}")
    return EXIT_OK


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("solve", help="solve an optimal-lunge problem (collocation + Ipopt)")
    add_problem_arguments(p)
    add_output_arguments(p, None, "out/ocp/STEM, or out/ocp/STEM-HASH8 with --set")
    p.add_argument("--intervals", type=int, default=None,
                   help="engulfment mesh intervals (ocp.transcription.intervals)")
    p.add_argument("--warm-start", type=Path, default=None,
                   help="a solution.csv of an earlier solve to start from (a path relative "
                   "to the current folder)")
    p.add_argument("--verbose", action="store_true", help="print Ipopt's iteration log")
    p.add_argument("--log", type=Path, default=None, help="write Ipopt's log to this file")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--no-checks", action="store_true",
                   help="skip the replay, the robustness replays and the mesh check")
    p.set_defaults(func=_cmd_solve)

    p = sub.add_parser("make-record",
                       help="synthetic 1 Hz speed record from a forward run, with seeded noise")
    add_problem_arguments(p)
    p.add_argument("--out", type=Path, required=True, help="CSV file to write")
    p.add_argument("--sd", type=float, default=0.05, help="noise standard deviation, m/s")
    p.add_argument("--seed", type=int, default=1040)
    p.add_argument("--dt", type=float, default=0.001, help="simulation time step, s")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    p.set_defaults(func=_cmd_make_record)

    p = sub.add_parser("ocp-report",
                       help="solve the reference OCPs and write results/ocp/REPORT.md")
    p.add_argument("--problems", type=Path, default=None,
                   help="folder of the reference OCP files (default: the shipped problems/ocp)")
    add_output_arguments(p, Path("results/ocp"), "results/ocp")
    add_executor_arguments(p, "the report's studies (bound sweeps, mesh and species studies)")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=_cmd_report)
