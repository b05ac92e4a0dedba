"""The checks that decide an optimum's status, the registries, and whales other than the fin.

Every test here fails on a solver that calls an optimum ``converged`` on Ipopt's word alone.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lunge_ocp.commands.cli import EXIT_NOT_CONVERGED, main
from lunge_ocp.commands.ocp_report import EQUAL_MESH_ROW
from lunge_ocp.forward.api import simulate_parameters
from lunge_ocp.ocp.declaration import load_ocp_problem, wall_bounds
from lunge_ocp.ocp.guess import Guess
from lunge_ocp.ocp.names import FRAGILE, MESH_UNCONVERGED, REPLAY_MISMATCH, SUCCESS
from lunge_ocp.ocp.replay import Replayer
from lunge_ocp.ocp.solve import solve_ocp
from lunge_ocp.ocp.terms import OBJECTIVE_TERMS, ObjectiveTerm, ocp_outputs, register_objective_term
from lunge_ocp.ocp.transcription import Mesh, build_meshes

ROOT = Path(__file__).resolve().parents[1]
OCP = ROOT / "problems" / "ocp"
NO_MESH = ["ocp.solver.mesh_check=false"]


def whale_overrides(length_m: float, mass_kg: float) -> list[str]:
    """A rorqual of ``length_m`` by geometric scaling of the paper's 20 m fin whale.

    Lengths scale with s = L/20 (skull width, jaw, fill length), areas with s²
    (frontal area, the mouth area), times with s (the mouth opens and closes
    at the same speeds): Ac(t) = s² Ac_fin(t/s), so the coefficient of tⁱ is
    multiplied by s^(2−i), the gape angle's by s^(−i).  The buffer scales with
    s³; the mass is the allometric one given (geometric scaling would give a
    lighter minke and humpback than tagged animals).
    """
    s = length_m / 20.0
    area = [c * s ** (2 - i) for i, c in enumerate([0.0, 2.321, 1.851, -0.729, 0.059])]
    gape = [c * s ** (-i) for i, c in
            enumerate([0.0069, -12.8724, 36.219, -11.758, 0.9668])]
    return [f"whale.mass_kg={mass_kg}", f"whale.frontal_area_m2={7.0 * s * s:.6g}",
            f"whale.skull_width_m={2.2 * s:.6g}", f"whale.jaw_length_m={4.1 * s:.6g}",
            f"whale.fill_length_m={8.0 * s:.6g}",
            "mouth.area_polynomial_m2=[" + ", ".join(f"{c:.8g}" for c in area) + "]",
            "mouth.gape_polynomial_deg=[" + ", ".join(f"{c:.8g}" for c in gape) + "]",
            f"initial.buffer_mass_kg={500 * s ** 3:.6g}"]


MINKE = whale_overrides(8.0, 6000.0)
HUMPBACK = whale_overrides(13.0, 25000.0)
BLUE = whale_overrides(24.0, 90000.0)


def test_traced_replay_is_the_simulator(tmp_path):
    """The replay's traced step gives the simulator's own trajectory (same code, same numbers)."""
    sol = solve_ocp(load_ocp_problem(OCP / "min_energy_shove.yaml", NO_MESH), checks=False)
    rp = Replayer(sol)
    r = rp.run(0.001)
    sim = simulate_parameters(rp.simulator_parameters(), 0.001)
    assert sim.termination.name == "closed"
    n = min(r["t"].size, sim.series["t"].size)
    assert n == sim.series["t"].size
    for key in ("L", "Vc", "Vw", "Mw"):
        np.testing.assert_allclose(r[key][:n], sim.series[key][:n], rtol=1e-10, atol=1e-9)


def test_old_plug_optimum_is_rejected_by_the_checks(capsys, tmp_path):
    """The old free-force problem (exploit_plug.yaml) is Ipopt-optimal but not realisable."""
    sol = solve_ocp(load_ocp_problem(OCP / "exploit_plug.yaml"))
    assert sol.ipopt_converged
    assert sol.status in (REPLAY_MISMATCH, FRAGILE)
    # Not stopped at full: the same controls over-fill by a metre and a half by closure.
    assert sol.replay["L_end_m"] - 8.0 > 1.0
    assert not sol.robustness["ok"]  # the plug is a knife edge as well
    code = main(["solve", str(OCP / "exploit_plug.yaml"), "--out", str(tmp_path / "plug"),
                 "--no-figures"])
    assert code == EXIT_NOT_CONVERGED
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and ("replay_mismatch" in err or "fragile" in err)
    summary = json.loads((tmp_path / "plug" / "summary.json").read_text())
    assert summary["status"] == sol.status and summary["check_failure"]


def test_old_plug_without_buffer_is_not_converged():
    problem = load_ocp_problem(OCP / "exploit_plug.yaml", ["initial.buffer_mass_kg=0"])
    sol = solve_ocp(problem)
    assert sol.status not in SUCCESS, sol.summary()["replay"]


@pytest.mark.parametrize("n, buffer", [(60, None), (120, None), (60, 0), (120, 0)])
def test_well_posed_force_problem_is_confirmed_and_mesh_converged(n, buffer):
    """min_energy_force, with its 500 kg buffer and without one (mesh checks N → 2N).

    Without the buffer the cavity fills from empty: the old formulation (a piecewise-
    constant force, F_BC ≤ 40 kN·Mw/500 kg) was replay_mismatch at 120 intervals (ΔL
    0.09 m) and fragile at 60 (a 1 % shift of the schedule: 0.10 m).
    """
    sets = [] if buffer is None else [f"initial.buffer_mass_kg={buffer}"]
    sol = solve_ocp(load_ocp_problem(OCP / "min_energy_force.yaml", sets), intervals=n)
    assert sol.status == "converged", sol.check_failure
    assert sol.mesh["ok"] and sol.replay["ok"] and sol.robustness["ok"]
    # A bounded, continuous force from 0, whose rate is bounded on every interval.
    assert sol.summary()["F_BC_max_N"] <= 40000 + 1e-6
    nodes = np.concatenate([sol.wall_nodes["opening"], sol.wall_nodes["closing"][1:]])
    h = np.diff(sol.edges("opening"))  # graded: the first interval is the shortest
    assert h[0] < h[-1] / 1.9
    assert abs(nodes[0]) < 1e-6 and abs(sol.wall_nodes["closing"][0]
                                        - sol.wall_nodes["opening"][-1]) < 1e-6
    rates = np.abs(np.diff(sol.wall_nodes["opening"])) / h
    assert rates.max() <= 160000 * (1 + 1e-6)
    # The plug is ruled out: the water enters at no less than half the whale's speed.
    tb = sol.table
    opening = tb["phase"] == 2
    assert np.all(tb["Vc_m_s"][opening] - tb["Vw_m_s"][opening]
                  >= 0.5 * tb["Vc_m_s"][opening] - 1e-6)
    # The pouch pushes in proportion to (Mw/500 kg)^3 below 500 kg.
    assert np.all(tb["F_BC_N"] <= 40000 * (tb["Mw_kg"] / 500) ** 3 + 0.05)  # Ipopt: ~1e-3 N


def test_equal_intervals_leave_the_force_problem_mesh_unconverged():
    """Ungraded, 60 intervals: the pulse at mouth opening is resolved to 0.1 s intervals and
    J moves by about 1 % on doubling the mesh (the reason for ``opening_grading``)."""
    sol = solve_ocp(load_ocp_problem(OCP / "min_energy_force.yaml",
                                     ["ocp.transcription.opening_grading=1"]), intervals=60)
    assert sol.status == MESH_UNCONVERGED, sol.check_failure
    assert sol.mesh["relative_change"] < -0.01
    assert sol.replay["ok"] and sol.robustness["ok"]


def test_graded_mesh_is_nested_and_keeps_t_max():
    """2N graded intervals contain the N nodes; the phase ends exactly on t_max."""
    problem = load_ocp_problem(OCP / "min_energy_force.yaml")
    coarse, fine = build_meshes(problem, 60), build_meshes(problem, 60, factor=2)
    for c, f in zip(coarse, fine):
        assert f.n == 2 * c.n
        np.testing.assert_allclose(f.grid[::2], c.grid, rtol=0, atol=1e-12)
        assert c.grid[-1] == c.t1 and f.grid[-1] == f.t1
    opening = coarse[0]
    w = opening.widths
    np.testing.assert_allclose(w[1:] / w[:-1], 2.0 ** (1 / opening.n))
    assert w.sum() == pytest.approx(opening.t1)
    assert np.all(np.diff(coarse[1].widths) < 1e-12)  # closing: equal intervals


def test_a_piecewise_constant_force_without_buffer_is_not_converged():
    """The same problem with the force held per interval (a step on a few kg of water)."""
    sets = ["initial.buffer_mass_kg=0", "ocp.controls.wall.hold=interval",
            "ocp.constraints.wall_mass.exponent=1", "ocp.solver.replay_dt_s=0.001"]
    sol = solve_ocp(load_ocp_problem(OCP / "min_energy_force.yaml", sets), intervals=120)
    assert sol.status in (REPLAY_MISMATCH, FRAGILE), sol.status


def test_mesh_check_compares_controls():
    """A first-interval impulse that doubles with refinement is caught by the control test."""
    sol = solve_ocp(load_ocp_problem(OCP / "exploit_plug.yaml",
                                     ["ocp.solver.tolerances.mesh_objective_rel=1"]))
    assert sol.mesh["controls"]["wall"]["relative"] > 0.05
    assert sol.status in (REPLAY_MISMATCH, FRAGILE, MESH_UNCONVERGED)


def test_a_terminal_term_registered_in_one_place_reaches_schema_summary_and_sweep():
    term = ObjectiveTerm("kinetic_energy_end", "J", "½ Mc Vc(t_close)²",
                         terminal=lambda end, start: 0.5 * end.p.Mc * end.Vc * end.Vc)
    register_objective_term(term)
    try:
        problem = load_ocp_problem(OCP / "min_energy_shove.yaml",
                                   [*NO_MESH, "ocp.objective.kinetic_energy_end=0.01",
                                    "ocp.transcription.intervals=40"])
        assert problem.ocp.objective.weight("kinetic_energy_end") == 0.01  # the schema
        sol = solve_ocp(problem, checks=False)
        end = sol.end_state()
        value = sol.summary()["terms"]["kinetic_energy_end_J"]  # the summary
        assert value == pytest.approx(0.5 * 50000 * end["Vc"] ** 2, rel=1e-9)
        assert "kinetic_energy_end_J" in ocp_outputs()  # a sweep output
        assert sol.output_values()["kinetic_energy_end_J"] == value
    finally:
        OBJECTIVE_TERMS.pop("kinetic_energy_end")
    with pytest.raises(Exception, match="kinetic_energy_end"):
        load_ocp_problem(OCP / "min_energy_shove.yaml", ["ocp.objective.kinetic_energy_end=1"])


def test_reacceleration_work_and_terminal_speed():
    """½ Mc (Vc(0)² − Vc(t_close)²)/η is charged, and Vc(t_close) ≥ 1.6 m/s holds."""
    problem = load_ocp_problem(OCP / "min_energy_shove.yaml", [
        *NO_MESH, "ocp.objective.reacceleration_work=1", "ocp.objective.propulsive_efficiency=0.5",
        "ocp.constraints.terminal_speed={enabled: true, relation: at_least, value_m_s: 1.6}"])
    sol = solve_ocp(problem)
    assert sol.status == "converged", sol.check_failure
    end = sol.end_state()
    assert end["Vc"] >= 1.6 - 1e-6
    expected = 0.5 * 50000 * (3.0 ** 2 - end["Vc"] ** 2) / 0.5
    assert sol.summary()["terms"]["reacceleration_work_J"] == pytest.approx(expected, rel=1e-9)


def test_reported_values_are_projected_onto_their_bounds():
    sol = solve_ocp(load_ocp_problem(OCP / "min_energy_shove.yaml", NO_MESH), checks=False)
    assert np.all(sol.table["T_plus_Fext_N"] >= 0.0)
    assert np.all(sol.table["wall_control"] >= 0.0)
    assert sol.terms["thrust_work"] >= 0.0


def test_warm_start_samples_the_interval_that_holds_each_midpoint():
    """A saved solution's rows carry their interval's control; a doubled mesh must keep it."""
    t = np.array([0.0, 0.155, 0.645, 1.0, 1.155, 1.645, 2.0])  # Radau nodes of 2 intervals
    u = np.array([5.0, 5.0, 5.0, 7.0, 7.0, 7.0, 7.0])
    series = {k: np.zeros(t.size) for k in ("Vc", "Vw", "L", "Mw", "F_BC")}
    g = Guess(t, {**series, "thrust": u, "wall": u}, phase=np.full(t.size, 2))
    mids = np.array([0.25, 0.75, 1.25, 1.75])  # the doubled mesh
    np.testing.assert_array_equal(g.control("wall", Mesh("opening", 0, 2, 4), mids),
                                  [5.0, 5.0, 7.0, 7.0])


def test_max_fill_is_said_to_be_implied_not_imposed_twice():
    sol = solve_ocp(load_ocp_problem(OCP / "min_energy_shove.yaml",
                                     [*NO_MESH, "ocp.transcription.intervals=40"]), checks=False)
    assert "max_fill" in sol.summary()["constraints_not_imposed"]
    assert not any(v["constraint"].startswith("max_fill") for v in sol.violations)


def test_the_reflux_example_changes_the_optimum():
    """``reflux.enabled=true`` alone binds (its default ratio is 0.5, not 0)."""
    base = solve_ocp(load_ocp_problem(OCP / "min_energy_shove.yaml", NO_MESH), checks=False)
    rf = solve_ocp(load_ocp_problem(OCP / "min_energy_shove.yaml",
                                    [*NO_MESH, "ocp.constraints.reflux.enabled=true"]),
                   checks=False)
    assert rf.end_state()["Vw"] >= 0.5 * rf.end_state()["Vc"] - 1e-6
    assert rf.objective_J > base.objective_J * 1.05


@pytest.mark.parametrize("whale", [MINKE, HUMPBACK, BLUE],
                         ids=["minke_8m", "humpback_13m", "blue_24m"])
def test_other_whales_converge_with_their_replay_confirmed(whale):
    problem = load_ocp_problem(OCP / "min_energy_shove.yaml", [*NO_MESH, *whale])
    assert problem.ocp.compare_runs == [] or "humpback" not in str(whale)
    sol = solve_ocp(problem)
    L_fill = float(sol.transcription.base.L_fill)
    assert sol.guess_source.startswith("simulation of this whale")
    # Not converged unless the simulator confirms it.
    assert sol.status == "converged", sol.check_failure
    assert sol.replay["ok"] and abs(sol.replay["L_end_m"] - L_fill) <= 0.05


def test_gain_bounds_follow_the_whales_mouth_clock():
    """κ ∈ [0, 1] s⁻² is the fin whale's; a whale whose mouth closes r times later gets
    [0, r⁻²] (κ = k_S/τ², τ a time). The geometric minke closes 0.4 times later: × 6.25."""
    fin = wall_bounds(load_ocp_problem(OCP / "min_energy_shove.yaml"))
    assert fin.scale == 1.0 and fin.control.bounds.opening == [0.0, 1.0]
    minke = load_ocp_problem(OCP / "min_energy_shove.yaml", MINKE)
    limits = wall_bounds(minke)
    r = float(minke.to_parameters().t_close) / limits.t_close_ref_s
    assert r == pytest.approx(0.4, rel=1e-6)
    assert limits.control.bounds.closing[1] == pytest.approx(6.25, rel=1e-5)
    # The rate of a rate-limited gain scales with r^(p - 1) = r^-3.
    rated = load_ocp_problem(OCP / "min_energy_shove.yaml",
                             [*MINKE, "ocp.controls.wall.rate_limit=2.0"])
    assert wall_bounds(rated).control.rate_limit == pytest.approx(2.0 / 0.4**3, rel=1e-5)


def test_a_force_bound_is_not_rescaled(capsys):
    """A force in N has no time-similarity rule: a reference on it is bad input, one line."""
    code = main(["validate", str(OCP / "min_energy_force.yaml"), "--set",
                 "ocp.controls.wall.bounds_reference=potvin2009"])
    err = capsys.readouterr().err
    assert code == 2 and "ocp.controls.wall.bounds_reference" in err and "force" in err, err
    assert len(err.strip().splitlines()) == 1
    code = main(["validate", str(OCP / "min_energy_shove.yaml"), "--set",
                 "ocp.controls.wall.bounds_reference=no_such_whale"])
    err = capsys.readouterr().err
    assert code == 2 and "no_such_whale" in err and len(err.strip().splitlines()) == 1, err


def test_a_minke_without_rescaled_bounds_names_the_fill(capsys, tmp_path):
    """With the fin whale's κ ≤ 1 s⁻² as written, the minke's 2.35 s lunge cannot fill 3.2 m:
    exit 3, and the elastic re-solve names the fill; rescaled, the same whale converges."""
    code = main(["solve", str(OCP / "min_energy_shove.yaml"), "--out", str(tmp_path / "m"),
                 "--no-figures", "--set", "ocp.controls.wall.bounds_reference=null",
                 *[a for s in MINKE for a in ("--set", s)]])  # fmt: skip
    summary = json.loads((tmp_path / "m" / "summary.json").read_text())
    assert code == EXIT_NOT_CONVERGED, capsys.readouterr().err
    assert summary["most_violated_constraint"]["constraint"].startswith("fill")
    assert summary["wall_control_limits"]["scale"] == 1.0


def test_a_species_preset_minke_converges(tmp_path):
    problem = load_ocp_problem(OCP / "min_energy_shove.yaml",
                               [*NO_MESH, "whale.species=minke", "whale.length_m=8.5"])
    sol = solve_ocp(problem)
    assert sol.status == "converged", sol.check_failure
    limits = sol.summary()["wall_control_limits"]
    tau = problem.mouth.time_scale  # the minke's mouth clock against the paper's polynomial
    assert limits["scale"] == pytest.approx(tau**-2, rel=1e-9)
    assert abs(sol.replay["L_end_m"] - float(sol.transcription.base.L_fill)) <= 0.05


def test_readme_registry_tables_are_generated():
    """The docs' objective-term and constraint tables are the registries' own."""
    from lunge_ocp.ocp.terms import registry_markdown

    readme = (ROOT / "docs" / "capabilities" / "optimal-lunges.md").read_text(encoding="utf-8")
    block = readme.split("<!-- ocp-terms:start -->\n")[1].split("\n<!-- ocp-terms:end -->")[0]
    assert block == registry_markdown()


def test_bench_finds_the_shipped_problems_from_any_folder(tmp_path, monkeypatch, capsys):
    """``lunge-ocp bench`` run outside the repository still times the OCPs, the Sobol study and
    the tag fits (two lunges here: the 112 are timed by the command itself)."""
    monkeypatch.chdir(tmp_path)
    # The members that read the shipped problems (start-up and the forward runs time the
    # CLI itself); one round of each side-by-side measurement.
    assert main(["bench", "--intervals", "40", "--compact", "--fits-lunges", "2",
                 "--only", "ocp", "sobol", "fits", "--rounds", "1"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["fits"]["lunges"] == 2 and report["fits"]["converged"] == 2
    assert {r["problem"] for r in report["ocp"]} == {"min_energy_shove", "min_energy_force"}
    assert all(r["status"] == "converged" for r in report["ocp"])
    assert report["sobol"] and report["sobol"][0]["runs"] > 0
    assert report["end_to_end"]["exit_status"] == 0
    assert report["end_to_end"]["simulate_exit_status"] == 0


def test_comparison_runs_are_simulated_on_the_problems_own_whale():
    """compare_runs bring their controls, never their (fin) whale."""
    from lunge_ocp.ocp.optimum_figures import simulate_runs

    problem = load_ocp_problem(OCP / "min_energy_shove.yaml", HUMPBACK)
    runs = simulate_runs(problem)
    assert runs, "min_energy_shove names runs 1040 and 1050"
    assert set(runs) == {"run1040 controls", "run1050 controls"}
    for res in runs.values():
        assert float(res.params.Mc) == 25000.0
        assert float(res.params.L_fill) == pytest.approx(8.0 * 13 / 20)


def test_a_minke_free_force_lunge_is_confirmed():
    """The free-force problem for an 8 m, 6 t whale (its buffer 32 kg, s³ × 500 kg).

    Its pouch holds less than the 500 kg M_min for most of the opening, so the
    (Mw/500 kg)³ law decides the force there; with the old formulation (a piecewise-
    constant force on a few kilograms of water) this whale was ``fragile``.
    """
    problem = load_ocp_problem(OCP / "min_energy_force.yaml", [*NO_MESH, *MINKE])
    sol = solve_ocp(problem)
    assert sol.guess_source.startswith("simulation of this whale")
    assert sol.status == "converged", sol.check_failure
    assert sol.replay["ok"] and sol.robustness["ok"]
    assert abs(sol.replay["L_end_m"] - 8.0 * 8.0 / 20.0) <= 0.05  # its fill length, 3.2 m


def test_the_committed_mesh_study_converges_on_graded_meshes_only():
    """The free-force mesh study of ``results/ocp/report.json``: every graded mesh converged,
    the equal-interval one not (the optimal-lunges page quotes it from there, generated by
    ``docs/update_tables.py``; ``tests/test_docs.py`` fails when the page is out of date)."""
    rep = json.loads((ROOT / "results" / "ocp" / "report.json").read_text())
    statuses = {r["name"]: r["status"] for r in rep["force_mesh_study"]}
    assert statuses[EQUAL_MESH_ROW] == MESH_UNCONVERGED
    assert len(statuses) == 7
    assert all(s == "converged" for k, s in statuses.items() if k != EQUAL_MESH_ROW)
    page = (ROOT / "docs" / "capabilities" / "optimal-lunges.md").read_text(encoding="utf-8")
    assert "<!-- ocp-findings:start -->" in page


KAPPA_4 = ["ocp.controls.wall.bounds.opening=[0.0, 4.0]",
           "ocp.controls.wall.bounds.closing=[0.0, 4.0]"]


def test_the_replay_gate_judges_the_optimum_not_the_replays_own_error():
    """With κ ≤ 4 s⁻² the 1 ms replay misses L(t_close) by about the 0.05 m tolerance, all
    of it its own first-order error (replays at 0.5 and 0.1 ms halve and tenth it): the
    verdict on the extrapolated replay is ``converged``, and the extrapolation agrees with
    an independent replay at dt/10 within that replay's own error (a tenth of dt's)."""
    sol = solve_ocp(load_ocp_problem(OCP / "min_energy_shove.yaml", KAPPA_4))
    rep = sol.replay
    tol = sol.problem.ocp.solver.tolerances.replay_L_m
    assert sol.status in SUCCESS, sol.check_failure
    assert rep["ok"] and rep["verdict_on"] == "extrapolated replay"
    assert abs(rep["L_end_difference_m"]) > 0.8 * tol  # the old gate's measure
    own = rep["L_end_replay_error_m"]
    assert own == pytest.approx(rep["L_end_difference_m"] - rep["L_end_difference_extrapolated_m"],
                                abs=1e-12)
    dt = rep["dt_s"]
    L_fine = float(Replayer(sol).run(dt / 10)["L"][-1])
    assert abs(L_fine - rep["L_end_extrapolated_m"]) < 0.2 * abs(own)
    assert abs(rep["L_end_difference_extrapolated_m"]) < 0.2 * tol
    assert rep["replay_error"]["L"]["replay_dt_error"] > 0.5 * tol


def test_the_plug_stays_refused_on_the_extrapolated_replay():
    """The plug's mismatch is the optimum's, not the replay's: the extrapolated replay
    still over-fills (the gate's verdict, not the robustness gate, refuses it)."""
    sol = solve_ocp(load_ocp_problem(OCP / "exploit_plug.yaml", NO_MESH))
    assert sol.status == REPLAY_MISMATCH
    rep = sol.replay
    assert not rep["ok"] and rep["L_end_extrapolated_m"] - 8.0 > 1.0
    # ... by far more than the replay's own error and than the tolerance.
    assert abs(rep["L_end_difference_extrapolated_m"]) > 3 * abs(rep["L_end_replay_error_m"])
    assert abs(rep["L_end_difference_extrapolated_m"]) > 20 * rep["differences"]["L"]["tolerance"]


def test_mesh_check_names_each_controls_integral_unit():
    """The mesh check's reason states a control's change in its integral's unit: N·s for
    thrust and a wall force, s⁻¹ for a shove gain (s⁻²), not a placeholder."""
    from lunge_ocp.ocp.solve import control_integral_unit

    shove = load_ocp_problem(OCP / "min_energy_shove.yaml")
    force = load_ocp_problem(OCP / "min_energy_force.yaml")
    assert shove.ocp.controls.wall.parametrisation == "shove_half_circle"
    assert force.ocp.controls.wall.parametrisation == "force"
    assert control_integral_unit(shove, "thrust") == "N·s"
    assert control_integral_unit(shove, "wall") == "s^-1"
    assert control_integral_unit(force, "wall") == "N·s"


def _mesh_numbers(mesh: dict) -> dict:
    """The mesh check's result with every nested mapping flattened (exact comparison)."""
    out = {}
    for key, value in mesh.items():
        if isinstance(value, dict):
            out.update({f"{key}.{k}": v for k, v in _mesh_numbers(value).items()})
        else:
            out[key] = value
    return out


@pytest.mark.slow
def test_the_mesh_check_built_ahead_gives_the_serial_numbers(monkeypatch):
    """``solve`` builds the mesh check's NLP in a forked process while it solves
    (``parallel=True``): the fine solve starts from the optimum as a session value, so
    every number of the check equals the serial check's, bit for bit.  A child that fails
    (here: at once) leaves the check to build the fine NLP itself, with the same numbers."""
    from lunge_ocp.ocp import fine_mesh

    if not fine_mesh.can_fork():
        pytest.skip("cannot fork here (not Linux, or one core)")
    problem = load_ocp_problem(OCP / "min_energy_shove.yaml")
    serial = _mesh_numbers(solve_ocp(problem).mesh)
    assert _mesh_numbers(solve_ocp(problem, parallel=True).mesh) == serial
    seen = []
    real = fine_mesh.FineMeshInAdvance.result

    def watched(self, start):
        out = real(self, start)
        seen.append((out is not None, self.failure))
        return out

    monkeypatch.setattr(fine_mesh.FineMeshInAdvance, "result", watched)
    assert _mesh_numbers(solve_ocp(problem, parallel=True).mesh) == serial
    assert seen == [(True, None)]  # the child's fine solve was the one used

    def broken(conn, *args):
        conn.send(("error", "RuntimeError: broken on purpose"))
        conn.close()

    seen.clear()
    monkeypatch.setattr(fine_mesh, "_child", broken)
    assert _mesh_numbers(solve_ocp(problem, parallel=True).mesh) == serial
    assert seen == [(False, "RuntimeError: broken on purpose")]


def test_the_shove_optimum_is_bang_bang_and_the_free_force_is_not():
    """The report calls the shove gain's optimum bang–bang and says on how much of the lunge
    it sits on a bound: the gain enters the Hamiltonian linearly (no singular arc here), so
    the optimum is on a bound but for the interval where it switches; the rate-limited free
    force is a smooth push, which the same measure does not call bang–bang."""
    from lunge_ocp.commands.ocp_report import _on_bounds_share

    shove = solve_ocp(load_ocp_problem(OCP / "min_energy_shove.yaml"), checks=False)
    force = solve_ocp(load_ocp_problem(OCP / "min_energy_force.yaml"), checks=False)
    assert _on_bounds_share(shove) >= 0.95
    assert _on_bounds_share(force) < 0.8
