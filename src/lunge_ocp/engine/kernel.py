"""The compiled batch kernel: trace the simulator's step, compile it once, cache and load it.

:func:`trace_step` traces :func:`lunge_ocp.engine.simulate.euler_cromer_step` with
:data:`lunge_ocp.core.ops.CASADI` into ``x_{k+1} = step(x_k, p)``;
:func:`~lunge_ocp.engine.c_emitter.emit_c` prints it as C; :func:`get_kernel`
compiles it with gcc (once per model structure; the shared library is cached
on disk, keyed by a hash of its source, flags and CPU) and loads it with
:mod:`ctypes`; :class:`CompiledKernel` runs it on blocks of runs, one thread
per core (ctypes releases the GIL).  The C compiler is an optional tool:
:func:`compiled_available` says whether one is on the PATH.
"""

from __future__ import annotations

import ctypes
import hashlib
import math
import os
import platform
import re
import shutil
import subprocess
import tempfile
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from ..core.ops import CASADI
from ..physics.model import BLFmParameters
from .simulate import (
    RECORD_CHANNELS,
    STATE_NAMES,
    StepState,
    euler_cromer_step,
    initial_state,
    max_steps,
    record_channels,
)

__all__ = [
    "BATCH_FIELDS",
    "CompiledKernel",
    "cache_dir",
    "KernelUnavailable",
    "compiled_available",
    "get_kernel",
    "trace_step",
    "traced_step",
    "TracedStep",
]

#: Fields a batch may vary run by run (scalars of ``BLFmParameters.numeric_fields()``):
#: the kernel's parameter vector, in this order.
BATCH_FIELDS: tuple[str, ...] = tuple(
    f for f in BLFmParameters.numeric_fields() if f != "pre_thrust_values"
)

_STATUS = STATE_NAMES.index("status")

#: Blocks of runs one thread of a SIMD kernel advances at once, their steps interleaved
#: (see ``emit_c``), so that the CPU overlaps two blocks' dependency chains.  Measured on
#: run 1040 with ``bench``'s batch ratio, 8 pairs of processes in turn on a 2-core Zen 3
#: (AVX2 on 256-bit units; medians): 2 slots with 4 unrolled steps give the lanes 3.67×
#: the scalar loop on one core against 3.15× for 1 slot with 8, the batch on both cores
#: 376,000 runs/s against 359,000 (the second thread gains less with 2 slots).  On Zen 1
#: (128-bit units) 1 and 2 slots were about equal, 3 and 4 slower.  The scalar loop
#: (``lanes=1``, the benchmark's reference) is the plain loop it was: one run at a time,
#: 8 steps between two looks.
SLOTS = 2
#: Steps between two looks at the blocks' status (see ``c_emitter._driver``).
UNROLL = 4
#: The scalar C loop's slots and unrolled steps (``lanes=1``).
SCALAR_SLOTS, SCALAR_UNROLL = 1, 8
#: Read the step's clock-only part from a table (see ``c_emitter._driver``)...
TABLE = True
#: ... when the table (``limit × columns × lanes`` doubles) is at most this large.
TABLE_BYTES = 16 << 20

_kernels: dict[str, CompiledKernel] = {}
_lock = threading.Lock()


def compiled_available() -> bool:
    """True when a C compiler is on the PATH (``$CC``, else gcc or cc)."""
    return _compiler() is not None


def _compiler() -> str | None:
    cc = os.environ.get("CC")
    if cc and shutil.which(cc):
        return cc
    for name in ("gcc", "cc"):
        if shutil.which(name):
            return name
    return None


def _cflags() -> tuple[tuple[str, ...], int]:
    """Compiler flags and lanes (runs per SIMD vector) for this CPU.

    No -ffast-math and no FMA contraction: the C code performs the operations
    numpy performs, so both agree to rounding.  ``-fno-math-errno`` changes no
    result (``sqrt`` of a negative number is NaN either way; only ``errno`` is
    no longer set), but lets gcc use the vector square root instead of a
    call per lane.  With AVX, 4 lanes and -march=native; otherwise 2 lanes,
    which plain SSE2 handles.  ``-fschedule-insns -fsched-pressure``
    (scheduling before register allocation, within the registers there are)
    was worth 13 % on run 1040.  The CPU's flags are part of the kernel's
    cache key.
    """
    base = ("-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math", "-fno-math-errno")
    if os.environ.get("LUNGE_OCP_NATIVE", "1") != "0" and " avx" in _cpu_signature():
        return ("-O3", "-march=native", "-fschedule-insns", "-fsched-pressure", *base), 4
    return ("-O2", *base), 2


