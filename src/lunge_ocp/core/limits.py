"""Caps on the work one input can cause, checked before the work starts.

Each cap bounds the time and memory of a command whatever its input; an input
beyond a cap is bad input (exit 2) with one line naming the cap.  :data:`CAPS` is the
one list of them, with their reasons; the documentation's table of caps is generated from
it (``docs/update_tables.py``), so a cap added here is documented there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = [
    "CAPS",
    "Cap",
    "MAX_COLLOCATION_POINTS",
    "MAX_DEPTH",
    "MAX_EXTENDS",
    "MAX_FILE_BYTES",
    "MAX_NODES",
    "MAX_OCP_SWEEP_RUNS",
    "MAX_SAMPLES",
    "MAX_STEPS",
    "MAX_SWEEP_CELLS",
    "MAX_SWEEP_RUNS",
    "MAX_VALUE_CHARS",
    "caps_markdown",
]

MAX_STEPS = 1_000_000
MAX_SWEEP_RUNS = 2_000_000
MAX_SWEEP_CELLS = 20_000_000
MAX_OCP_SWEEP_RUNS = 10_000
MAX_SAMPLES = 1_000_000
MAX_COLLOCATION_POINTS = 12_000
# The YAML reader's (:mod:`lunge_ocp.core.yaml_io`) and the problem loader's, here so that
# every cap is in one list.
MAX_FILE_BYTES = 2_000_000
MAX_VALUE_CHARS = 100_000
MAX_DEPTH = 32
MAX_NODES = 200_000
MAX_EXTENDS = 16


@dataclass(frozen=True)
class Cap:
    """One cap: what it bounds, its value and unit, and why it is where it is."""

    name: str
    what: str
    value: int
    unit: str
    why: str


#: Every cap on the work of one input, in the order the documentation lists them.
CAPS: tuple[Cap, ...] = (
    Cap("MAX_STEPS", "steps of one run", MAX_STEPS, "steps",
        "dt ≥ (stage-1 duration + t_close) / cap: 5.9 µs for the paper's 5.9 s lunge, whose "
        "runs take 600 steps (dt = 0.01 s). A sweep row beyond it is a failed row, never a "
        "hang."),
    Cap("MAX_FILE_BYTES", "problem file size", MAX_FILE_BYTES, "bytes",
        "a problem file is a few kilobytes; a 50,000-row area table still fits"),
    Cap("MAX_DEPTH", "nesting depth", MAX_DEPTH, "levels",
        "far deeper than any path of the schema"),
    Cap("MAX_NODES", "values after alias expansion", MAX_NODES, "values",
        "a \"billion laughs\" anchor bomb of a few lines stops here, before it expands"),
    Cap("MAX_EXTENDS", "files of an `extends` chain", MAX_EXTENDS, "files",
        "a chain that long is a loop or a mistake"),
    Cap("MAX_VALUE_CHARS", "one `--set` value", MAX_VALUE_CHARS, "characters", ""),
    Cap("MAX_SWEEP_RUNS", "runs of a simulation sweep", MAX_SWEEP_RUNS, "runs", ""),
    Cap("MAX_SWEEP_CELLS", "cells of `results.csv`", MAX_SWEEP_CELLS, "cells",
        "runs × (inputs + outputs + 2); the file is read back whole for the summary, "
        "indices and figures"),
    Cap("MAX_OCP_SWEEP_RUNS", "runs of an optimal-control sweep", MAX_OCP_SWEEP_RUNS, "solves",
        "each a solve with its checks"),
    Cap("MAX_SAMPLES", "`sweep.samples`", MAX_SAMPLES, "samples",
        "a Sobol design has N·(D + 2) runs, also under the two caps above"),
    Cap("MAX_COLLOCATION_POINTS", "collocation points of one solve", MAX_COLLOCATION_POINTS,
        "points", "intervals × degree summed over the phases; the mesh check solves twice "
        "as many"),
)  # fmt: skip


def caps_markdown(notes: dict[str, str] | None = None) -> str:
    """The table of :data:`CAPS` (Markdown), ``notes`` (cap name → text) appended to a why.

    Parameters
    ----------
    notes : dict of str to str, optional
        Figures computed elsewhere (e.g. from the shipped problems or the benchmarks) that
        the table adds to a cap's reason.

    Returns
    -------
    str
    """
    notes = notes or {}
    rows = ["| cap | value | why |", "|---|---|---|"]
    for cap in CAPS:
        why = "; ".join(t for t in (cap.why, notes.get(cap.name, "")) if t)
        rows.append(f"| {cap.what} | {cap.value:,} {cap.unit} | {why} |")
    return "\n".join(rows)


def steps_needed(span_s: float, dt_s: float) -> int:
    """Steps of a run of ``span_s`` seconds at ``dt_s`` (as :func:`simulate.max_steps` counts)."""
    return int(math.ceil(span_s / dt_s)) + 2


def step_cap_message(span_s: float, dt_s: float) -> str | None:
    """``None`` when a run of ``span_s`` at ``dt_s`` is within :data:`MAX_STEPS`, else why not."""
    if steps_needed(span_s, dt_s) <= MAX_STEPS:
        return None
    return (f"a time step ≥ {span_s / (MAX_STEPS - 2):.3g} s (the cap of {MAX_STEPS:,} steps "
            f"over this run's {span_s:.4g} s; {steps_needed(span_s, dt_s):,} asked)")  # fmt: skip


def collocation_points(transcription: object, intervals: int | None = None) -> int:
    """An upper bound on the collocation points of one solve (intervals × degree, every phase)."""
    t = transcription
    degree = max(d for d in (t.degree, getattr(t, "opening_degree", None),
                             getattr(t, "closing_degree", None)) if d is not None)  # fmt: skip
    n_eng = int(intervals) if intervals is not None else int(t.intervals)
    split = [getattr(t, "opening_intervals", None), getattr(t, "closing_intervals", None)]
    if intervals is None and None not in split:
        n_eng = max(n_eng, int(split[0]) + int(split[1]))
    pre_degree = getattr(t, "pre_degree", None) or t.degree
    return n_eng * degree + int(t.pre_intervals) * pre_degree


def collocation_cap_message(transcription: object, intervals: int | None = None) -> str | None:
    """``None`` within :data:`MAX_COLLOCATION_POINTS`, else the one-line reason."""
    n = collocation_points(transcription, intervals)
    if n <= MAX_COLLOCATION_POINTS:
        return None
    return (f"at most {MAX_COLLOCATION_POINTS:,} collocation points, intervals × degree over "
            f"every phase (the cap on intervals × degree; {n:,} asked)")
