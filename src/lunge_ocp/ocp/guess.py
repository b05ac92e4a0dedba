"""Initial guesses: a forward simulation of a prescribed run, or a saved solution (warm start).

Why a simulation: a flat guess (constant states) is far from the dynamics and
costs Ipopt hundreds of iterations; a simulated run of the paper (say run
1040) already fills the cavity near closure and satisfies the dynamics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..api import simulate
from ..forces import WALL_FORCE_LAWS
from ..model import wall_force_at
from .declaration import WALL_PARAMETRISATIONS, OcpProblem

__all__ = ["Guess", "initial_guess", "flat_guess"]


@dataclass
class Guess:
    """Time series (``t`` from mouth opening) that states and controls are sampled from."""

    t: np.ndarray
    series: dict[str, np.ndarray]  # Vc, Vw, L, Mw, thrust, wall (the OCP's control), F_BC
    phase: np.ndarray | None = None  # phase code per row (warm start), else None
    free: dict[str, float] | None = None  # free-parameter values (warm start)

    def _rows(self, mesh: Any) -> np.ndarray:
        if self.phase is None:
            return np.arange(self.t.size)
        from .transcription import PHASE_CODES

        rows = np.nonzero(self.phase == PHASE_CODES[mesh.name])[0]
        return rows if rows.size else np.arange(self.t.size)

    def states(self, mesh: Any, times: np.ndarray) -> dict[str, np.ndarray]:
        rows = self._rows(mesh)
        tt = self.t[rows]
        return {k: np.interp(times, tt, self.series[k][rows]) for k in ("Vc", "Vw", "L", "Mw")}

    def control(self, kind: str, mesh: Any, mids: np.ndarray) -> np.ndarray:
        rows = self._rows(mesh)
        tt = self.t[rows]
        y = self.series["thrust" if kind == "thrust" else "wall"][rows]
        if self.phase is not None:
            # A saved solution is piecewise constant: the row nearest each midpoint.
            idx = np.clip(np.searchsorted(tt, mids), 0, tt.size - 1)
            return y[idx]
        # Interval means of the simulated series.
        edges = np.concatenate([[mesh.t0], 0.5 * (mids[1:] + mids[:-1]), [mesh.t1]])
        out = np.empty(mids.size)
        for k in range(mids.size):
            sel = (tt > edges[k]) & (tt <= edges[k + 1])
            out[k] = np.mean(y[sel]) if np.any(sel) else np.interp(mids[k], tt, y)
        return out


def flat_guess(problem: OcpProblem) -> Guess:
    """Constant states and mid-range controls (the naive start; used when no run is named)."""
    p = problem.to_parameters()
    t = np.array([-problem.pre_engulfment.duration_s if problem.has_pre else 0.0, p.t_close])
    one = np.ones(2)
    wall = problem.ocp.controls.wall.bounds
    return Guess(t, {
        "Vc": one * float(p.Vc0), "Vw": one * 0.0, "L": one * 0.0,
        "Mw": one * max(float(p.buffer_mass), 1.0),
        "thrust": one * 0.0, "wall": one * 0.5 * (wall.opening[0] + wall.opening[1]),
        "F_BC": one * 0.0,
    })  # fmt: skip


def initial_guess(problem: OcpProblem) -> Guess:
    """The guess the problem file asks for: warm start, simulated run, or flat."""
    g = problem.ocp.initial_guess
    if g.warm_start is not None:
        from .solution import load_warm_start

        return load_warm_start(problem.resolve_path(g.warm_start))
    if g.run is None:
        return flat_guess(problem)
    from .transcription import load_guess_problem

    fwd = load_guess_problem(problem)
    res = simulate(fwd, g.dt_s)
    s = res.series
    law = WALL_PARAMETRISATIONS[problem.ocp.controls.wall.parametrisation]
    fp = fwd.to_parameters()
    if law == "constant":
        wall = s["F_BC"].copy()
    elif law == fp.wall_law:
        opening = s["t"] <= fp.t_max
        wall = np.where(opening, float(fp.gain_opening), float(fp.gain_closing))
        wall = wall * np.ones_like(s["t"])
    else:
        wall = _gain_from_force(law, s, fp)
    series = {"Vc": s["Vc"], "Vw": s["Vw"], "L": s["L"], "Mw": s["Mw"],
              "thrust": s["thrust"], "wall": wall, "F_BC": s["F_BC"]}
    return Guess(s["t"], series)


def _gain_from_force(law: str, s: dict[str, np.ndarray], p: Any) -> np.ndarray:
    """Invert a wall law for its gain along a simulated run (where it is defined).

    Every law but the compliant one is linear in its gain, so the gain is
    ``F_BC`` divided by the law evaluated with a unit gain.
    """
    if law not in WALL_FORCE_LAWS or not WALL_FORCE_LAWS[law].linear_in_gain:
        raise ValueError(f"no gain inversion for {law} ({sorted(WALL_FORCE_LAWS)})")
    unit = wall_force_at(p.with_values(wall_law=law), 1.0, s["Ac"], s["Vc"], s["Vw"], s["Mw"])
    with np.errstate(all="ignore"):
        gain = np.where(np.abs(unit) > 1e-9, s["F_BC"] / unit, 0.0)
    gain[~np.isfinite(gain)] = 0.0
    return gain if math.isfinite(float(np.sum(gain))) else np.zeros_like(gain)
