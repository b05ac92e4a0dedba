"""The numbers the optimal-lunge conclusions rest on: sources, sensitivities, equal terms."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lunge_ocp.commands.cli import main
from lunge_ocp.commands.ocp_report import (
    HEADLINE_BOUNDS,
    _balance,
    _inflow_ratio,
    _reacceleration,
    _row_run,
)
from lunge_ocp.forward.api import simulate
from lunge_ocp.inputs.problem import load_problem
from lunge_ocp.ocp.declaration import load_ocp_problem
from lunge_ocp.ocp.solve import solve_ocp

ROOT = Path(__file__).resolve().parents[1]
OCP = ROOT / "problems" / "ocp"
PAPER = ROOT / "problems" / "potvin2009"


@pytest.mark.parametrize("key,name,what,paths,values", HEADLINE_BOUNDS)
def test_every_headline_bound_has_a_source_or_says_assumption(key, name, what, paths, values):
    problem = load_ocp_problem(OCP / f"{name}.yaml")
    for path in paths:
        text = problem.sources.get(path, "")
        assert len(text) > 20, (name, path)
        # A source names a publication (a year) or declares itself an assumption.
        assert "ASSUMPTION" in text or any(str(y) in text for y in range(1950, 2030)) \
            or text.startswith("as "), (name, path, text)
    assert len(values) >= 3 and min(values) < max(values)


def test_a_source_for_a_field_the_file_lacks_is_one_line_exit_2(capsys):
    code = main(["validate", str(OCP / "min_energy_force.yaml"), "--set",
                 "sources={ocp.constraints.inflow.deltaa: typo}"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err and "inflow.deltaa" in err


def test_the_paper_runs_inflow_ratio_falls_below_the_bound_they_were_said_to_justify():
    """(Vc − Vw)/Vc of runs 1040/1050 while the mouth opens falls to 0.455 and 0.411 (at the
    end of the opening, 3.04 s); 0.85 is the time mean, not a lower bound. The force file's
    δ = 0.5 therefore has no support in these runs."""
    r40 = _inflow_ratio(simulate(load_problem(PAPER / "run1040.yaml"), 0.001))
    r50 = _inflow_ratio(simulate(load_problem(PAPER / "run1050.yaml"), 0.001))
    assert r40["min"] == pytest.approx(0.455, abs=0.002)
    assert r50["min"] == pytest.approx(0.411, abs=0.002)
    assert r40["t_min_s"] == pytest.approx(r40["t_max_s"], abs=0.01)
    assert 0.80 < r40["mean"] < 0.90 and 0.80 < r50["mean"] < 0.90
    delta = load_ocp_problem(OCP / "min_energy_force.yaml").ocp.constraints.inflow.delta
    assert delta > max(r40["min"], r50["min"])


def test_reacceleration_equals_the_whale_energy_balance():
    """½Mc(Vc(0)² − Vc(t_close)²) = W_E + W_SD − W_T (eq. 3.1 times Vc, integrated): so at
    η = 1 charging it turns W_T + W_E into 2 W_E + W_SD. Run 1040 at dt = 1 ms, both ways."""
    res = simulate(load_problem(PAPER / "run1040.yaml", ["initial.buffer_mass_kg=500"]), 0.001)
    row = _row_run("run1040", res)
    assert row["reacceleration"] > 1e4
    assert _balance(row) == pytest.approx(row["reacceleration"], rel=5e-3)


@pytest.mark.slow
def test_reacceleration_with_water_charges_the_engulfed_water():
    problem = load_ocp_problem(OCP / "min_energy_shove.yaml",
                               ["ocp.transcription.intervals=40"])
    sol = solve_ocp(problem, checks=False)
    end = sol.end_state()
    t = sol.summary()["terms"]
    vc0 = sol.summary()["Vc_opening_m_s"]
    Mc = float(sol.transcription.base.Mc)
    whale = _reacceleration(Mc, vc0, end["Vc"])
    water = 0.5 * end["Mw"] * (vc0**2 - end["Vw"] ** 2)
    assert t["reacceleration_work_J"] == pytest.approx(whale, rel=1e-6)
    assert t["reacceleration_work_with_water_J"] == pytest.approx(whale + water, rel=1e-6)
    assert water > 0.1 * whale  # the water's share is not negligible


@pytest.mark.slow
def test_multiplier_derivative_of_a_bound_entry_matches_re_solves():
    """dJ*/dκ_max from the multipliers of the shove-gain bound (a list entry, bounds.opening.1)
    against the central difference of two re-solves: the bound is active, so both are large."""
    from lunge_ocp.sweep.ocp_sweep import objective_sensitivity

    sets = ["ocp.transcription.intervals=40"]
    path = "ocp.controls.wall.bounds.opening.1"
    sens = objective_sensitivity(load_ocp_problem(OCP / "min_energy_shove.yaml", sets),
                                 paths=[path])
    d = sens["derivatives"][path]
    J = [solve_ocp(load_ocp_problem(OCP / "min_energy_shove.yaml", [*sets, f"{path}={k}"]),
                   checks=False).objective_J for k in (0.99, 1.01)]
    assert abs(d) > 1000
    assert d == pytest.approx((J[1] - J[0]) / 0.02, rel=0.02)
    assert np.isfinite(sens["objective_J"])


def test_first_pulse_is_the_first_peak_and_the_minimum_after_it():
    """The free force's first act, as ``REPORT.md`` states it (not a typed "about 0.1 s")."""
    from lunge_ocp.commands.ocp_report import _first_pulse

    t = np.linspace(0.0, 1.0, 101)
    force = np.where(t <= 0.07, t / 0.07 * 11e3,
                     np.where(t <= 0.14, 11e3 - (t - 0.07) / 0.07 * 10e3, 1e3 + (t - 0.14) * 5e3))
    table = {"t_s": np.concatenate([[-0.5], t]), "phase": np.concatenate([[1], np.full(101, 2)]),
             "F_BC_N": np.concatenate([[50e3], force])}  # a larger force before opening: ignored

    class Solution:
        pass

    sol = Solution()
    sol.table = table
    pulse = _first_pulse(sol)
    assert pulse["fo_pulse_peak_t"] == pytest.approx(0.07)
    assert pulse["fo_pulse_peak_kN"] == pytest.approx(11.0)
    assert pulse["fo_pulse_end"] == pytest.approx(0.14)


def test_report_json_holds_every_number_the_report_names():
    """A page that quotes the committed report reads ``report.json``'s ``values``; every
    numeric field of the template must be there."""
    import json
    import re

    template = (ROOT / "src" / "lunge_ocp" / "commands" / "report_template.md").read_text()
    numeric = set(re.findall(r"\{(\w+):[^}]*[dfegs%]\}", template)) - {"tolerances"}
    values = json.loads((ROOT / "results" / "ocp" / "report.json").read_text())["values"]
    missing = sorted(k for k in numeric if k not in values)
    assert not missing, missing
