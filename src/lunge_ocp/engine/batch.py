"""Batched forward simulation: many lunges advanced together, from the simulator's own step.

The physics is written once, in :func:`lunge_ocp.engine.simulate.euler_cromer_step`.
This module only *drives* it, in one of two ways:

``numpy``
    :func:`lunge_ocp.engine.simulate.integrate` on arrays of runs, in chunks of
    :data:`NUMPY_CHUNK` runs (bounding memory; numpy's per-call overhead, not
    the cache, limits it).  Needs nothing.

``compiled``
    The same step traced once with :data:`lunge_ocp.core.ops.CASADI` into an SX
    function ``x_{k+1} = step(x_k, p)``; its instruction list is printed as C
    on vectors of ``lanes`` runs (GCC vector extensions: one
    instruction advances 4 runs with AVX, 2 without; :mod:`.c_emitter`), inside
    a small generic loop (no physics in it: it repeats the step until every
    lane's status is non-zero, as :func:`~lunge_ocp.engine.simulate.integrate` does,
    with the state in registers, and reads the part of the step that depends
    on the step counter alone from a table computed once).  gcc compiles it
    once per model structure; the shared library is cached on disk (keyed by
    a hash of its source, flags and CPU) and loaded with :mod:`ctypes`, whose
    calls release the GIL, so one thread per core advances its own blocks of
    runs (:mod:`.kernel`).

The rates of both on this machine are ``lunge-ocp bench``'s ``batch`` rows (the committed
``results/bench.json``, on the documentation's benchmarks page).

Both agree with :func:`lunge_ocp.forward.api.simulate`: numpy bit for bit, the C code
to rounding (it is compiled without ``-ffast-math`` and with
``-ffp-contract=off``, so it performs numpy's IEEE operations; CasADi's
simplifications of the expression graph, e.g. ``x*1``, account for the last
bits).  See ``tests/test_sweep_batch.py``.

Non-numeric inputs — the wall law, the mouth, the pre-engulfment schedule,
``dt`` — are shared by a batch: one kernel per such structure.  Every numeric
field of :class:`~lunge_ocp.physics.model.BLFmParameters` (``numeric_fields()``,
except the stage-1 thrust tuple) is a parameter of the kernel, so a sweep over
any of them reuses the same compiled library.  When the ventral-outline
criterion is off (``L_ventral_max`` infinite for the whole batch) the kernel
is traced without it and does not compute the outline (``L_ventral`` and the
other outline entries of its final states are then not meaningful; no
output of the batch uses them).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..physics.model import BLFmParameters
from .kernel import BATCH_FIELDS, KernelUnavailable, cache_dir, compiled_available, get_kernel
from .simulate import STATE_NAMES, Termination, integrate

__all__ = [
    "OUTPUT_NAMES",
    "BATCH_FIELDS",
    "simulate_batch",
    "outputs_from_state",
    "compiled_available",
    "default_threads",
    # The compiled kernel's entry points, re-exported for the batch's callers:
    "get_kernel",
    "cache_dir",
    "KernelUnavailable",
    "warn_fallback",
]

#: Runs per numpy call.  Larger chunks amortise numpy's per-call overhead (measured on
#: run 1040: 1,024 runs 2,500/s, 4,096 6,200/s, 16,384 7,800/s); this bounds the memory
#: of one step's temporaries (~300 arrays of 8 bytes a run, 40 MB).
NUMPY_CHUNK = 16384

#: Numeric outputs of a batch (all arrays of shape (n,)), plus ``termination`` (int codes).
OUTPUT_NAMES = (
    "L_end_m",
    "Mw_end_kg",
    "Mw_max_kg",
    "t_end_s",
    "Vc_end_m_s",
    "Vw_end_m_s",
    "work_thrust_J",
    "work_shape_drag_J",
    "work_engulfment_drag_J",
    "work_drag_total_J",
    "work_total_J",
    "steps",
)


def default_threads() -> int:
    """Threads for the compiled loop: the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def outputs_from_state(
    p: BLFmParameters, final: Mapping[str, np.ndarray], dt: float
) -> dict[str, np.ndarray]:
    """The quantities of ``SimulationResult.summary()`` from the final states of a batch.

    Computed with the same expressions as the single-run result (``t`` as
    ``t0 + k·dt``, ``L = Xc − Xw``), so that both agree to the last bit when
    the states do.
    """
    k = np.asarray(final["k"], float)
    t0 = p.t_start
    t_end = t0 + k * dt
    if not p.engulfment:
        t_end = t_end + p.pre_duration
    wt = np.asarray(final["W_thrust"], float)
    wsd = np.asarray(final["W_sd"], float)
    wed = np.asarray(final["W_ed"], float)
    status = np.asarray(final["status"], float)
    status = np.where(status == 0, float(Termination.singular), status).astype(np.int64)
    return {
        "L_end_m": np.asarray(final["Xc"], float) - np.asarray(final["Xw"], float),
        "Mw_end_kg": np.asarray(final["Mw"], float),
        "Mw_max_kg": np.asarray(final["Mw_max"], float),
        "t_end_s": t_end,
        "Vc_end_m_s": np.asarray(final["Vc"], float),
        "Vw_end_m_s": np.asarray(final["Vw"], float),
        "work_thrust_J": wt,
        "work_shape_drag_J": wsd,
        "work_engulfment_drag_J": wed,
        "work_drag_total_J": wsd + wed,
        "work_total_J": wt + wsd + wed,
        "steps": k,
        "termination": status,
    }


