"""Euler–Cromer forward simulation of the BLFm (Potvin et al. 2009, appendix A.1, §4.1).

One step from ``t`` to ``t + dt`` (``docs/model.md`` §6):

1. stage from ``t + dt`` (area ``a = Ac(t + dt)``; opening while ``t + dt ≤ t_max``);
2. the water meter first, ``Mw += ρw a (Vc − Vw) dt`` (eq. A3, A7) — ``Mw ≤ 0``
   ends the run as ``overdrained``;
3. forces from ``Vc, Vw`` at ``t``, ``a`` and the updated ``Mw``.  [reading]
   The wall force sees the updated meter: this is how appendix A.3 writes
   the second step (``Mw(0 + dt) a_w(0 + dt) ≈ F_BC(t2)``) and what makes
   eq. 4.4–4.5 the shove laws' over-draining thresholds;
4. accelerations from :func:`~lunge_ocp.physics.model.engulfment_dynamics`;
5. ``Vc += ac dt``, ``Vw += aw dt``, then ``Xc += Vc dt``, ``Xw += Vw dt`` with the
   new speeds;
6. work of each force over the whale's displacement ``Xc(t+dt) − Xc(t)``;
7. termination tests (``docs/model.md`` §5).

Every run of a batch is advanced together (numpy arrays of shape ``(n,)``);
a single simulation is a batch of one.  The step is written against an
:class:`~lunge_ocp.core.ops.Ops` back-end so that it can also be traced
symbolically by CasADi.  A run that stops keeps its last state; the step that
would have divided by a vanishing mass (stage 4.2 at closure) or left the
model is never applied, so no NaN or inf is ever produced.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ..core.limits import step_cap_message
from ..core.ops import NUMPY, PYFLOAT, Ops
from ..core.vocabulary import STAGE_CODES, Termination
from ..physics.forces import piecewise_constant
from ..physics.model import (
    BLFmParameters,
    engulfment_dynamics,
    pre_engulfment_dynamics,
    total_drag_coefficient,
    ventral_anterior_length,
    wall_force_at,
)
from ..physics.morphology import cavity_radius

__all__ = ["Termination", "STAGE_CODES", "StepState", "euler_cromer_step", "integrate",
           "step_stage", "step_forces", "step_update", "step_termination"]

#: Relative slack in time comparisons, so that accumulated round-off in
#: ``t0 + k·dt`` never moves a stage boundary by a step.
_TIME_EPS = 1e-9


@dataclass
class StepState:
    """The state of every run of a batch (each attribute an array or a symbol)."""

    k: Any  # steps taken; t = t0 + k·dt (no accumulated round-off)
    Vc: Any  # whale speed, m/s
    Vw: Any  # engulfed-water speed, m/s
    Xc: Any  # whale position, m
    Xw: Any  # leading slug position, m (L = Xc − Xw)
    Mw: Any  # water meter, kg
    Mw_max: Any  # its running maximum, kg
    W_thrust: Any  # work of T + Fext, J
    W_sd: Any  # work of shape drag, J
    W_ed: Any  # work of engulfment drag, J
    S_post: Any  # eq. A4: outline of the slugs behind the joint, up to t_max, m
    L_tmax: Any  # L at t_max (eq. A4), m
    R_prev: Any  # cavity radius at t (for dR in eq. A4), m
    L_ventral: Any  # ventral outline length, m
    stage: Any  # 1, 2, 3, 41, 42
    status: Any  # Termination code; 0 while running

    def as_dict(self) -> dict[str, Any]:
        """The state's entries by name, in the order of :data:`STATE_NAMES`."""
        return {name: getattr(self, name) for name in STATE_NAMES}


#: The state's entries in order (the layout of the compiled batch's state vector).
STATE_NAMES: tuple[str, ...] = tuple(f.name for f in fields(StepState))


