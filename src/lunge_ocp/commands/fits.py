"""``lunge-ocp fit-records PROBLEM RECORDS.csv``: the BLFm fitted to every lunge of a record.

Exit status: 0 every lunge ``converged`` (replay confirmed); 3 some lunge
did not (its row says why; the output folder is still written); 2 bad input
(the problem file, the records file, an argument).
"""

from __future__ import annotations

import argparse
import sys
from functools import partial
from pathlib import Path

from ..core.errors import EXIT_NOT_CONVERGED, EXIT_OK, UsageError
from ..core.vocabulary import EXECUTORS
from ..fit.compare_settings import GAIN_MARGIN, THRUST_MODES
from ..fit.opening import SEARCH_S, SMOOTH_S
from .arguments import (
    add_executor_arguments,
    add_output_arguments,
    add_problem_arguments,
    check_workers,
)

__all__ = ["add_commands"]


def _cmd_fit_records(args: argparse.Namespace) -> int:
    ids = _lunge_ids(args.lunges)
    for name in ("search_s", "smooth_s"):
        value = getattr(args, name)
        if value is not None and (not value > 0 or value == float("inf")):
            raise UsageError(f"--{name.replace('_', '-')} = {value}: expected a time > 0 s")
    check_workers(args.workers)
    if not 1 <= args.compare_margin < float("inf"):
        raise UsageError(f"--compare-margin = {args.compare_margin}: expected a number ≥ 1 "
                         "(the fitted gains must lie within the bounds)")
    # The fits (CasADi, scipy) load when the command runs, not for its --help: core.lazy.
    from ..fit.optimal_compare import compare_optimal, report_defects, write_optimal_files
    from ..fit.run import fit_records, write_fit_folder
    from ..inputs.output import check_output, default_output
    from .fit_report import write_report

    out = args.out if args.out is not None else default_output(Path("out") / "fits",
                                                               args.file.stem, args.overrides)
    inputs = [args.file, args.records]
    check_output(out, inputs, args.overwrite)  # before the fits, not after
    run = fit_records(args.file, args.records, args.overrides, ids, args.executor,
                      args.workers, args.search_s, args.smooth_s,
                      forecast=not args.no_forecast)
    note = run.records.notice()
    if note:
        print(f"note: {note}", file=sys.stderr)
    comp = compare_optimal(run, args.compare_thrust, args.compare_margin, executor=args.executor,
                           workers=args.workers) if args.compare_optimal else None
    write_fit_folder(run, out, figures=not args.no_figures, overwrite=args.overwrite,
                     inputs=inputs, extra=None if comp is None else partial(
                         write_optimal_files, comp, figures=not args.no_figures))
    compare_ok = comp is None or report_defects(comp, out)
    if args.report:
        write_report(out, args.time_scales, executor=args.executor)
    s = run.summary()
    c = s["status_counts"]
    rms = s["rms_m_s"].get("median")
    best = _best_out_of_sample(s["comparison"])
    print(f"{run.problem.name}: {c['converged']}/{s['lunges']} lunges converged (replay "
          f"confirmed), median RMS {rms:.3f} m/s, {s['lunges_at_bound']} with a parameter at "
          f"a bound; {best}; {run.wall_s:.1f} s on {run.workers} "
          f"{run.executor} worker(s) -> {out}" if rms is not None else
          f"{run.problem.name}: 0/{s['lunges']} lunges converged -> {out}")
    return EXIT_OK if c["converged"] == s["lunges"] and compare_ok else EXIT_NOT_CONVERGED


