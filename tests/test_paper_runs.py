"""The numbers of Potvin et al. (2009) that the simulator must reproduce.

Tolerances are the paper's rounding plus the discretisation at dt = 0.01 s.
"""

from __future__ import annotations

import numpy as np
import pytest

from lunge_ocp.physics.model import overdraining_thresholds

from conftest import run


@pytest.mark.parametrize("displacement", ["new", "old"])
def test_run0203_pre_engulfment_energies(displacement):
    """Both readings of the works' displacement (``numerics.work_displacement``; the model
    page says both give run 0203 within 1 %)."""
    s = run("run0203", f"numerics.work_displacement={displacement}").summary()
    assert s["termination"] == "end_time"
    assert s["t_end_s"] == pytest.approx(10.0, abs=1e-9)
    assert s["work_J"]["thrust"] == pytest.approx(196_830, rel=0.01)
    assert s["work_J"]["shape_drag"] == pytest.approx(14_424, rel=0.01)
    assert s["ke_whale_end_J"] - s["ke_whale_initial_J"] == pytest.approx(181_562, rel=0.01)
    assert s["Vc_end_m_s"] == pytest.approx(2.95, abs=0.02)
    # Stage 1 has no engulfment drag and no water.
    assert s["work_J"]["engulfment_drag"] == 0.0


def test_run1041_compliant_fills_at_max_gape():
    s = run("run1041").summary()
    assert s["termination"] == "full"
    assert s["t_end_s"] == pytest.approx(3.0, abs=0.3)
    assert s["Mw_end_kg"] == pytest.approx(40_000, abs=2_000)
    assert s["L_end_m"] >= 8.0  # it stops on the step that reaches L_fill


def test_compliant_variants_fill_in_the_paper_order():
    t1041 = run("run1041").t_end
    assert run("run2062").termination.name == "full"
    assert 0.6 <= run("run2062").t_end - t1041 <= 1.4
    assert run("run1060").termination.name == "full"
    assert run("run1060").t_end < t1041
    assert run("run1061").termination.name == "full"


def test_run1062_dynamic_pressure_incomplete():
    r = run("run1062")
    assert r.termination.name == "closed"
    assert r.summary()["L_end_m"] == pytest.approx(6.0, abs=0.5)
    # The spike at t ~ 0: eq. 4.3 gives Vw(t2) = Vc(t1) k_DP / 2 exactly at the first step.
    assert r["Vw"][1] == pytest.approx(3.0 * 1.5 / 2, rel=1e-3)


def test_kdp_above_two_overdrains():
    r = run("overdrain_kdp2.1")
    assert r.termination.name == "overdrained"


def test_run1066_buffer_removes_the_jump():
    r = run("run1066")
    s = r.summary()
    assert s["termination"] == "closed"
    assert s["L_end_m"] < 7.5
    assert r["Vw"][1] < 0.5


def test_constant_force_around_the_eq_4_1_threshold():
    assert run("constant_low").termination.name == "full"  # 100 N < ~216 N for this Ac(dt)
    assert run("constant_high").termination.name == "overdrained"  # 500 N


def test_run1064_ejects_water_before_closure():
    r = run("run1064")
    assert r.termination.name == "closed"
    assert np.max(r["Mw"]) - r["Mw"][-1] >= 5_000


def test_run1040_fills_at_closure_with_the_hook():
    r = run("run1040")
    s = r.summary()
    assert s["termination"] == "closed"
    assert s["L_end_m"] >= 7.5
    t_end = r.t[-1]
    i = int(np.searchsorted(r.t, t_end - 0.5))
    assert r["Vw"][i] == pytest.approx(1.0, abs=0.2)
    last = r.t > t_end - 0.5
    stage42 = r.series["stage"] == 42
    assert stage42.any() and np.all(last[stage42]), "stage 4.2 only in the last 0.5 s"
    first42 = int(np.argmax(stage42))
    assert r["Vw"][-1] > r["Vw"][first42 - 1], "Vw rises during partial ejection"
    w = s["work_J"]
    assert w["shape_drag"] + w["engulfment_drag"] == pytest.approx(211_500, rel=0.03)
    assert w["thrust"] == pytest.approx(15_750, rel=0.03)
    assert s["ke_whale_initial_J"] == pytest.approx(225_000, rel=1e-12)


def test_run1050_half_ellipsoid_like_1040():
    s = run("run1050").summary()
    assert s["termination"] == "closed"
    assert s["L_end_m"] >= 7.5
    assert s["Vw_end_m_s"] == pytest.approx(1.1, abs=0.2)


def test_overdraining_thresholds_with_the_papers_rounding():
    th = overdraining_thresholds(area_t2=0.02, Vc_t1=3.0, dt=0.01, skull_width=2.2, rho=1025.0)
    assert th["F_BC_N"] == pytest.approx(184, abs=1)
    assert th["k_S1_s2"] == pytest.approx(2659, abs=1)
    assert th["k_S2_s2"] == pytest.approx(25_918, abs=1)
    assert th["k_DP"] == 2.0


def test_summary_reports_the_problems_own_thresholds():
    r = run("run1040")
    th = r.summary()["overdraining_thresholds"]
    a = float(r.params.mouth(0.01))
    assert th["F_BC_N"] == pytest.approx(1025.0 * a * 9.0)
    assert th["k_S1_s2"] == pytest.approx(3.0 / (np.sqrt(2 * a / np.pi) * 0.01))


def test_shove_threshold_is_where_the_first_step_overdrains():
    """Eq. 4.4 is exact for this scheme: just below it the first step keeps Vw < Vc."""
    k = run("run1040").summary()["overdraining_thresholds"]["k_S1_s2"]
    below = run("run1040", f"wall_force.opening_gain={0.99 * k}")
    above = run("run1040", f"wall_force.opening_gain={1.01 * k}")
    assert below["Vw"][1] < 3.0 < above["Vw"][1]