def initial_state(p: BLFmParameters, n: int) -> StepState:
    """State at the start of the run: mouth opening, or the start of stage 1.

    Parameters
    ----------
    p : BLFmParameters
        The parameters (``Vc0`` and ``buffer_mass`` may be arrays of ``n`` values).
    n : int
        Number of runs.

    Returns
    -------
    StepState
        Arrays of shape ``(n,)``; the buffer is in ``Mw`` only when the run starts
        at mouth opening (a whole lunge captures it when the mouth opens).
    """
    # One zeroed block, a row per entry (each its own writable array): a batch of 10⁵ runs
    # pays one allocation instead of sixteen arrays filled one by one.
    block = np.zeros((len(STATE_NAMES), n))
    s = dict(zip(STATE_NAMES, block))
    s["Vc"][:] = np.asarray(p.Vc0, float)
    if not p.pre_duration > 0:
        s["Mw"][:] = np.asarray(p.buffer_mass, float)
        s["Mw_max"][:] = s["Mw"]
    s["stage"][:] = 1 if p.pre_duration > 0 else 2
    return StepState(**s)


def euler_cromer_step(
    p: BLFmParameters, s: StepState, dt: Any, ops: Ops = NUMPY, work_new_displacement: bool = True
) -> tuple[StepState, dict[str, Any]]:
    """Advance every running run by one step; return the new state and the step's forces.

    ``t`` is measured from mouth opening (negative during stage 1).
    ``work_new_displacement`` chooses the displacement used for the works
    (``Vc(t+dt)·dt``, the Euler–Cromer one, or ``Vc(t)·dt``; ``docs/model.md`` §6).

    Parameters
    ----------
    p : BLFmParameters
        The parameters (numeric fields floats, arrays of one value per run, or symbols).
    s : StepState
        The state at ``t``.
    dt : float or symbol
        Time step, s.
    ops : Ops
        :data:`~lunge_ocp.core.ops.NUMPY`, :data:`~lunge_ocp.core.ops.PYFLOAT` or
        :data:`~lunge_ocp.core.ops.CASADI` (the compiled batch and the sensitivities trace it).
    work_new_displacement : bool
        Works over ``Vc(t+dt)·dt`` (True) or ``Vc(t)·dt``.

    Returns
    -------
    tuple of StepState and dict
        The state at ``t + dt`` (a stopped run keeps its state; its ``status`` says
        why it stopped, :class:`~lunge_ocp.core.vocabulary.Termination`), and the step's
        diagnostics: ``applied``, ``t``, ``stage``, ``Ac``, the forces, ``aw``,
        ``C_total`` and the ``proposed`` state of a rejected step.
    """
    c = step_stage(p, s, dt, ops)
    f = step_forces(p, s, c, dt, ops)
    u = step_update(p, s, c, f, dt, ops, work_new_displacement)
    status1, apply = step_termination(p, s, c, f, u, ops)
    w = ops.where

    def keep(new: Any, old: Any) -> Any:
        return w(apply, new, old)

    new = StepState(
        k=keep(s.k + 1.0, s.k),
        Vc=keep(u.Vc, s.Vc), Vw=keep(u.Vw, s.Vw), Xc=keep(u.Xc, s.Xc), Xw=keep(u.Xw, s.Xw),
        Mw=keep(f.Mw, s.Mw), Mw_max=keep(ops.fmax(s.Mw_max, f.Mw), s.Mw_max),
        W_thrust=keep(u.W_thrust, s.W_thrust), W_sd=keep(u.W_sd, s.W_sd),
        W_ed=keep(u.W_ed, s.W_ed),
        S_post=keep(u.S_post, s.S_post), L_tmax=keep(u.L_tmax, s.L_tmax),
        R_prev=keep(u.R, s.R_prev), L_ventral=keep(u.L_ventral, s.L_ventral),
        stage=keep(c.stage, s.stage), status=status1,
    )  # fmt: skip
    diag = {
        "applied": apply,
        "t": c.t1,
        "stage": c.stage,
        "Ac": c.a,
        "F_BC": f.F_BC,
        "F_SD": f.F_SD,
        "F_ww": f.F_ww,
        "thrust": f.thrust,
        "aw": f.aw,
        "C_total": total_drag_coefficient(p, f.F_SD, f.F_BC, c.a, s.Vc, c.stage, ops),
        # The step as computed, applied or not: where a rejected step (over-draining)
        # would have gone, for locating the event within the step (sweep.sensitivity).
        "proposed": {"Vc": u.Vc, "Vw": u.Vw, "Xc": u.Xc, "Xw": u.Xw, "Mw": f.Mw,
                     "W_thrust": u.W_thrust, "W_sd": u.W_sd, "W_ed": u.W_ed},
    }
    return new, diag


