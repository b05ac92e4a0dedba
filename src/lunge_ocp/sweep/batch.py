"""Batched forward simulation: many lunges advanced together, from the simulator's own step.

The physics is written once, in :func:`lunge_ocp.simulate.euler_cromer_step`.
This module only *drives* it, in one of two ways:

``numpy``
    :func:`lunge_ocp.simulate.integrate` on arrays of runs, in chunks of
    :data:`NUMPY_CHUNK` runs (bounding memory; numpy's per-call overhead, not
    the cache, limits it: ~7,000–9,000 lunges/s on one core here).  Needs nothing.

``compiled``
    The same step traced once with :data:`lunge_ocp.ops.CASADI` into an SX
    function ``x_{k+1} = step(x_k, p)``; its instruction list is printed as C
    on vectors of :func:`lanes <_cflags>` runs (GCC vector extensions: one
    instruction advances 4 runs with AVX, 2 without), wrapped in a small
    generic loop (:data:`_DRIVER`, no physics in it: it calls the step until
    every lane's status is non-zero, as :func:`~lunge_ocp.simulate.integrate`
    does).  gcc compiles it once per model structure; the shared library is
    cached on disk (keyed by a hash of its source, flags and CPU) and loaded
    with :mod:`ctypes`, whose calls release the GIL, so one thread per core
    advances its own blocks of runs.  ~60,000 lunges/s per core here.

Both agree with :func:`lunge_ocp.api.simulate`: numpy bit for bit, the C code
to rounding (it is compiled without ``-ffast-math`` and with
``-ffp-contract=off``, so it performs numpy's IEEE operations; CasADi's
simplifications of the expression graph, e.g. ``x*1``, account for the last
bits).  See ``tests/test_sweep_batch.py``.

Non-numeric inputs — the wall law, the mouth, the pre-engulfment schedule,
``dt`` — are shared by a batch: one kernel per such structure.  Every numeric
field of :class:`~lunge_ocp.model.BLFmParameters` (``numeric_fields()``,
except the stage-1 thrust tuple) is a parameter of the kernel, so a sweep over
any of them reuses the same compiled library.  When the ventral-outline
criterion is off (``L_ventral_max`` infinite for the whole batch) the kernel
is traced without it and does not compute the outline (``L_ventral`` and the
other outline entries of its final states are then not meaningful; no
output of the batch uses them).
"""

from __future__ import annotations

import ctypes
import hashlib
import math
import os
import shutil
import subprocess
import tempfile
import threading
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from ..model import BLFmParameters
from ..simulate import STATE_NAMES, Termination, initial_state, integrate, max_steps

__all__ = [
    "OUTPUT_NAMES",
    "BATCH_FIELDS",
    "simulate_batch",
    "outputs_from_state",
    "compiled_available",
    "default_threads",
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

#: Fields a batch may vary run by run (scalars of ``BLFmParameters.numeric_fields()``).
BATCH_FIELDS: tuple[str, ...] = tuple(
    f for f in BLFmParameters.numeric_fields() if f != "pre_thrust_values"
)

_STATUS = STATE_NAMES.index("status")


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
    t0 = -p.pre_duration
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
        v = values.get(name, getattr(base, name))
        changes[name] = np.broadcast_to(np.asarray(v, float), (n,)).astype(float, copy=True)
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
) -> dict[str, np.ndarray]:
    """Simulate ``n`` lunges that differ in the numeric fields given by ``values``.

    ``values`` maps names of :data:`BATCH_FIELDS` to arrays of shape ``(n,)``
    (or scalars); every other input comes from ``base``.  ``backend`` is
    ``"numpy"``, ``"compiled"`` or ``"auto"`` (compiled when a C compiler is
    available).  Returns :data:`OUTPUT_NAMES` and ``termination`` (int codes of
    :class:`~lunge_ocp.simulate.Termination`), each of shape ``(n,)``.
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
        kernel = get_kernel(base, dt, work_new_displacement, ventral_off)
        final = kernel.run(p, n, threads if threads is not None else default_threads())
    else:
        raise ValueError(f"backend {backend!r}: expected numpy, compiled or auto")
    return outputs_from_state(p, final, dt)


def _run_numpy(p: BLFmParameters, dt: float, n: int, work_new: bool) -> dict[str, np.ndarray]:
    out = {name: np.empty(n) for name in STATE_NAMES}
    for start in range(0, n, NUMPY_CHUNK):
        sl = slice(start, min(n, start + NUMPY_CHUNK))
        traj = integrate(_take(p, sl), dt, sl.stop - sl.start, work_new_displacement=work_new)
        for name in STATE_NAMES:
            out[name][sl] = getattr(traj.final, name)
    return out


# --------------------------------------------------------------------------
# The compiled kernel
# --------------------------------------------------------------------------

_DRIVER = r"""
/* Generic driver, no physics: advance each block of LANES runs in lock-step with
 * the generated Euler-Cromer step until every lane's status is non-zero or the
 * step bound is reached, as lunge_ocp.simulate.integrate does (a stopped lane
 * is frozen by the step's own "keep" logic, so extra steps do not change it). */