def _best_out_of_sample(comparison: list[dict]) -> str:
    """``best out of sample: MODEL (SCHEME RMS)`` over the forecast and LODO rows."""
    rows = [r for r in comparison if r["scheme"] != "in_sample"]
    if not rows:
        return "no out-of-sample scheme"
    b = min(rows, key=lambda r: r["median_rms_m_s"])
    return f"best out of sample: {b['model']} ({b['scheme']}, median {b['median_rms_m_s']:.3f} m/s)"


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("fit-records",
                       help="fit the BLFm to every lunge of a speed-records CSV (one OCP each)")
    add_problem_arguments(p, "fit problem file (YAML, an ocp: section with a tracking term)")
    p.add_argument("records", type=Path,
                   help="CSV with columns lunge, t_s, speed_m_s: a path, or a shipped file by "
                   "name, e.g. tags/blue_whale_lunges (`lunge-ocp sets`)")
    add_output_arguments(p, None, "out/fits/STEM, or out/fits/STEM-HASH8 with --set")
    add_executor_arguments(p, "the fits")
    p.add_argument("--lunges", default=None, help="comma-separated lunge ids (default: all)")
    p.add_argument("--search-s", type=float, default=None,
                   help=f"mouth opening: search within ± this of the label, s (default: the "
                        f"file's fit.opening.search_s, else {SEARCH_S:g})")
    p.add_argument("--smooth-s", type=float, default=None,
                   help=f"mouth opening: running-mean width before the search, s (default: "
                        f"fit.opening.smooth_s, else {SMOOTH_S:g})")
    p.add_argument("--no-forecast", action="store_true",
                   help="skip the forecast scheme (halves the BLFm fits)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--report", action="store_true", help="also write REPORT.md into the folder")
    p.add_argument("--time-scales", type=_floats, default=(),
                   help="with --report: profile the fit over these mouth.time_scale values")
    p.add_argument("--compare-optimal", action="store_true",
                   help="also solve each fitted lunge's minimum-energy problem: optimal.csv, "
                        "optimal_controls.png (exit 3 if an optimum costs more than the fit)")
    p.add_argument("--compare-thrust", choices=THRUST_MODES, default="prescribed",
                   help="with --compare-optimal: thrust as in the fit, or free within "
                        "[0, max prescribed] (default prescribed)")
    p.add_argument("--compare-margin", type=float, default=GAIN_MARGIN,
                   help="with --compare-optimal: the free gain's upper bound over the larger "
                        f"fitted gain, ≥ 1 (default {GAIN_MARGIN:g}: the smallest bound that "
                        "contains the fitted lunge)")
    p.set_defaults(func=_cmd_fit_records)

    p = sub.add_parser("fit-report",
                       help="write REPORT.md into a fit-records folder (optionally profiling τ)")
    p.add_argument("folder", type=Path, help="a fit-records output folder")
    p.add_argument("--time-scales", type=_floats, default=(),
                   help="profile the fit over these mouth.time_scale values, e.g. 0.6,0.9,1.1")
    p.add_argument("--profile-every", type=int, default=4,
                   help="the profile refits every n-th lunge (default 4)")
    p.add_argument("--executor", choices=EXECUTORS, default="processes")
    p.set_defaults(func=_cmd_fit_report)


def _lunge_ids(text: str | None) -> list[str] | None:
    """``--lunges a,b``: the ids; ``None`` (every lunge) when the option is not given."""
    if text is None:
        return None
    ids = [s.strip() for s in text.split(",") if s.strip()]
    if not ids:
        raise UsageError(f"--lunges = {text!r}: expected comma-separated lunge ids (it names "
                         "none; leave the option out to fit every lunge)")
    return ids


def _floats(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected numbers separated by commas") from None
    if not all(0 < v <= 10 for v in values):
        raise argparse.ArgumentTypeError(f"{text!r}: expected time scales in (0, 10]")
    return values


def _cmd_fit_report(args: argparse.Namespace) -> int:
    from .fit_report import read_fit_folder, write_report  # deferred: core.lazy

    if args.profile_every < 1:
        raise UsageError(f"--profile-every = {args.profile_every}: expected an integer ≥ 1")
    read_fit_folder(args.folder)  # every check before any work (the profile refits)
    path = write_report(args.folder, args.time_scales, args.profile_every, args.executor)
    print(f"-> {path}")
    return EXIT_OK