@dataclass
class StepClock:
    """Step 1: the instants and the stage of the step from ``t`` to ``t + dt``."""

    eps: Any  # slack of the time comparisons
    t: Any  # t
    t1: Any  # t + dt
    pre: Any  # stage 1 (mouth shut) at t + dt
    a: Any  # mouth area Ac(t + dt)
    opening: Any  # t + dt ≤ t_max
    partial: Any  # stage 4.2 (partial ejection)
    stage: Any  # 1, 2, 3, 41, 42


def step_stage(p: BLFmParameters, s: StepState, dt: Any, ops: Ops = NUMPY) -> StepClock:
    """Step 1: the stage from ``t + dt`` (area, opening, ejection; ``docs/model.md`` §5).

    Parameters
    ----------
    p : BLFmParameters
        The parameters.
    s : StepState
        The state at ``t``.
    dt : float or symbol
        Time step, s.
    ops : Ops
        Back-end.

    Returns
    -------
    StepClock
    """
    w = ops.where
    eps = _TIME_EPS * dt
    t0 = p.t_start
    t = t0 + s.k * dt
    t1 = t0 + (s.k + 1.0) * dt
    pre = t1 <= eps if p.pre_duration > 0 else False
    a = w(pre, 0.0, p.area(t1, ops))
    opening = t1 <= p.t_max + eps
    ejecting = ops.logical_and(ops.logical_not(opening), s.Vw > s.Vc)
    threshold = p.ejection_area_fraction * p.A_max
    small_mouth = (a < threshold) if p.ejection_below else (a > threshold)
    partial = ops.logical_and(ejecting, small_mouth)
    stage = w(pre, 1, w(opening, 2, w(partial, 42, w(ejecting, 41, 3))))
    return StepClock(eps, t, t1, pre, a, opening, partial, stage)


@dataclass
class StepForces:
    """Steps 2–4: the water meter, the forces and the accelerations of one step."""

    Mw: Any  # water meter after the step's inflow (eq. A3, A7), kg
    L: Any  # L at t, m
    F_BC: Any  # wall force, N
    thrust: Any  # T + Fext, N
    F_SD: Any  # shape drag, N
    F_ww: Any  # water-on-whale force, N
    ac: Any  # whale acceleration, m/s²
    aw: Any  # water acceleration, m/s²
    m_water_ok: Any  # the water's moving mass is positive
    m_whale_ok: Any  # the whale's moving mass is positive


def step_forces(p: BLFmParameters, s: StepState, c: StepClock, dt: Any,
                ops: Ops = NUMPY) -> StepForces:  # fmt: skip
    """Steps 2–4: water meter first (eq. A3, A7), forces, accelerations (eq. 3.1–3.2, A1–A2).

    Parameters
    ----------
    p : BLFmParameters
        The parameters.
    s : StepState
        The state at ``t``.
    c : StepClock
        The step's stage (:func:`step_stage`).
    dt : float or symbol
        Time step, s.
    ops : Ops
        Back-end.

    Returns
    -------
    StepForces
    """
    w = ops.where
    pre, a, opening, t, t1, eps = c.pre, c.a, c.opening, c.t, c.t1, c.eps
    t0 = p.t_start
    # 2. Water meter first; the buffer is captured just before opening.
    mw_start = w(t <= eps, p.buffer_mass, s.Mw) if p.pre_duration > 0 else s.Mw
    L = s.Xc - s.Xw
    mw1 = w(pre, s.Mw, mw_start + p.rho * a * (s.Vc - s.Vw) * dt)

    # 3. Forces.
    if p.gain_schedule is not None:
        gain = p.gain_schedule(t1, ops)
    else:
        gain = w(opening, p.gain_opening, p.gain_closing)
    # The law sees the instant the step's area belongs to (t + dt) and L at t, like Vc, Vw.
    F_BC = w(pre, 0.0, wall_force_at(p, gain, a, s.Vc, s.Vw, mw1, ops, L=L, t=t1))
    thrust_pre = piecewise_constant(t1 - t0, p.pre_thrust_starts, p.pre_thrust_values, ops)
    if p.thrust_schedule is not None:
        thrust_eng = p.thrust_schedule(t1, ops)
    else:
        thrust_eng = w(opening, p.thrust_opening, p.thrust_closing)
    thrust = w(pre, thrust_pre, thrust_eng)

    # 4. Accelerations.
    eng = engulfment_dynamics(p, a, opening, c.partial, s.Vc, s.Vw, mw1, L, thrust, F_BC, ops,
                              t=t1)
    dyn1 = pre_engulfment_dynamics(p, s.Vc, thrust, ops)
    m_water_ok = eng.m_water > 0
    m_whale_ok = eng.m_whale > 0
    ac = w(pre, dyn1.f_whale / p.Mc, eng.f_whale / w(m_whale_ok, eng.m_whale, 1.0))
    aw = w(pre, 0.0, eng.f_water / w(m_water_ok, eng.m_water, 1.0))
    F_SD = w(pre, dyn1.F_SD, eng.F_SD)
    F_ww = w(pre, 0.0, eng.F_ww)
    return StepForces(mw1, L, F_BC, thrust, F_SD, F_ww, ac, aw, m_water_ok, m_whale_ok)