int blfm_batch(const double* P, double* X, long long nblocks, long long limit) {
  double xn[NX * LANES];
  long long b, k;
  int l, running;
  for (b = 0; b < nblocks; ++b) {
    double* x = X + b * NX * LANES;
    const double* p = P + b * NP * LANES;
    for (k = 0; k < limit; ++k) {
      blfm_step(x, p, xn);
      memcpy(x, xn, sizeof(xn));
      running = 0;
      for (l = 0; l < LANES; ++l) running |= (x[STATUS * LANES + l] == 0.0);
      if (!running) break;
    }
  }
  return 0;
}
"""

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
    numpy performs, so both agree to rounding.  With AVX, 4 lanes and
    -march=native (measured 68,000 lunges/s per core here, against 35,000 for
    scalar code); otherwise 2 lanes, which plain SSE2 handles.  The CPU's flags
    are part of the kernel's cache key.
    """
    base = ("-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math")
    if os.environ.get("LUNGE_OCP_NATIVE", "1") != "0" and " avx" in _cpu_signature():
        return ("-O3", "-march=native", *base), 4
    return ("-O2", *base), 2


def _cpu_signature() -> str:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:  # pragma: no cover - not Linux
        import platform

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


def trace_step(
    base: BLFmParameters, dt: float, work_new_displacement: bool = True, ventral_off: bool = False
) -> Any:
    """The simulator's step as a CasADi SX function ``step(x, p) -> x_next``.

    ``x`` is the state in the order of :data:`lunge_ocp.simulate.STATE_NAMES`,
    ``p`` the fields :data:`BATCH_FIELDS` in that order.  Structural inputs
    (wall law, mouth, stage-1 schedule, ``dt``) are taken from ``base``.  With
    ``ventral_off`` the ventral-outline limit is the constant ``inf`` (the
    criterion is off), so the step has no ventral test and the outline
    entries of the state, which then influence nothing, are passed through
    unchanged instead of computed.
    """
    import casadi as ca

    from ..ops import CASADI
    from ..simulate import StepState, euler_cromer_step

    x = ca.SX.sym("x", len(STATE_NAMES))
    P = ca.SX.sym("p", len(BATCH_FIELDS))
    symbols = {name: P[i] for i, name in enumerate(BATCH_FIELDS)}
    if ventral_off:
        symbols["L_ventral_max"] = math.inf
    p = base.with_values(**symbols)
    s = StepState(**{name: x[i] for i, name in enumerate(STATE_NAMES)})
    new, _ = euler_cromer_step(p, s, dt, CASADI, work_new_displacement)
    xn = [getattr(new, name) * 1 for name in STATE_NAMES]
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


#: State entries :func:`outputs_from_state` reads.
_OUTPUT_STATE = ("k", "Vc", "Vw", "Xc", "Xw", "Mw", "Mw_max", "W_thrust", "W_sd", "W_ed", "status")


