"""``lunge-ocp bench``: the package's timings as one JSON object.

``startup``, ``simulate``, ``batch_ratio`` and ``batch`` are the engine's
(:mod:`lunge_ocp.commands.sweep_bench`: start-up against ``import numpy``, a forward run
end to end at three time steps (and at the finest with every step written), the batch
against the scalar C loop measured in the same call).  The command composes the
benchmarks of three layers, so it lives above them:
``ocp`` and ``mesh_consistency`` (:func:`lunge_ocp.commands.ocp_bench.run_bench`), ``batch``
and ``sobol`` (:mod:`lunge_ocp.commands.sweep_bench`) and ``fits`` (every shipped tag
lunge fitted, :func:`lunge_ocp.commands.fit_bench.fits_bench`).  It prints figures; it
asserts nothing (the bars are stated in the README).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from ..core.errors import EXIT_OK, UsageError
from ..core.progress import note
from .arguments import check_at_least_one
from .optimal_control import reference_problems

__all__ = ["add_commands"]


#: The members of the report, in order; ``--only`` picks some.
MEMBERS = ("startup", "simulate", "batch", "sobol", "ocp", "fits")


def _cmd_bench(args: argparse.Namespace) -> int:
    only = set(args.only or MEMBERS)
    check_at_least_one("--rounds", args.rounds)
    # Rounds of every side-by-side measurement (each member's own default without --rounds).
    rounds = {} if args.rounds is None else {"rounds": args.rounds}
    problems = reference_problems(args.problems)
    if not problems.is_dir():  # before any work or progress line
        raise UsageError(f"--problems {problems}: expected a folder of the reference OCP files")
    # The members (the engine, CasADi, the fits) load when the command runs: core.lazy.
    from .fit_bench import fits_bench
    from .ocp_bench import run_bench
    from .sweep_bench import batch_ratio, batch_rows, simulate_rows, sobol_rows, startup_rows

    # Where it was measured: a machine shared with other work inflates the wall times.
    report: dict = {"machine": {"cpus": os.cpu_count(), "load_average": list(os.getloadavg())}}
    if "startup" in only:
        note("bench: start-up")
        report["startup"] = startup_rows()
    if "simulate" in only:
        note("bench: forward runs at three time steps")
        report["simulate"] = simulate_rows(**rounds)
    if "batch" in only:
        note("bench: batch simulation")
        report["batch_ratio"] = batch_ratio(**rounds)
        report["batch"] = batch_rows()
    if "sobol" in only:
        note("bench: Sobol sweep")
        report["sobol"] = sobol_rows()
    if "ocp" in only:
        note("bench: the reference optimal-control problems")
        ocp = run_bench(problems, baseline=args.baseline,
                        sizes=tuple(args.intervals) if args.intervals else (60, 120, 240),
                        **rounds)
        # One machine entry: the OCP member's (Python, platform) beside the load seen here.
        report["machine"] = {**ocp.pop("machine", {}), **report["machine"]}
        report.update(ocp)
    # The shipped tag lunges fitted (problems/tags beside problems/ocp).
    if "fits" in only and args.fits_lunges != 0:
        note("bench: fits of the shipped tag lunges")
        # The bar scales with this machine's scalar C loop (measured here if not above).
        ratio = report.get("batch_ratio") or batch_ratio(n_batched=1000)
        rate = (ratio.get("scalar_c_1_core") or {}).get("runs_per_cpu_s")
        report["fits"] = fits_bench(reference_problems(args.problems).parent / "tags",
                                    lunges=args.fits_lunges, scalar_runs_per_cpu_s=rate)
    print(json.dumps(report, indent=None if args.compact else 2))
    return EXIT_OK


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "bench", help="time start-up, forward runs, the batch, the reference OCPs, fits (JSON)"
    )
    p.add_argument("--problems", type=Path, default=None,
                   help="folder of the reference OCP files (default: the shipped problems/ocp)")
    p.add_argument("--baseline", action="store_true",
                   help="also time a plain unscaled, flat-guess CasADi Opti transcription")
    p.add_argument("--intervals", type=int, nargs="+", default=None, help="mesh sizes")
    p.add_argument("--compact", action="store_true", help="one-line JSON")
    p.add_argument("--only", nargs="+", choices=MEMBERS, default=None,
                   help="report only these members (default: all)")
    p.add_argument("--rounds", type=int, default=None,
                   help="rounds of each side-by-side measurement (the forward runs, the batch "
                   "against the scalar loop, solve against simulate; best round each; default "
                   "3, 5 and 3)")
    p.add_argument("--fits-lunges", type=int, default=None,
                   help="the fits member: fit-records on the first N shipped tag lunges "
                   "(default all 112; 0 skips it)")
    p.set_defaults(func=_cmd_bench)