@dataclass
class StepUpdate:
    """Steps 5–6 and the outline: the proposed state at ``t + dt``."""

    Vc: Any
    Vw: Any
    Xc: Any
    Xw: Any
    L: Any  # Xc − Xw after the step
    W_thrust: Any
    W_sd: Any
    W_ed: Any
    R: Any  # cavity radius at t + dt
    S_post: Any
    L_tmax: Any
    L_ventral: Any


def step_update(p: BLFmParameters, s: StepState, c: StepClock, f: StepForces, dt: Any,
                ops: Ops = NUMPY, work_new_displacement: bool = True) -> StepUpdate:  # fmt: skip
    """Steps 5–6: the Euler–Cromer update, the works, the ventral outline (eq. A4).

    Parameters
    ----------
    p : BLFmParameters
        The parameters.
    s : StepState
        The state at ``t``.
    c : StepClock
        The step's stage (:func:`step_stage`).
    f : StepForces
        The step's forces (:func:`step_forces`).
    dt : float or symbol
        Time step, s.
    ops : Ops
        Back-end.
    work_new_displacement : bool
        Works over ``Vc(t+dt)·dt`` (True) or ``Vc(t)·dt``.

    Returns
    -------
    StepUpdate
    """
    w = ops.where
    pre = c.pre
    # 5. Euler–Cromer update.
    vc1 = s.Vc + f.ac * dt
    vw1 = s.Vw + f.aw * dt
    xc1 = s.Xc + vc1 * dt
    # No water is engulfed before the mouth opens: the slug train starts at the joint,
    # so during stage 1 the (empty) train's front rides with the whale and L stays 0.
    xw1 = w(pre, xc1, s.Xw + vw1 * dt)
    L1 = xc1 - xw1

    # 6. Works over the whale's displacement.
    dx = (xc1 - s.Xc) if work_new_displacement else s.Vc * dt
    wt1 = s.W_thrust + f.thrust * dx
    wsd1 = s.W_sd + f.F_SD * dx
    wed1 = s.W_ed + f.F_BC * dx

    # Ventral outline (eq. A4): arc of the slugs up to t_max plus the straight part.
    r1 = cavity_radius(c.a, p.cavity_shape, p.skull_width, ops)
    grow = ops.logical_and(ops.logical_not(pre), c.opening)
    dr = r1 - w(c.t <= c.eps, 0.0, s.R_prev)
    rel = (vc1 - vw1) * dt
    arc = ops.sqrt(dr * dr + rel * rel)
    s_post1 = s.S_post + w(grow, arc, 0.0)
    l_tmax1 = w(grow, L1, s.L_tmax)
    l_ventral1 = w(pre, 0.0, s_post1 + ventral_anterior_length(p, c.t1, c.opening, L1, l_tmax1,
                                                                 ops))
    return StepUpdate(vc1, vw1, xc1, xw1, L1, wt1, wsd1, wed1, r1, s_post1, l_tmax1, l_ventral1)