def _emit_c(F: Any, lanes: int, name: str = "blfm_step") -> str:
    """C code of the SX function ``F`` on ``lanes`` runs at once (GCC vector extensions).

    Walks CasADi's instruction list (the algorithm its own code generator
    prints) and writes it in single-assignment form on vectors of ``lanes``
    doubles, so that one instruction advances several runs (SIMD).  Booleans
    are lane masks; the pattern ``if_else_zero(c, a) + if_else_zero(!c, b)`` —
    how SX spells ``where(c, a, b)`` — becomes one bitwise select.  Every
    operation is the IEEE operation numpy performs (no reassociation).
    Inputs and outputs are variable-major: ``x[i * lanes + lane]``.
    """
    import casadi as ca

    W = int(lanes)
    arith = {ca.OP_ADD: "+", ca.OP_SUB: "-", ca.OP_MUL: "*", ca.OP_DIV: "/"}
    compare = {ca.OP_LT: "<", ca.OP_LE: "<=", ca.OP_EQ: "==", ca.OP_NE: "!="}
    calls = {
        ca.OP_SQRT: "sqrt", ca.OP_COS: "cos", ca.OP_SIN: "sin", ca.OP_TAN: "tan",
        ca.OP_EXP: "exp", ca.OP_LOG: "log", ca.OP_FLOOR: "floor", ca.OP_CEIL: "ceil",
        ca.OP_ATAN: "atan", ca.OP_ASIN: "asin", ca.OP_ACOS: "acos", ca.OP_TANH: "tanh",
    }  # fmt: skip
    slot: dict[int, str] = {}  # work slot -> variable holding it now
    is_bool: dict[str, bool] = {}
    defn: dict[str, tuple[int, list[Any]]] = {}
    lines: list[str] = []

    def B(v: str) -> str:  # as a mask
        return v if is_bool[v] else f"({v} != ZERO)"

    def D(v: str) -> str:  # as doubles (a mask used as a number is 1.0 / 0.0)
        return f"SEL({v}, ONE, ZERO)" if is_bool[v] else v

    for k in range(F.n_instructions()):
        op = F.instruction_id(k)
        ins = list(F.instruction_input(k))
        outs = list(F.instruction_output(k))
        if op == ca.OP_OUTPUT:
            lines.append(f"  STORE(xn + {outs[1] * W}, {D(slot[ins[0]])});")
            continue
        v = f"v{k}"
        a = slot.get(ins[0]) if ins and op != ca.OP_INPUT else None
        b = slot.get(ins[1]) if len(ins) > 1 and op != ca.OP_INPUT else None
        boolean = False
        if op == ca.OP_INPUT:
            rhs = f"LOAD({'x' if ins[0] == 0 else 'p'} + {ins[1] * W})"
        elif op == ca.OP_CONST:
            rhs = f"SPLAT({_c_double(F.instruction_constant(k))})"
        elif op in arith:
            rhs = f"{D(a)} {arith[op]} {D(b)}"
            da, db = defn.get(a), defn.get(b)
            if op == ca.OP_ADD and da and db and da[0] == db[0] == ca.OP_IF_ELSE_ZERO:
                cond, ncond = da[1][0], db[1][0]
                dn = defn.get(ncond)
                if dn and dn[0] == ca.OP_NOT and dn[1][0] == cond:
                    rhs = f"SEL({B(cond)}, {D(da[1][1])}, {D(db[1][1])})"
        elif op in compare:
            rhs, boolean = f"{D(a)} {compare[op]} {D(b)}", True
        elif op == ca.OP_AND:
            rhs, boolean = f"{B(a)} & {B(b)}", True
        elif op == ca.OP_OR:
            rhs, boolean = f"{B(a)} | {B(b)}", True
        elif op == ca.OP_NOT:
            rhs, boolean = f"~{B(a)}", True
        elif op == ca.OP_IF_ELSE_ZERO:
            rhs = f"SEL({B(a)}, {D(b)}, ZERO)"
        elif op in (ca.OP_FMAX, ca.OP_FMIN):  # NaN-propagating like numpy.maximum/minimum
            rel = ">" if op == ca.OP_FMAX else "<"
            rhs = f"SEL(({D(a)} {rel} {D(b)}) | ({D(a)} != {D(a)}), {D(a)}, {D(b)})"
        elif op == ca.OP_NEG:
            rhs = f"-{D(a)}"
        elif op == ca.OP_SQ:
            rhs = f"{D(a)} * {D(a)}"
        elif op == ca.OP_TWICE:
            rhs = f"SPLAT(2.0) * {D(a)}"
        elif op == ca.OP_INV:
            rhs = f"ONE / {D(a)}"
        elif op == ca.OP_FABS:
            rhs = f"(V)((M){D(a)} & ABSMASK)"
        elif op in calls:
            rhs = f"V_{calls[op]}({D(a)})"
        else:
            names = {getattr(ca, n): n for n in dir(ca) if n.startswith("OP_")}
            raise NotImplementedError(f"CasADi operation {names.get(op, op)} has no C translation")
        is_bool[v] = boolean
        defn[v] = (op, [a, b])
        slot[outs[0]] = v
        lines.append(f"  {'M' if boolean else 'V'} {v} = {rhs};")
    splat = ", ".join(["(c)"] * W)
    absmask = ", ".join(["0x7fffffffffffffffLL"] * W)
    head = (
        f"typedef double V __attribute__((vector_size({8 * W})));\n"
        f"typedef long long M __attribute__((vector_size({8 * W})));\n"
        f"#define LANES {W}\n"
        f"#define SPLAT(c) ((V){{{splat}}})\n"
        "#define ZERO SPLAT(0.0)\n#define ONE SPLAT(1.0)\n"
        f"#define ABSMASK ((M){{{absmask}}})\n"
        "#define SEL(m, a, b) ((V)(((m) & (M)(a)) | (~(m) & (M)(b))))\n"
        "static inline V LOAD(const double* p) { V v; memcpy(&v, p, sizeof v); return v; }\n"
        "static inline void STORE(double* p, V v) { memcpy(p, &v, sizeof v); }\n"
    )
    for fn in sorted(set(calls.values())):
        head += (f"static inline V V_{fn}(V a) {{ V r; int i; "
                 f"for (i = 0; i < LANES; ++i) r[i] = {fn}(a[i]); return r; }}\n")  # fmt: skip
    return (
        head + f"static inline void {name}(const double* restrict x, const double* restrict p, "
        "double* restrict xn) {\n" + "\n".join(lines) + "\n}\n"
    )


