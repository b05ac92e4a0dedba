"""Forces of the BLFm (Potvin et al. 2009, §2.5, §3.2–3.4).

Each function is written once against an :class:`~lunge_ocp.ops.Ops` back-end
so that the simulator (numpy) and the optimal-control transcription (CasADi)
evaluate the same expressions.

Adding a wall-force law: write ``def my_law(gain, ctx, ops)`` returning
``F_BC`` in newtons and register it in :data:`WALL_FORCE_LAWS` with the unit of
its gain.  Nothing else needs to change: the problem schema, the simulator
and the collocation read the registry.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from .morphology import cavity_radius
from .ops import NUMPY, Ops

__all__ = [
    "WallForceContext",
    "WallForceLaw",
    "WALL_FORCE_LAWS",
    "wall_force",
    "drag_area",
    "shape_drag",
    "water_drag",
    "piecewise_constant",
]


# --------------------------------------------------------------------------
# Shape (external) drag, eq. 3.3–3.6, and water-to-water drag, eq. 3.9–3.10
# --------------------------------------------------------------------------


def drag_area(
    phase: str | Any,
    area: Any,
    A_max: Any,
    frontal_area: Any,
    CD1: Any,
    CD2: Any,
    CD34: Any,
    ops: Ops = NUMPY,
    opening: Any = None,
) -> Any:
    """Stage-wise drag area ``C·S`` in m² (eq. 3.4–3.6).

    ``phase`` is ``"pre"`` (stage 1: ``CD1·Ac1``), ``"opening"`` (stage 2:
    ``CD2·Ac + CD1·Ac1``), ``"closing"`` (stages 3–4: ``CD34·Amax + CD1·Ac1``)
    or ``"engulfment"``, in which case the boolean ``opening`` (array or
    symbol) chooses between the last two.
    """
    body = CD1 * frontal_area
    if phase == "pre":
        return body * 1.0
    if phase == "opening":
        return CD2 * area + body
    if phase == "closing":
        return CD34 * A_max + body
    if phase == "engulfment":
        return ops.where(opening, CD2 * area, CD34 * A_max) + body
    raise ValueError(f"unknown phase {phase!r}")


def shape_drag(rho: Any, cs: Any, Vc: Any, ops: Ops = NUMPY) -> Any:
    """External drag ``F_SD = ½ ρw C S Vc²`` (eq. 3.3), opposing the motion.

    Written ``Vc·|Vc|`` so that a whale pushed backwards is still braked.
    """
    return 0.5 * rho * cs * Vc * ops.fabs(Vc)


def water_drag(rho: Any, CDww: Any, area: Any, Vc: Any, Vw: Any, ops: Ops = NUMPY) -> Any:
    """Water-to-water drag on re-exiting water (eq. 3.9–3.10): zero unless ``Vw > Vc``."""
    return ops.where(Vw > Vc, 0.5 * CDww * area * rho * Vw * Vw, 0.0)


# --------------------------------------------------------------------------
# Buccal-cavity wall force laws, §2.5 (eq. 2.1, 2.3–2.5)
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class WallForceContext:
    """What a wall-force law may depend on at one instant."""

    area: Any  # Ac(t), m^2
    Vc: Any  # whale speed, m/s
    Vw: Any  # engulfed-water speed, m/s
    Mw: Any  # engulfed mass, kg
    rho: Any  # water density, kg/m^3
    skull_width: Any  # w, m (half-ellipsoid profile)


@dataclass(frozen=True)
class WallForceLaw:
    """A wall-force law: ``F_BC = fn(gain, ctx, ops)`` and the unit of its gain."""

    name: str
    equation: str
    gain_unit: str
    fn: Callable[[Any, WallForceContext, Ops], Any]
    #: True when F_BC is proportional to the gain (lets the OCP use the gain as control).
    linear_in_gain: bool = True


def _compliant(gain: Any, ctx: WallForceContext, ops: Ops) -> Any:
    return 0.0 * gain


def _constant(gain: Any, ctx: WallForceContext, ops: Ops) -> Any:
    return gain * 1.0


def _dynamic_pressure(gain: Any, ctx: WallForceContext, ops: Ops) -> Any:
    dv = ctx.Vc - ctx.Vw
    return gain * ctx.area * 0.5 * ctx.rho * dv * dv


def _shove_half_circle(gain: Any, ctx: WallForceContext, ops: Ops) -> Any:
    return gain * cavity_radius(ctx.area, "half_circle", ctx.skull_width, ops) * ctx.Mw


def _shove_half_ellipsoid(gain: Any, ctx: WallForceContext, ops: Ops) -> Any:
    return gain * cavity_radius(ctx.area, "half_ellipsoid", ctx.skull_width, ops) * ctx.Mw


WALL_FORCE_LAWS: dict[str, WallForceLaw] = {
    law.name: law
    for law in (
        WallForceLaw("compliant", "2.3", "(none)", _compliant),
        WallForceLaw("constant", "—", "N", _constant),
        WallForceLaw("dynamic_pressure", "2.1", "dimensionless (k_DP)", _dynamic_pressure),
        WallForceLaw("shove_half_circle", "2.4", "s^-2 (k_S1/tau^2)", _shove_half_circle),
        WallForceLaw("shove_half_ellipsoid", "2.5", "s^-2 (k_S2/tau^2)", _shove_half_ellipsoid),
    )
}


def wall_force(law: str, gain: Any, ctx: WallForceContext, ops: Ops = NUMPY) -> Any:
    """Buccal-cavity wall force ``F_BC`` in newtons (= engulfment drag on the whale)."""
    return WALL_FORCE_LAWS[law].fn(gain, ctx, ops)


# --------------------------------------------------------------------------
# Thrust + external forces: piecewise-constant schedules
# --------------------------------------------------------------------------


def piecewise_constant(
    t: Any, starts: Sequence[float], values: Sequence[Any], ops: Ops = NUMPY
) -> Any:
    """Value of a right-continuous step schedule: ``values[i]`` on ``[starts[i], starts[i+1])``.

    Times before ``starts[0]`` take ``values[0]``.
    """
    out = values[0] * 1.0
    for s, v in zip(starts[1:], values[1:]):
        out = ops.where(t >= s, v, out)
    return out