def step_termination(p: BLFmParameters, s: StepState, c: StepClock, f: StepForces,
                     u: StepUpdate, ops: Ops = NUMPY) -> tuple[Any, Any]:  # fmt: skip
    """Step 7: the termination tests (``docs/model.md`` §5): the new status, and whether the
    step is applied.

    Tests that forbid the step come first (closure, over-draining, a vanishing mass, a
    divergence): the step is not applied.  Then full, the ventral limit, the end of a
    stage-1-only run.

    Parameters
    ----------
    p : BLFmParameters
        The parameters.
    s : StepState
        The state at ``t``.
    c, f, u : StepClock, StepForces, StepUpdate
        The step's stage, forces and proposed state.
    ops : Ops
        Back-end.

    Returns
    -------
    tuple
        ``status`` after the step (:class:`~lunge_ocp.core.vocabulary.Termination` codes;
        0 while running) and ``apply`` (the step is taken).
    """
    w = ops.where
    pre, eps, t1, stage, a = c.pre, c.eps, c.t1, c.stage, c.a
    mw1 = f.Mw
    active = s.status == 0
    # The ventral criterion is off when its limit is an infinite constant (known when
    # the step is built).  Then the outline, finite whenever the state is, is left out
    # of the tests, so that a traced step (the compiled batch) can drop its computation.
    ventral_on = not (isinstance(p.L_ventral_max, (int, float)) and math.isinf(p.L_ventral_max))
    checked = (u.L_ventral,) if ventral_on else ()
    finite = _all_finite(ops, u.Vc, u.Vw, u.Xc, u.Xw, u.W_thrust, u.W_sd, u.W_ed, *checked)
    in_range = ops.logical_and(finite, ops.logical_and(ops.fabs(u.Vc) <= p.speed_limit,
                                                       ops.fabs(u.Vw) <= p.speed_limit))
    closed_now = ops.logical_and(ops.logical_not(pre), t1 >= p.t_close - eps)
    overdrained = ops.logical_and(ops.logical_not(pre), mw1 <= 0)
    singular = ops.logical_and(
        ops.logical_not(pre),
        ops.logical_or(ops.logical_not(f.m_water_ok), ops.logical_not(f.m_whale_ok)),
    )
    unstable = ops.logical_not(in_range)
    # Two divergences are the model's own events, not the scheme's (the paper's readings):
    # - the cavity empties faster than it fills (Vw > Vc, Mw falling: over-draining,
    #   eq. 4.1-4.5) and the water's equation blows up on its way to Mw = 0;
    # - in stage 4.2 the moving column rho_w·Ac·L vanishes as the mouth shuts (L -> 0):
    #   its speed runs away just before t_close, which is the mouth's closure.
    # Both are then labelled by their event; any other divergence stays 'unstable'.
    # "Empties" = at its present rate the water meter reaches 0 within DRAIN_STEPS steps.
    draining = ops.logical_and(
        ops.logical_and(s.Vw > s.Vc, mw1 < s.Mw), mw1 + DRAIN_STEPS * (mw1 - s.Mw) <= 0
    )
    column_gone = ops.logical_and(stage == 42,
                                  p.rho * a * f.L <= COLUMN_COLLAPSE_FRACTION * mw1)
    collapse = ops.logical_and(ops.logical_and(ops.logical_not(pre), unstable), column_gone)
    overdrain_div = ops.logical_and(
        ops.logical_and(ops.logical_not(pre), unstable),
        ops.logical_and(draining, ops.logical_not(column_gone)),
    )
    full = ops.logical_and(ops.logical_not(pre), u.L >= p.L_fill)
    if ventral_on:
        ventral = ops.logical_and(ops.logical_not(pre), u.L_ventral >= p.L_ventral_max)
    else:
        ventral = False
    # A stage-1-only run ends at the moment the mouth would open.
    end_time = False if p.engulfment else (t1 >= -eps)

    reject = ops.logical_or(ops.logical_or(closed_now, overdrained),
                            ops.logical_or(singular, unstable))
    reason_before = w(closed_now, int(Termination.closed),
                      w(overdrained, int(Termination.overdrained),
                        w(singular, int(Termination.singular),
                          w(collapse, int(Termination.closed),
                            w(overdrain_div, int(Termination.overdrained),
                              int(Termination.unstable))))))  # fmt: skip
    reason_after = w(full, int(Termination.full),
                     w(ventral, int(Termination.ventral_limit),
                       w(end_time, int(Termination.end_time), 0)))  # fmt: skip
    status1 = w(active, w(reject, reason_before, reason_after), s.status)
    apply = ops.logical_and(active, ops.logical_not(reject))
    return status1, apply


