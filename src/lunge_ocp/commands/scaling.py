"""``lunge-ocp species-scaling SWEEP``: one length sweep per species, power laws fitted
(:mod:`lunge_ocp.sweep.species_scaling` does the work; it loads when the command runs)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..core.errors import EXIT_OK
from .arguments import add_output_arguments

__all__ = ["add_commands"]


def _cmd(args: argparse.Namespace) -> int:
    # The sweeps and matplotlib load when the command runs, not for its --help: core.lazy.
    from ..sweep.species_scaling import QUANTITIES, species_scaling

    out = args.out if args.out is not None else Path("out") / "sweeps" / "species_scaling"
    s = species_scaling(args.file, out, args.overwrite)
    for name, d in s["species"].items():
        f = d["fits"][QUANTITIES[0]]
        print(f"{name}: {d['valid']}/{d['runs']} lengths; engulfed mass ∝ L^"
              f"{f['exponent']:.2f}" if f else f"{name}: no valid length")
    print(f"-> {out}")
    return EXIT_OK


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("species-scaling",
                       help="run a length sweep for every rorqual preset and fit power laws")
    p.add_argument("file", type=Path, help="a sweep file over whale.length_m (species_scaling)")
    add_output_arguments(p, None, "out/sweeps/species_scaling")
    p.set_defaults(func=_cmd)