def _c_double(v: float) -> str:
    if math.isnan(v):
        return "NAN"
    if math.isinf(v):
        return "INFINITY" if v > 0 else "(-INFINITY)"
    return repr(float(v))


@dataclass
class CompiledKernel:
    """A loaded shared library running :func:`trace_step`'s step in a loop."""

    path: Path
    limit: int
    lib: Any
    ventral_off: bool
    lanes: int

    def run(self, p: BLFmParameters, n: int, threads: int = 1) -> dict[str, np.ndarray]:
        s0 = initial_state(p, n)
        W = self.lanes
        nb = -(-n // W)
        pad = nb * W - n

        def blocks(columns: list[np.ndarray]) -> np.ndarray:
            # (n, m) -> (blocks, m, lanes): the lanes of one variable side by side.
            a = np.column_stack(columns)
            if pad:  # copies of the last run fill the last block; dropped below
                a = np.vstack([a, np.repeat(a[-1:], pad, axis=0)])
            return np.ascontiguousarray(a.reshape(nb, W, -1).transpose(0, 2, 1))

        X = blocks([np.asarray(getattr(s0, nm), float) for nm in STATE_NAMES])
        P = blocks([np.asarray(getattr(p, nm), float) for nm in BATCH_FIELDS])
        threads = max(1, min(int(threads), nb))
        edges = np.linspace(0, nb, threads + 1).astype(int)
        fn = self.lib.blfm_batch

        def work(i: int) -> None:
            a, b = edges[i], edges[i + 1]
            if b > a:
                fn(P[a:b].ctypes.data, X[a:b].ctypes.data, b - a, self.limit)

        if threads == 1:
            work(0)
        else:  # ctypes releases the GIL: each thread runs its blocks on its own core
            with ThreadPoolExecutor(threads) as pool:
                list(pool.map(work, range(threads)))
        flat = X.transpose(0, 2, 1).reshape(nb * W, -1)[:n]
        return {name: flat[:, j].copy() for j, name in enumerate(STATE_NAMES)}


def get_kernel(
    base: BLFmParameters, dt: float, work_new_displacement: bool = True, ventral_off: bool = False
) -> CompiledKernel:
    """Trace, generate, compile (once; cached on disk) and load the kernel for ``base``."""
    key = repr((_structure_key(base, dt, work_new_displacement), ventral_off))
    with _lock:
        if key in _kernels:
            return _kernels[key]
        flags, lanes = _cflags()
        source = _kernel_source(base, dt, work_new_displacement, ventral_off, lanes)
        digest = hashlib.sha256((source + repr(flags) + _cpu_signature()).encode()).hexdigest()[:20]
        path = cache_dir() / f"blfm_{digest}.so"
        if not path.exists():
            _compile(source, path, flags)
        lib = ctypes.CDLL(str(path))
        lib.blfm_batch.argtypes = [
            ctypes.c_void_p,
            ctypes.c_void_p,
            ctypes.c_longlong,
            ctypes.c_longlong,
        ]
        lib.blfm_batch.restype = ctypes.c_int
        kernel = CompiledKernel(
            path=path, limit=max_steps(base, dt), lib=lib, ventral_off=ventral_off, lanes=lanes
        )
        _kernels[key] = kernel
        return kernel


def _structure_key(base: BLFmParameters, dt: float, work_new: bool) -> tuple:
    """What a compiled kernel depends on: everything but the batch-variable fields."""
    items = [
        (f.name, repr(getattr(base, f.name))) for f in fields(base) if f.name not in BATCH_FIELDS
    ]
    return (tuple(items), repr(float(dt)), bool(work_new))


def _kernel_source(
    base: BLFmParameters, dt: float, work_new: bool, ventral_off: bool, lanes: int
) -> str:
    F = trace_step(base, dt, work_new, ventral_off)
    head = (
        "/* Generated by lunge_ocp.sweep.batch from lunge_ocp.simulate.euler_cromer_step. */\n"
        "#include <math.h>\n#include <string.h>\n"
        f"#define NX {len(STATE_NAMES)}\n#define NP {len(BATCH_FIELDS)}\n"
        f"#define STATUS {_STATUS}\n"
    )
    return head + _emit_c(F, lanes) + _DRIVER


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
        # Atomic: another process compiling the same kernel at the same time is harmless.
        os.replace(so_tmp, path)