#: In stage 4.2, a divergence with the moving column rho_w·Ac·L below this fraction of the
#: engulfed mass is the mouth's closure (the column has vanished), not an unstable step.
#: The runs this concerns have 0.1-0.2 %; a run with a column of 1 % is still moving water.
COLUMN_COLLAPSE_FRACTION = 0.01
#: A divergence while Vw > Vc and the water meter, at its present rate, reaches 0 within
#: this many steps is over-draining (the water's equation divides by a vanishing Mw).
DRAIN_STEPS = 100


def _all_finite(ops: Ops, *xs: Any) -> Any:
    if ops.name == "numpy":
        out = np.ones(np.shape(xs[0]), bool)
        for x in xs:
            out &= np.isfinite(x)
        return out
    ok = True
    for x in xs:
        ok = ops.logical_and(ok, ops.fabs(x) < math.inf)
    return ok


def max_steps(p: BLFmParameters, dt: float) -> int:
    """An upper bound on the number of steps any run can take.

    Parameters
    ----------
    p : BLFmParameters
        The parameters (its stage-1 duration and ``t_close``).
    dt : float
        Time step, s.

    Returns
    -------
    int
    """
    span = p.pre_duration + (float(np.max(p.t_close)) if p.engulfment else 0.0)
    too_many = step_cap_message(float(span), float(dt))
    if too_many:  # problem files are checked when loaded; this guards the Python API
        raise ValueError(f"dt = {dt!r}: expected {too_many}")
    return int(math.ceil(span / dt)) + 2


@dataclass
class Trajectory:
    """What :func:`integrate` returns: the final state and, if recorded, the time series."""

    final: StepState
    series: dict[str, np.ndarray] | None


def integrate(
    p: BLFmParameters,
    dt: float,
    n: int = 1,
    record: bool = False,
    work_new_displacement: bool = True,
) -> Trajectory:
    """Run the Euler–Cromer scheme for ``n`` runs at once until every one has stopped.

    With ``record`` the time series of run 0 is kept (rows: the initial state,
    then one row per applied step).

    Parameters
    ----------
    p : BLFmParameters
        The parameters; numeric fields may be arrays of ``n`` values.
    dt : float
        Time step, s (appendix A.1; the paper's reference 0.01 s).
    n : int
        Number of runs advanced together.
    record : bool
        Keep the time series of run 0.
    work_new_displacement : bool
        Works over ``Vc(t+dt)·dt`` (True) or ``Vc(t)·dt``.

    Returns
    -------
    Trajectory
        The final state of every run and, with ``record``, run 0's time series
        (``t``, ``stage``, ``Vc``, ``Vw``, ``L``, ``Mw``, the forces and works, ...).
    """
    s = initial_state(p, n)
    ops = NUMPY
    if n == 1:
        # One run: plain floats are several times faster than arrays of one element.
        ops = PYFLOAT
        p = _as_scalar_parameters(p)
        s = StepState(**{k: float(v[0]) for k, v in s.as_dict().items()})
    limit = max_steps(p, dt)
    keys: list[str] = []
    table: np.ndarray | None = None
    n_rows = 0
    if record:
        # One preallocated table, its pages touched only as rows are written: 152 bytes a
        # step instead of ~1.3 kB for a dict per step (memory bounded with the step cap).
        first = _initial_row(p, s)
        keys = list(first)
        table = np.empty((len(keys), limit + 1))  # one contiguous row per series
        table[:, 0] = [first[k] for k in keys]
        n_rows = 1
    with np.errstate(all="ignore"):
        for _ in range(limit):
            s, diag = euler_cromer_step(p, s, dt, ops, work_new_displacement)
            if table is not None and bool(np.asarray(diag["applied"]).reshape(-1)[0]):
                row = _row(s, diag, p)
                table[:, n_rows] = [row[k] for k in keys]
                n_rows += 1
            if not np.any(np.asarray(s.status) == 0):
                break
    if n == 1:
        s = StepState(**{k: np.array([v], float) for k, v in s.as_dict().items()})
    # A run still going after the bound would be a bug in the stage logic: name it.
    s.status = np.where(s.status == 0, int(Termination.singular), s.status)
    series = None
    if table is not None:
        # Views, not copies: the unused tail of the table was never touched (never paged in).
        series = {key: table[j, :n_rows] for j, key in enumerate(keys)}
    return Trajectory(final=s, series=series)