def _cpu_signature() -> str:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:  # pragma: no cover - not Linux
        return platform.processor() + platform.machine()
    lines = [ln for ln in text.splitlines() if ln.startswith(("model name", "flags"))]
    return "\n".join(sorted(set(lines)))


def cache_dir() -> Path:
    """Where compiled kernels are kept (``$LUNGE_OCP_CACHE``, else ``~/.cache/lunge_ocp``)."""
    root = os.environ.get("LUNGE_OCP_CACHE")
    if root:
        return Path(root) / "kernels"
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "lunge_ocp" / "kernels"


@dataclass
class TracedStep:
    """The simulator's step on CasADi SX symbols (:func:`traced_step`)."""

    #: The state, in the order of :data:`~lunge_ocp.engine.simulate.STATE_NAMES`.
    x: Any
    #: The batch fields :data:`BATCH_FIELDS`, in that order.
    P: Any
    #: The step's controls ``(T + Fext, wall control, dt)`` (read only with ``controls``).
    u: Any
    #: The next state (a :class:`~lunge_ocp.engine.simulate.StepState` of expressions).
    new: Any
    #: The step's diagnostics (forces, the proposed step, ...), as expressions.
    diag: dict[str, Any]
    #: The parameters the step was traced with (symbols where they vary).
    p: BLFmParameters


def traced_step(
    base: BLFmParameters, dt: Any, work_new_displacement: bool = True, ventral_off: bool = False,
    shared_tau: bool = False, controls: bool = False,
) -> TracedStep:  # fmt: skip
    """The one tracing of :func:`~lunge_ocp.engine.simulate.euler_cromer_step` (appendix A.1).

    What the compiled kernels (:func:`trace_step`) and the exact sensitivities
    (:func:`lunge_ocp.sweep.sensitivity.local_sensitivity`) differentiate or print: the
    step with the state ``x`` and every batch field ``P`` symbols, the structural inputs
    (wall law, mouth, stage-1 schedule, ``dt``) from ``base``.

    Parameters
    ----------
    base : BLFmParameters
        The run's parameters (their structure; the batch fields become symbols).
    dt : float
        The time step, s (ignored with ``controls``: an input then).
    work_new_displacement : bool
        Works over ``Vc(t+dt)·dt`` (True) or ``Vc(t)·dt``.
    ventral_off : bool
        The ventral-outline limit is the constant ``inf`` (its test is off).
    shared_tau : bool
        The mouth's time scale is ``base``'s, a constant (every run of a batch has it).
    controls : bool
        ``T + Fext``, the wall control and ``dt`` are the inputs ``u``, step by step.

    Returns
    -------
    TracedStep
    """
    import casadi as ca  # deferred: see core/lazy.py

    x = ca.SX.sym("x", len(STATE_NAMES))
    P = ca.SX.sym("p", len(BATCH_FIELDS))
    symbols: dict[str, Any] = {name: P[i] for i, name in enumerate(BATCH_FIELDS)}
    if ventral_off:
        symbols["L_ventral_max"] = math.inf
    if shared_tau:  # every run of the batch has base's mouth clock: a constant, not a parameter
        symbols["mouth_time_scale"] = float(base.mouth_time_scale)
    u = ca.SX.sym("u", 3)
    if controls:  # T + Fext, the wall control and dt: one kernel for every replay step
        dt = u[2]
        symbols.update(thrust_schedule=lambda t, ops: u[0], gain_schedule=lambda t, ops: u[1],
                       pre_thrust_starts=(0.0,), pre_thrust_values=(u[0],))
    p = base.with_values(**symbols)
    s = StepState(**{name: x[i] for i, name in enumerate(STATE_NAMES)})
    new, diag = euler_cromer_step(p, s, dt, CASADI, work_new_displacement)
    return TracedStep(x=x, P=P, u=u, new=new, diag=diag, p=p)


