"""``lunge-ocp sweep``, ``lunge-ocp sensitivity`` and ``lunge-ocp check-backends``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..core.errors import EXIT_NOT_CONVERGED, EXIT_OK, UsageError
from ..core.parameter_sets import shipped_folder
from ..core.vocabulary import EXECUTORS
from .arguments import add_output_arguments, add_problem_arguments, cores

__all__ = ["add_commands"]


def _cmd_sweep(args: argparse.Namespace) -> int:
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers = {args.workers}: expected at least 1")
    # The sweeps (the engine, CasADi) load when the command runs, not for its --help.
    from ..inputs.output import default_output
    from ..sweep.design import load_sweep
    from ..sweep.runner import run_sweep

    plan = load_sweep(args.file, args.overrides)
    out = args.out if args.out is not None else default_output(Path("out") / "sweeps",
                                                               args.file.stem, args.overrides)
    executor = "dask" if args.scheduler else args.executor
    summary = run_sweep(plan, out, executor=executor, workers=args.workers,
                        scheduler=args.scheduler, resume=args.resume,
                        progress=None if not args.quiet else False,
                        figures=not args.no_figures, overwrite=args.overwrite)  # fmt: skip
    rate = summary.get("runs_per_s")
    rate_s = f", {rate:,.0f} runs/s" if rate else ""
    terms = summary.get("terminations", {})
    print(
        f"{plan.name}: {summary['runs']} runs ({summary['failures']} failed) in "
        f"{summary['wall_s']:.2f} s{rate_s} [{summary['executor']}, {summary['workers']} workers]"
        + (f"; {', '.join(f'{k} {v}' for k, v in terms.items())}" if terms else "")
        + f" -> {out}"
    )
    return EXIT_OK


def _cmd_sensitivity(args: argparse.Namespace) -> int:
    from ..inputs.output import check_output, default_output  # deferred: core.lazy
    from ..sweep.sensitivity import sensitivity_command

    out = args.out if args.out is not None else default_output(Path("out") / "sensitivity",
                                                               args.file.stem, args.overrides)
    check_output(out, [args.file], args.overwrite)  # before the work, not after
    text = sensitivity_command(args.file, args.overrides, out, figures=not args.no_figures,
                               fd_check=args.check, overwrite=args.overwrite)  # fmt: skip
    print(text)
    return EXIT_OK


def _cmd_check_backends(args: argparse.Namespace) -> int:
    if args.samples < 1:
        raise UsageError(f"--samples = {args.samples}: expected at least 1")
    from ..sweep.agreement import check_backends  # deferred: core.lazy

    report = check_backends(args.problems, args.samples, args.seed)
    print(json.dumps(report, indent=None if args.compact else 2))
    print(f"compiled vs numpy: {report['runs']:,} runs, largest relative difference "
          f"{report['max_rel_diff']:.2e} (documented {report['tolerance']:.0e}), "
          f"{report['label_mismatches']} different labels", file=sys.stderr)
    return EXIT_OK if report["within"] else EXIT_NOT_CONVERGED


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Register ``sweep`` and ``sensitivity`` on the ``lunge-ocp`` parser."""
    p = sub.add_parser(
        "sweep", help="run a sweep file (grid, list, LHS, Sobol, Morris) and write results.csv",
        description="Run every run of a sweep file (problems/sweeps/*.yaml). Writes results.csv "
        "(appended chunk by chunk; --resume finishes an interrupted sweep), summary.json, "
        "the indices the design asks for, and figures. --set applies to the sweep file "
        "(e.g. --set sweep.samples=256).",
    )  # fmt: skip
    add_problem_arguments(p, "sweep file (YAML, a sweep: section)")
    add_output_arguments(p, None, "out/sweeps/STEM, or out/sweeps/STEM-HASH8 with --set")
    p.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="processes",
        help="where the chunks run (default: local processes, one per core; the runs of an "
        "optimal-control sweep with warm_start: true form a chain and run in order)",
    )
    p.add_argument("--workers", type=int, default=None,
                   help=f"worker processes (default: the cores, {cores()} here)")
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="Dask scheduler, e.g. tcp://host:8786 (implies --executor dask)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue an interrupted sweep in --out instead of starting again",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_sweep)

    p = sub.add_parser(
        "sensitivity",
        help="exact local sensitivities of one run (AD through the simulation), tornado chart",
        description="Derivatives and elasticities of a run's outputs with respect to every "
        "numeric input, by automatic differentiation through the Euler-Cromer simulation "
        "(CasADi), the termination event located within its step.",
    )  # fmt: skip
    add_problem_arguments(p)
    add_output_arguments(p, None, "out/sensitivity/STEM, or out/sensitivity/STEM-HASH8 with --set")
    p.add_argument(
        "--check",
        action="store_true",
        help="also compare every derivative with central finite differences",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the tornado chart")
    p.set_defaults(func=_cmd_sensitivity)

    p = sub.add_parser(
        "check-backends",
        help="measure how closely the compiled batch kernel reproduces the numpy simulator",
        description="Runs drawn over every batched input's documented range (extremes "
        "included), then within a factor 3 and 1.5 of each paper run, simulated by both "
        "back-ends; prints the largest relative difference per output (JSON). Exit 3 if it "
        "exceeds the README's tolerance or a label differs.",
    )  # fmt: skip
    p.add_argument("--problems", type=Path,
                   default=shipped_folder("potvin2009") or Path("problems/potvin2009"))
    p.add_argument("--samples", type=int, default=2000, help="random runs per base and sampling")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--compact", action="store_true", help="one-line JSON")
    p.set_defaults(func=_cmd_check_backends)