def _as_scalar_parameters(p: BLFmParameters) -> BLFmParameters:
    """The same parameters with every numeric field (and schedule output) a Python float."""
    changes: dict[str, Any] = {}
    for name in BLFmParameters.numeric_fields():
        value = getattr(p, name)
        if isinstance(value, tuple):
            changes[name] = tuple(_pick0(v) for v in value)
        else:
            changes[name] = _pick0(value)
    for name in ("thrust_schedule", "gain_schedule"):
        fn = getattr(p, name)
        if fn is not None:
            changes[name] = lambda t, ops, fn=fn: _pick0(fn(t, ops))
    return p.with_values(**changes)


def _pick0(x: Any) -> float:
    return float(np.asarray(x, float).reshape(-1)[0])


def record_channels(s: StepState, diag: dict[str, Any], p: BLFmParameters) -> dict[str, Any]:
    """One row of the time series: the state after a step and the step's forces.

    The channels of ``SimulationResult.series``, in order; written against any
    back-end (the compiled engine traces it with the step).

    Parameters
    ----------
    s : StepState
        The state after the step.
    diag : dict
        The step's diagnostics (:func:`euler_cromer_step`).
    p : BLFmParameters
        The parameters (``rho`` for the pressure gradient).

    Returns
    -------
    dict
        ``t``, ``stage``, ``Vc`` ... ``W_ed`` (:data:`RECORD_CHANNELS`).
    """
    return {
        "t": diag["t"],
        "stage": diag["stage"],
        "Vc": s.Vc,
        "Vw": s.Vw,
        "Xc": s.Xc,
        "Xw": s.Xw,
        "L": s.Xc - s.Xw,
        "Mw": s.Mw,
        "Ac": diag["Ac"],
        "F_BC": diag["F_BC"],
        "F_SD": diag["F_SD"],
        "F_ww": diag["F_ww"],
        "thrust": diag["thrust"],
        "C_total": diag["C_total"],
        "dPdX": p.rho * diag["aw"],
        "L_ventral": s.L_ventral,
        "W_thrust": s.W_thrust,
        "W_sd": s.W_sd,
        "W_ed": s.W_ed,
    }


#: The channels of a recorded trajectory, in order (the compiled recorder's row layout).
RECORD_CHANNELS: tuple[str, ...] = ("t", "stage", "Vc", "Vw", "Xc", "Xw", "L", "Mw", "Ac",
                                    "F_BC", "F_SD", "F_ww", "thrust", "C_total", "dPdX",
                                    "L_ventral", "W_thrust", "W_sd", "W_ed")


def _row(s: StepState, diag: dict[str, Any], p: BLFmParameters) -> dict[str, float]:
    return {k: _pick0(v) for k, v in record_channels(s, diag, p).items()}


def _initial_row(p: BLFmParameters, s: StepState) -> dict[str, float]:
    """Row of the initial state, with the forces that act at that instant."""
    vc = _pick0(s.Vc)
    if p.pre_duration > 0:
        thrust = float(p.pre_thrust_values[0])
        dyn = pre_engulfment_dynamics(p, vc, thrust)
        stage, area, f_bc = 1, 0.0, 0.0
    else:
        thrust = _pick0(p.thrust_opening if p.thrust_schedule is None
                        else p.thrust_schedule(0.0, NUMPY))
        gain = _pick0(p.gain_opening if p.gain_schedule is None else p.gain_schedule(0.0, NUMPY))
        area = float(p.area(0.0))
        mw = _pick0(s.Mw)
        f_bc = _pick0(wall_force_at(p, gain, area, vc, 0.0, mw, L=0.0, t=0.0))
        dyn = engulfment_dynamics(p, area, True, False, vc, 0.0, mw, 0.0, thrust, f_bc, t=0.0)
        stage = 2
    diag = {
        "t": p.t_start,
        "stage": stage,
        "Ac": area,
        "F_BC": f_bc,
        "F_SD": dyn.F_SD,
        "F_ww": dyn.F_ww,
        "thrust": thrust,
        "aw": 0.0,
        "C_total": total_drag_coefficient(p, dyn.F_SD, f_bc, area, vc, stage),
    }
    return _row(s, diag, p)