def trace_step(
    base: BLFmParameters, dt: float, work_new_displacement: bool = True, ventral_off: bool = False,
    shared_tau: bool = False, record: bool = False, controls: bool = False,
) -> Any:
    """The simulator's step as a CasADi SX function ``step(x, p) -> x_next``.

    ``x`` is the state in the order of :data:`lunge_ocp.engine.simulate.STATE_NAMES`,
    ``p`` the fields :data:`BATCH_FIELDS` in that order.  Structural inputs
    (wall law, mouth, stage-1 schedule, ``dt``) are taken from ``base``.  With
    ``ventral_off`` the ventral-outline limit is the constant ``inf`` (the
    criterion is off), so the step has no ventral test and the outline
    entries of the state, which then influence nothing, are passed through
    unchanged instead of computed.

    With ``record`` the function's output is the next state followed by the
    channels of one time-series row (:data:`~lunge_ocp.engine.simulate.RECORD_CHANNELS`),
    and no state entry is dropped.  With ``controls`` (and ``record``) the function
    has a third input ``u = (T + Fext, wall control, dt)``, the controls of the step,
    given step by step (an optimal-control replay): they replace the thrust schedules,
    the stage-1 thrust and the wall law's gain; ``dt`` too is an input (the argument is
    ignored), so that one kernel serves every replay step.
    """
    import casadi as ca  # deferred: see core/lazy.py

    t = traced_step(base, dt, work_new_displacement, ventral_off, shared_tau, controls)
    x, P, u, new, diag, p = t.x, t.P, t.u, t.new, t.diag, t.p
    xn = [getattr(new, name) * 1 for name in STATE_NAMES]
    if record:
        row = record_channels(new, diag, p)
        # A channel may be a Python number (a stage the run never enters): make it an entry.
        rec = [ca.SX(row[c]) * 1 if not isinstance(row[c], ca.SX) else row[c] * 1
               for c in RECORD_CHANNELS]
        ins, names = ([x, P, u], ["x", "p", "u"]) if controls else ([x, P], ["x", "p"])
        return ca.Function("blfm_record_step", ins, [ca.vertcat(*xn, *rec)], names,
                           ["x_next"], {"cse": True})
    # Keep only the state entries that reach an output (or the status), so
    # that dead computations (the outline when its test is off) are dropped.
    needed = {STATE_NAMES.index(k) for k in _OUTPUT_STATE}
    while True:
        grown = set(needed)
        for j in needed:
            grown.update(i for i in range(len(STATE_NAMES)) if ca.depends_on(xn[j], x[i]))
        if grown == needed:
            break
        needed = grown
    out = ca.vertcat(*[xn[j] if j in needed else x[j] for j in range(len(STATE_NAMES))])
    return ca.Function("blfm_step", [x, P], [out], ["x", "p"], ["x_next"], {"cse": True})


#: State entries :func:`lunge_ocp.engine.batch.outputs_from_state` reads.
_OUTPUT_STATE = ("k", "Vc", "Vw", "Xc", "Xw", "Mw", "Mw_max", "W_thrust", "W_sd", "W_ed", "status")


def _lane_rows(columns: list[Any], n: int, npad: int) -> np.ndarray:
    """(variables, runs) padded to whole SIMD blocks by copies of the last run: the kernel
    reads variable i of run r at ``[i * npad + r]``; the padding runs are dropped after."""
    a = np.empty((len(columns), npad))
    for j, c in enumerate(columns):
        a[j, :n] = c
        a[j, n:] = a[j, n - 1]
    return a