def _batch_params(base: BLFmParameters, values: Mapping[str, Any], n: int) -> BLFmParameters:
    unknown = set(values) - set(BATCH_FIELDS)
    if unknown:
        raise ValueError(
            f"not batch-variable fields: {sorted(unknown)}; expected some of {BATCH_FIELDS}"
        )
    changes = {}
    for name in BATCH_FIELDS:
        if name in values:  # the caller's values: copied, so that a batch never aliases them
            changes[name] = np.broadcast_to(np.asarray(values[name], float), (n,)).copy()
        else:  # the base's one value: a read-only view, no copy per run
            changes[name] = np.broadcast_to(np.asarray(getattr(base, name), float), (n,))
    return base.with_values(**changes)


def _take(p: BLFmParameters, sl: slice) -> BLFmParameters:
    return p.with_values(**{name: getattr(p, name)[sl] for name in BATCH_FIELDS})


def simulate_batch(
    base: BLFmParameters,
    values: Mapping[str, Any],
    dt: float,
    n: int | None = None,
    work_new_displacement: bool = True,
    backend: str = "auto",
    threads: int | None = None,
    lanes: int | None = None,
) -> dict[str, np.ndarray]:
    """Simulate ``n`` lunges that differ in the numeric fields given by ``values``.

    ``values`` maps names of :data:`BATCH_FIELDS` to arrays of shape ``(n,)``
    (or scalars); every other input comes from ``base``.  ``backend`` is
    ``"numpy"``, ``"compiled"`` or ``"auto"`` (compiled when a C compiler is
    available).  Returns :data:`OUTPUT_NAMES` and ``termination`` (int codes of
    :class:`~lunge_ocp.engine.simulate.Termination`), each of shape ``(n,)``.
    ``lanes`` (compiled only): runs per SIMD vector instead of the CPU's; 1 is the
    scalar C loop the benchmark compares the batch with.
    """
    if n is None:
        sizes = {np.size(v) for v in values.values() if np.ndim(v) > 0}
        if len(sizes) > 1:
            raise ValueError(f"arrays of different lengths: {sorted(sizes)}")
        n = sizes.pop() if sizes else 1
    if base.thrust_schedule is not None or base.gain_schedule is not None:
        backend = "numpy"  # replayed controls are Python callables: not traced here
    if backend == "auto":
        backend = "compiled" if compiled_available() else "numpy"
    p = _batch_params(base, values, n)
    if n == 0:
        return {k: np.zeros(0) for k in OUTPUT_NAMES} | {"termination": np.zeros(0, np.int64)}
    if backend == "numpy":
        final = _run_numpy(p, dt, n, work_new_displacement)
    elif backend == "compiled":
        lv = np.asarray(p.L_ventral_max, float)
        ventral_off = bool(np.all(np.isinf(lv) & (lv > 0)))
        # One mouth clock for the whole batch (the usual case): its τ is a constant of the
        # kernel, so that Ac(t) stays in the clock-only table.  Several: τ is a parameter
        # (Ac computed every step) and the step limit covers the slowest mouth.
        tau = np.asarray(p.mouth_time_scale, float)
        shared_tau = bool(np.all(tau == tau[0]))
        kbase = base.with_values(mouth_time_scale=float(tau[0] if shared_tau else tau.max()))
        try:
            kernel = get_kernel(kbase, dt, work_new_displacement, ventral_off,
                                shared_tau=shared_tau, lanes=lanes)
        except KernelUnavailable as exc:
            warn_fallback(exc)
            final = _run_numpy(p, dt, n, work_new_displacement)
        else:
            final = kernel.run(p, n, threads if threads is not None else default_threads())
    else:
        raise ValueError(f"backend {backend!r}: expected numpy, compiled or auto")
    return outputs_from_state(p, final, dt)


_warned: list[str] = []


def warn_fallback(exc: Exception) -> None:
    """Say once per process that the numpy back-end replaces the compiled kernel, and why."""
    if not _warned:
        _warned.append(str(exc))
        print(f"lunge-ocp: compiled kernel unavailable ({exc}); using the numpy back-end",
              file=sys.stderr)


def _run_numpy(p: BLFmParameters, dt: float, n: int, work_new: bool) -> dict[str, np.ndarray]:
    out = {name: np.empty(n) for name in STATE_NAMES}
    for start in range(0, n, NUMPY_CHUNK):
        sl = slice(start, min(n, start + NUMPY_CHUNK))
        traj = integrate(_take(p, sl), dt, sl.stop - sl.start, work_new_displacement=work_new)
        for name in STATE_NAMES:
            out[name][sl] = getattr(traj.final, name)
    return out
