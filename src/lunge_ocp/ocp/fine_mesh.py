"""The mesh check's solve on twice the intervals, optionally built beside the first solve.

The mesh check (:func:`lunge_ocp.ocp.solve.mesh_check`) solves the problem again on a mesh
twice as fine, warm-started from the optimum, and compares objective and controls.
Building that NLP (its derivatives, the Ipopt solver) costs more than the first solve
does, and it needs nothing of the optimum: the start is a value of the session
(:meth:`~lunge_ocp.ocp.session.OcpSession.solve` with a guess), not of its structure.
So :class:`FineMeshInAdvance` builds it in a forked process while this one builds and
solves the first NLP, then hands it the optimum as the start and receives a
:class:`FineMesh` — what the check reads of the fine solve — through a pipe.  CasADi
holds the GIL while it builds, so a thread would not overlap the two.

The result is the serial check's (a test compares them); the process is a means to the
same numbers.  Where no process can be forked (:func:`can_fork`: not Linux, one core, a
daemonic process) or the child fails, the check builds the fine NLP itself, as before.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

from .collocation import build_meshes
from .guess import Guess
from .session import OcpSession

__all__ = ["FineMesh", "FineMeshInAdvance", "can_fork", "fine_intervals"]


@dataclass
class FineMesh:
    """What the mesh check reads of the solve on twice the intervals (picklable)."""

    intervals_count: int  # engulfment intervals of the fine mesh
    status: str
    ipopt_status: str
    ipopt_converged: bool
    iterations: int
    objective_J: float
    L_end_m: float
    free_parameters: dict[str, dict[str, float | None]]
    #: phase → (t0, t1, u_T, u_wall), as :attr:`~.solution.OcpSolution.intervals`.
    intervals: dict[str, tuple[float, float, np.ndarray, np.ndarray]]
    phase_edges: dict[str, np.ndarray]

    @classmethod
    def of(cls, fine: Any) -> FineMesh:
        """The check's view of an :class:`~.solution.OcpSolution` on the fine mesh."""
        return cls(
            intervals_count=int(sum(m.n for m in fine.transcription.meshes if m.name != "pre")),
            status=fine.status, ipopt_status=fine.ipopt_status,
            ipopt_converged=bool(fine.ipopt_converged), iterations=int(fine.iterations),
            objective_J=float(fine.objective_J), L_end_m=float(fine.end_state()["L"]),
            free_parameters=fine.free_parameters, intervals=fine.intervals,
            phase_edges={name: np.asarray(fine.edges(name), float) for name in fine.intervals},
        )  # fmt: skip

    def edges(self, phase: str) -> np.ndarray:
        """The interval edges of one phase (as :meth:`~.solution.OcpSolution.edges`)."""
        return self.phase_edges[phase]


def fine_intervals(problem: Any, intervals: int | None) -> int:
    """The engulfment intervals of the first solve's mesh (the fine mesh has twice these)."""
    return int(sum(m.n for m in build_meshes(problem, intervals) if m.name != "pre"))


def can_fork() -> bool:
    """Whether a fine NLP may be built in a forked process here: Linux (where forking a
    process that has loaded CasADi is safe; macOS's system libraries are not fork-safe),
    two cores or more, and not a daemonic worker (which may not have children)."""
    return (sys.platform.startswith("linux")
            and "fork" in multiprocessing.get_all_start_methods()
            and (os.cpu_count() or 1) > 1 and not multiprocessing.current_process().daemon)


def _child(conn: Any, problem: Any, guess: Guess, n_eng: int) -> None:
    try:
        session = OcpSession(problem, guess, n_eng, factor=2)
        start = conn.recv()  # the optimum as a guess, or None: not needed after all
        if start is not None:
            conn.send(("ok", FineMesh.of(session.solve(warm_start=start))))
    except BaseException as exc:  # noqa: BLE001 - reported to the parent, which solves itself
        try:
            conn.send(("error", f"{type(exc).__name__}: {exc}"))
        except (OSError, ValueError):
            pass
    finally:
        conn.close()


class FineMeshInAdvance:
    """The fine NLP, built in a forked process from ``guess`` while this one solves.

    Parameters
    ----------
    problem : OcpProblem
        The problem of the first solve.
    guess : Guess
        Its initial guess (the fine NLP's structure does not depend on it).
    n_eng : int
        The first solve's engulfment intervals (:func:`fine_intervals`).
    """

    def __init__(self, problem: Any, guess: Guess, n_eng: int) -> None:
        # What this process buffered for its streams would be written again by the child.
        sys.stdout.flush()
        sys.stderr.flush()
        ctx = multiprocessing.get_context("fork")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_child, args=(child, problem, guess, n_eng),
                                 daemon=True)
        self._proc.start()
        child.close()
        self.n_eng = n_eng
        #: Why the child's result was not used (None: it was, or not asked yet).
        self.failure: str | None = None

    def result(self, start: Guess) -> FineMesh | None:
        """The fine solve started from ``start``; None if the child could not give it."""
        try:
            try:
                self._conn.send(start)
            except (OSError, ValueError):
                pass  # the child has ended: what it said, if anything, is in the pipe
            kind, payload = self._conn.recv()
        except (EOFError, OSError, ValueError) as exc:
            kind, payload = "error", f"the process ended without a result ({type(exc).__name__})"
        finally:
            self.close()
        if kind == "ok":
            return payload
        self.failure = payload
        return None

    def close(self) -> None:
        """Stop the child (if it still runs) and release the pipe; idempotent."""
        if self._proc.is_alive():
            try:
                self._conn.send(None)
            except (OSError, ValueError):
                pass
            self._proc.join(timeout=1.0)
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(timeout=5.0)
        self._conn.close()