@dataclass
class CompiledKernel:
    """A loaded shared library running :func:`trace_step`'s step in a loop."""

    path: Path
    #: The time step the kernel was generated for (``nan`` with controls: an input then).
    dt: float
    lib: Any
    ventral_off: bool
    lanes: int
    #: With a clock table (see ``c_emitter._driver``): the same kernel without it, for a rerun.
    plain: Callable[[], CompiledKernel] | None = None
    #: The driver (``blfm_batch``, or ``blfm_record`` for a recording kernel).
    fn: Any = None

    def limit(self, p: BLFmParameters) -> int:
        """The step bound of a batch of ``p`` (its longest run's, :func:`max_steps`): an
        argument of the driver, so one kernel serves every mouth time scale it takes as a
        parameter."""
        return max_steps(p, self.dt)

    def run(self, p: BLFmParameters, n: int, threads: int = 1) -> dict[str, np.ndarray]:
        s0 = initial_state(p, n)
        limit = self.limit(p)
        W = self.lanes
        nb = -(-n // W)
        npad = nb * W  # copies of the last run fill the last block; dropped below

        def rows(columns: list[Any]) -> np.ndarray:
            return _lane_rows(columns, n, npad)

        def states() -> np.ndarray:
            return rows([getattr(s0, nm) for nm in STATE_NAMES])

        X = states()
        P = rows([getattr(p, nm) for nm in BATCH_FIELDS])
        threads = max(1, min(int(threads), nb))
        # Several chunks a thread, taken in turn, so that a core slowed by other work (or
        # handed the longer lunges) does not hold the others up.
        chunks = 1 if threads == 1 else min(nb, 8 * threads)
        edges = np.linspace(0, nb, chunks + 1).astype(int)
        fn = self.fn

        def work(i: int) -> int:
            a, b = int(edges[i]), int(edges[i + 1])
            if b > a:
                off = a * W * X.itemsize
                return int(fn(P.ctypes.data + off, X.ctypes.data + off, b - a, limit, npad))
            return 0

        def run_all() -> int:
            if threads == 1:
                return work(0)
            todo, taking = iter(range(chunks)), threading.Lock()

            def take() -> int:  # chunks until none is left; the worst return code
                worst = 0
                while True:
                    with taking:
                        i = next(todo, None)
                    if i is None:
                        return worst
                    worst = max(worst, work(i))

            # ctypes releases the GIL: each thread (this one too) runs chunks on its own core.
            with ThreadPoolExecutor(threads - 1) as pool:
                others = [pool.submit(take) for _ in range(threads - 1)]
                mine = take()
                return max([mine] + [f.result() for f in others])

        if run_all():
            # The clock table's premise did not hold (see _driver): redo without it.
            if self.plain is None:
                raise RuntimeError("the compiled batch kernel failed")
            X[...] = states()
            fn = self.plain().fn
            if run_all():
                raise RuntimeError("the compiled batch kernel failed")
        # Views of X (this call's own array, no one else's): no copy per entry.
        return {name: X[j, :n] for j, name in enumerate(STATE_NAMES)}

    def record(self, p: BLFmParameters, n: int, threads: int = 1, U: np.ndarray | None = None
               ) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """Run a recording kernel: final states and every run's rows (row 0 left empty).

        Returns the final states by name (arrays of ``n``) and ``R`` of shape
        ``(n, len(RECORD_CHANNELS), limit + 1)``: run ``r``'s channel ``c`` after its
        ``k``-th step at ``R[r, c, k]``, for ``k = 1 … final k``.  ``R`` is
        allocated, not written, beyond each run's last row (pages never touched).
        ``U`` (a kernel with controls): shape ``(3, steps)``, each step's ``T + Fext``,
        wall control and ``dt``; the run takes at most ``steps`` steps.
        """
        Uc = None if U is None else np.ascontiguousarray(U, float)
        limit = self.limit(p) if Uc is None else Uc.shape[1]
        if Uc is not None and Uc.shape[0] != 3:
            raise ValueError(f"controls of shape {Uc.shape}: expected (3, steps)")
        s0 = initial_state(p, n)
        W = self.lanes
        nb = -(-n // W)
        npad = nb * W

        def rows(columns: list[Any]) -> np.ndarray:
            return _lane_rows(columns, n, npad)

        X = rows([getattr(s0, nm) for nm in STATE_NAMES])
        P = rows([getattr(p, nm) for nm in BATCH_FIELDS])
        R = np.empty((n, len(RECORD_CHANNELS), limit + 1))
        threads = max(1, min(int(threads), nb))
        edges = np.linspace(0, nb, threads + 1).astype(int)

        def work(i: int) -> None:
            a, b = int(edges[i]), int(edges[i + 1])
            if b > a:
                off = a * W * X.itemsize
                roff = a * W * R.shape[1] * R.shape[2] * R.itemsize
                self.fn(P.ctypes.data + off, X.ctypes.data + off, R.ctypes.data + roff,
                        b - a, n - a * W, limit, npad, None if Uc is None else Uc.ctypes.data)

        if threads == 1:
            work(0)
        else:  # ctypes releases the GIL: one block range a thread
            with ThreadPoolExecutor(threads) as pool:
                list(pool.map(work, range(threads)))
        return {name: X[j, :n].copy() for j, name in enumerate(STATE_NAMES)}, R


def get_kernel(
    base: BLFmParameters,
    dt: float,
    work_new_displacement: bool = True,
    ventral_off: bool = False,
    table: bool = True,
    shared_tau: bool = False,
    record: bool = False,
    lanes: int | None = None,
    controls: bool = False,
) -> CompiledKernel:
    """Trace, generate, compile (once; cached on disk) and load the kernel for ``base``.

    ``table``: read the step's clock-only part from a table (see ``c_emitter._driver``).
    ``record``: the recording driver (every step's time-series row, see
    ``c_emitter.emit_record_c``) instead of the batch's.  ``lanes``: runs per SIMD
    vector instead of the CPU's (1: a scalar C loop, the benchmark's reference).
    ``controls`` (with ``record``): the controls come step by step (see :func:`trace_step`).

    The disk cache is keyed by everything that changes the C code, known before
    any tracing: the request (the model's structure, ``dt``, the options), the
    compiler flags and CPU, the CasADi version and the source of the code the
    trace runs (``core``, ``physics``, ``engine``).  A kernel found there is
    loaded without importing CasADi.
    """
    if controls:
        dt = math.nan  # an input of the kernel (trace_step)
    key = _request_key(base, dt, work_new_displacement, ventral_off, table, shared_tau, record,
                       lanes, controls)
    with _lock:
        if key in _kernels:
            return _kernels[key]
        flags, native = _cflags()
        lanes = native if lanes is None else int(lanes)
        limit = 0 if controls else max_steps(base, dt)  # with controls: their length
        path = _disk_path(key)
        name = "blfm_record" if record else "blfm_batch"
        try:
            if not _valid_cached(path):
                # Absent, truncated or altered (a killed compile, a full disk): build again.
                # Loading such a file would crash the process (SIGBUS), not raise.
                source = _kernel_source(base, dt, work_new_displacement, ventral_off, lanes,
                                        table, shared_tau, record, limit, controls)
                _compile(source, path, flags)
            lib = ctypes.CDLL(str(path))
            nt = ctypes.c_int.in_dll(lib, f"{name}_nt").value
        except (OSError, RuntimeError, ValueError) as exc:
            raise KernelUnavailable(f"{path}: {str(exc).splitlines()[0][:200]}") from None
        fn = getattr(lib, name)
        ll = ctypes.c_longlong
        if record:
            fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ll, ll, ll, ll,
                           ctypes.c_void_p]
        else:
            fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ll, ll, ll]
        fn.restype = ctypes.c_int
        plain = None
        if nt:

            def plain() -> CompiledKernel:
                return get_kernel(base, dt, work_new_displacement, ventral_off, table=False,
                                  shared_tau=shared_tau, lanes=lanes)

        kernel = CompiledKernel(
            path=path, dt=dt, lib=lib, ventral_off=ventral_off, lanes=lanes, plain=plain,
            fn=fn,
        )
        _kernels[key] = kernel
        return kernel


def _request_key(base: BLFmParameters, dt: float, work_new: bool, ventral_off: bool,
                 table: bool, shared_tau: bool, record: bool, lanes: int | None,
                 controls: bool) -> str:  # fmt: skip
    """Everything of a request that changes the generated C (see :func:`get_kernel`).

    The mouth's time scale only when it is the kernel's constant (``shared_tau``):
    otherwise it is a parameter of the step, and keying on it compiled the same C again
    for every batch's largest τ and every replay's fitted τ (a fit of 112 lunges compiled
    one kernel per lunge for ``--compare-optimal``)."""
    tau = float(base.mouth_time_scale) if shared_tau else None
    return repr((_structure_key(base, dt, work_new, controls), ventral_off, table, shared_tau,
                 tau, record, lanes, controls))


def _disk_path(key: str) -> Path:
    """The cached library of a request: its key, the flags, the CPU and the code's digest."""
    flags, _ = _cflags()
    text = key + repr(flags) + _cpu_signature() + _code_digest()
    return cache_dir() / f"blfm_{hashlib.sha256(text.encode()).hexdigest()[:20]}.so"


_code: list[str] = []


def _code_digest() -> str:
    """SHA-256 of the modules the traced step and the generator run, and CasADi's version."""
    if not _code:
        from importlib.metadata import PackageNotFoundError, version

        try:
            casadi_version = version("casadi")
        except PackageNotFoundError:  # pragma: no cover - CasADi is a dependency
            casadi_version = "?"
        h = hashlib.sha256(casadi_version.encode())
        root = Path(__file__).resolve().parent.parent
        for folder in ("core", "physics", "engine"):
            for f in sorted((root / folder).glob("*.py")):
                h.update(f.name.encode() + b"\0" + f.read_bytes())
        _code.append(h.hexdigest())
    return _code[0]


#: Fields a kernel with step-by-step controls takes from its input ``u`` instead.
_CONTROL_FIELDS = ("thrust_schedule", "gain_schedule", "pre_thrust_starts", "pre_thrust_values")


def _structure_key(base: BLFmParameters, dt: float, work_new: bool,
                   controls: bool = False) -> tuple:  # fmt: skip
    """What a compiled kernel depends on: everything but the batch-variable fields."""
    skip = set(BATCH_FIELDS) | (set(_CONTROL_FIELDS) if controls else set())
    items = [(f.name, repr(getattr(base, f.name))) for f in fields(base) if f.name not in skip]
    return (tuple(items), repr(float(dt)), bool(work_new))


def _kernel_source(
    base: BLFmParameters, dt: float, work_new: bool, ventral_off: bool, lanes: int,
    table: bool = True, shared_tau: bool = False, record: bool = False, limit: int = 0,
    controls: bool = False,
) -> str:  # fmt: skip
    from .c_emitter import emit_c, emit_record_c  # deferred: see core/lazy.py

    F = trace_step(base, dt, work_new, ventral_off, shared_tau, record, controls)
    head = (
        "/* Generated by lunge_ocp.engine.kernel from "
        "lunge_ocp.engine.simulate.euler_cromer_step. */\n"
        "#include <math.h>\n#include <stdlib.h>\n#include <string.h>\n"
        f"#define NX {len(STATE_NAMES)}\n#define NP {len(BATCH_FIELDS)}\n"
        f"#define STATUS {_STATUS}\n"
    )
    if record:
        return head + emit_record_c(F, lanes, len(STATE_NAMES))
    slots, unroll = (SLOTS, UNROLL) if lanes > 1 else (SCALAR_SLOTS, SCALAR_UNROLL)
    source = head + emit_c(F, lanes, slots, unroll, table and TABLE)
    nt = int(re.search(r"#define NT (\d+)\n", source).group(1))  # type: ignore[union-attr]
    # A tiny dt: compute the clock instead.  ``limit`` is the requesting batch's; a later
    # batch of the same kernel (the key holds no τ taken as a parameter) may have a longer
    # mouth clock, its table then larger by at most the ratio of the time scales.
    if nt * lanes * 8 * limit > TABLE_BYTES:
        source = head + emit_c(F, lanes, slots, unroll, False)
    return source


class KernelUnavailable(RuntimeError):
    """The compiled kernel cannot be built or loaded here (no compiler, unwritable cache...).

    Callers fall back to the numpy back-end, which gives the same results
    (see the README's tolerance).
    """


def _checksum_path(path: Path) -> Path:
    return path.with_name(path.name + ".sha256")


def _file_digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return f"{path.stat().st_size} {h.hexdigest()}"


def _valid_cached(path: Path) -> bool:
    """True when ``path`` is a complete kernel: its size and SHA-256 match the sidecar."""
    try:
        expected = _checksum_path(path).read_text(encoding="ascii").strip()
        return path.is_file() and _file_digest(path) == expected
    except (OSError, UnicodeDecodeError):
        return False


def _compile(source: str, path: Path, flags: tuple[str, ...]) -> None:
    cc = _compiler()
    if cc is None:
        raise RuntimeError("no C compiler found (set $CC, or use backend='numpy')")
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=path.parent) as tmp:
        c_file = Path(tmp) / "kernel.c"
        c_file.write_text(source, encoding="utf-8")
        so_tmp = Path(tmp) / "kernel.so"
        proc = subprocess.run([cc, *flags, str(c_file), "-o", str(so_tmp), "-lm"],
                              capture_output=True, text=True)  # fmt: skip
        if proc.returncode != 0:
            raise RuntimeError(f"compiling the batch kernel failed:\n{proc.stderr[-2000:]}")
        # The checksum sidecar is written after the library, so a library is only ever
        # trusted with a sidecar describing it; both renames are atomic, and another
        # process compiling the same kernel at the same time is harmless.
        sidecar_tmp = Path(tmp) / "kernel.sha256"
        sidecar_tmp.write_text(_file_digest(so_tmp) + "\n", encoding="ascii")
        os.replace(so_tmp, path)
        os.replace(sidecar_tmp, _checksum_path(path))
