"""Species presets from body length, and the mouth's time scale."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from lunge_ocp.commands.cli import main
from lunge_ocp.forward.api import simulate
from lunge_ocp.inputs.problem import ProblemError, load_problem
from lunge_ocp.inputs.species import ALLOMETRY_SETS, SPECIES
from lunge_ocp.physics.morphology import polyval_ascending

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "problems" / "potvin2009"
PRESETS = ROOT / "problems" / "species"
KR = ALLOMETRY_SETS["kahane_rapport2018"]


@pytest.mark.parametrize("species", SPECIES)
def test_each_preset_resolves_to_finite_in_range_inputs(species):
    lo, hi = KR.species[species].length_range_m
    assert 4.0 <= lo < hi <= 30.0
    for length in np.linspace(lo, hi, 5):
        p = load_problem(PRESETS / f"{species}.yaml", [f"whale.length_m={float(length)!r}"])
        params = p.to_parameters()
        for name in BLFM_INPUTS:
            v = float(getattr(params, name))
            assert math.isfinite(v) and v > 0, (species, length, name, v)
        # In the ranges of the schema (validation passed) and physically ordered:
        assert 0 < params.L_fill < length and 0 < params.jaw_length < length / 2
        assert 0.3 < params.t_close < 15.0 and 0 < params.A_max < 60
        # Mass from the allometry itself (the direct rule), to rounding.
        assert params.Mc == pytest.approx(KR.species[species].body_mass_kg(length), rel=1e-12)


BLFM_INPUTS = ("Mc", "frontal_area", "skull_width", "jaw_length", "L_fill", "mouth_time_scale",
               "thrust_opening")


def test_fin_preset_at_20_m_differs_from_the_paper_only_where_the_allometry_does():
    paper = load_problem(PAPER / "base.yaml")
    fin = load_problem(PRESETS / "fin.yaml")
    assert fin.whale.length_m == 20.0 and fin.whale.species == "fin"
    # Where the allometry speaks: 45.7 t, a 3.92 m mandible, 11.2 m of ventral grooves.
    assert fin.whale.mass_kg == pytest.approx(45716, abs=1) and paper.whale.mass_kg == 50000
    assert fin.whale.jaw_length_m == pytest.approx(3.923, abs=1e-3)
    assert fin.whale.fill_length_m == pytest.approx(11.185 - 3.923, abs=2e-3)
    # The measured bizygomatic width: 2.154 m where the paper gives 2.2 m.
    assert fin.whale.skull_width_m == pytest.approx(2.154, abs=1e-3)
    # Everything scaled from the paper's whale by an allometric ratio is the paper's, exactly.
    assert fin.whale.frontal_area_m2 == paper.whale.frontal_area_m2
    assert fin.mouth.area_polynomial_m2 == paper.mouth.area_polynomial_m2
    assert fin.thrust == paper.thrust and fin.drag == paper.drag
    # ... and the mouth closes after the measured fin-whale median (3.0 s at 18.5 m, scaled by
    # L^0.897, the fit through the four species' medians), where the paper's polynomial as
    # written closes after 5.87 s.
    assert paper.mouth.time_scale == 1.0
    t_close = fin.to_parameters().t_close
    assert t_close == pytest.approx(3.0 * (20 / 18.5) ** 0.89696, rel=1e-5)
    assert fin.thrust == paper.thrust and fin.drag == paper.drag


def test_paper_runs_are_unchanged_by_their_species_tag():
    """base.yaml names its species and length and gives every field: nothing is derived."""
    p = load_problem(PAPER / "run1040.yaml")
    derived = p.whale.derived
    assert {k for k, v in derived.items() if v.formula != "given explicitly"} == {
        "engulfment_capacity_kg", "length_check"}
    assert (p.whale.mass_kg, p.whale.fill_length_m, p.mouth.time_scale) == (50000, 8.0, 1.0)
    s = simulate(p).summary()
    assert s["L_end_m"] == pytest.approx(7.63, abs=0.1)  # the paper's run 1040 fills ~8 m


def test_explicit_field_beats_the_derived_one():
    p = load_problem(PRESETS / "humpback.yaml", ["whale.mass_kg=30000", "mouth.time_scale=0.8"])
    assert p.whale.mass_kg == 30000 and p.mouth.time_scale == 0.8
    assert p.whale.derived["whale.mass_kg"].formula == "given explicitly"
    q = load_problem(PRESETS / "humpback.yaml")
    assert q.whale.mass_kg == pytest.approx(KR.species["humpback"].body_mass_kg(13.0))
    assert q.whale.frontal_area_m2 == p.whale.frontal_area_m2  # the rest still derived


def test_set_species_on_a_paper_run_derives_the_inherited_whale():
    p = load_problem(PAPER / "run1040.yaml", ["whale.species=minke", "whale.length_m=8.5"])
    assert p.whale.mass_kg == pytest.approx(KR.species["minke"].body_mass_kg(8.5))
    assert p.wall_force.law == "shove_half_circle"  # the run's own choices stay
    assert p.mouth.time_scale < 0.6  # a minke's mouth opens and closes faster


def test_length_outside_the_species_range_is_one_line_exit_2(capsys):
    code = main(["validate", str(PRESETS / "minke.yaml"), "--set", "whale.length_m=20"])
    err = capsys.readouterr().err.strip()
    lo, hi = KR.species["minke"].length_range_m
    assert code == 2 and "\n" not in err and "whale.length_m = 20" in err
    assert f"{lo:g}-{hi:g} m" in err and "minke.yaml" in err
    with pytest.raises(ProblemError, match="whale.species"):
        load_problem(PRESETS / "minke.yaml", ["whale.species=orca"])


def test_summary_records_derivations_and_the_capacity_check():
    res = simulate(load_problem(PRESETS / "humpback.yaml"))
    s = res.summary()
    d = s["problem"]["whale"]["derived"]
    assert "10^1.8535" in d["whale.mass_kg"]["formula"]
    assert "Kahane-Rapport" in d["whale.mass_kg"]["source"]
    cap = s["engulfment_capacity"]
    assert cap["capacity_kg"] == pytest.approx(KR.species["humpback"].engulfment_capacity_kg(13))
    assert cap["Mw_kg"] == pytest.approx(float(np.max(res.series["Mw"])))


def test_validate_explain_lists_formula_and_source(capsys):
    assert main(["validate", str(PRESETS / "blue.yaml"), "--explain"]) == 0
    out = capsys.readouterr().out
    assert "whale.frontal_area_m2" in out and "mouth.time_scale" in out and "source:" in out


# --------------------------------------------------------------------------
# mouth.time_scale
# --------------------------------------------------------------------------


def test_time_scale_one_reproduces_the_paper_polynomial_exactly():
    p = load_problem(PAPER / "run1040.yaml").to_parameters()
    coeffs = load_problem(PAPER / "base.yaml").mouth.area_polynomial_m2
    t = np.linspace(0.0, p.t_close, 997)
    assert np.array_equal(p.area(t), np.maximum(polyval_ascending(coeffs, t), 0.0))
    a = simulate(load_problem(PAPER / "run1040.yaml"))
    b = simulate(load_problem(PAPER / "run1040.yaml", ["mouth.time_scale=1"]))
    assert all(np.array_equal(a.series[k], b.series[k]) for k in a.series)


def test_time_scale_stretches_the_mouth_clock():
    p1 = load_problem(PAPER / "run1040.yaml").to_parameters()
    p2 = load_problem(PAPER / "run1040.yaml", ["mouth.time_scale=1.5", "numerics.dt_s=0.01"])
    q = p2.to_parameters()
    assert q.t_close == pytest.approx(1.5 * p1.t_close) and q.t_max == pytest.approx(1.5 * p1.t_max)
    t = np.linspace(0, p1.t_close, 50)
    assert np.allclose(q.area(1.5 * t), p1.area(t), rtol=0, atol=1e-12)
    s = simulate(p2).summary()
    assert s["mouth"]["t_close_s"] == pytest.approx(1.5 * p1.t_close)


def test_time_scale_derivative_agrees_with_central_differences():
    from lunge_ocp.sweep.sensitivity import finite_differences, local_sensitivity

    problem = load_problem(PAPER / "run1040.yaml", ["mouth.time_scale=1.1"])
    ad = local_sensitivity(problem)["derivatives"]
    fd = finite_differences(problem)
    for out in ("L_end_m", "Mw_end_kg", "work_total_J", "Vc_end_m_s"):
        a, f = ad[out]["mouth.time_scale"], fd[out]["mouth.time_scale"]
        assert abs(a) > 0 and a == pytest.approx(f, rel=1e-4, abs=1e-6 * max(1.0, abs(f))), out


def test_compiled_batch_varies_time_scale_per_run():
    from lunge_ocp.engine.batch import compiled_available, simulate_batch

    if not compiled_available():
        pytest.skip("no C compiler")
    problem = load_problem(PAPER / "run1040.yaml")
    base = problem.to_parameters()
    taus = np.array([0.7, 1.0, 1.3, 1.0])
    c = simulate_batch(base, {"mouth_time_scale": taus}, 0.01, backend="compiled")
    n = simulate_batch(base, {"mouth_time_scale": taus}, 0.01, backend="numpy")
    shared = simulate_batch(base, {}, 0.01, n=2, backend="compiled")
    for k in ("L_end_m", "t_end_s", "work_total_J"):
        assert np.allclose(c[k], n[k], rtol=1e-11, atol=1e-9), k
        assert c[k][1] == pytest.approx(shared[k][0], rel=1e-12)
    single = simulate(load_problem(PAPER / "run1040.yaml", ["mouth.time_scale=1.3"])).summary()
    assert c["t_end_s"][2] == pytest.approx(single["t_end_s"], abs=1e-9)
    assert c["L_end_m"][2] == pytest.approx(single["L_end_m"], rel=1e-10)


def test_figures_say_which_whale_and_only_paper_runs_carry_the_paper_offset():
    from lunge_ocp.forward.run_figures import _time_label
    from lunge_ocp.inputs.species import whale_label

    paper = simulate(load_problem(PAPER / "run1040.yaml"))
    assert "paper's figures: t + 10 s" in _time_label(paper)
    hump = simulate(load_problem(PAPER / "run1040.yaml", ["whale.species=humpback",
                                                          "whale.length_m=13"]))
    assert "paper" not in _time_label(hump)
    label = whale_label(hump.problem)
    assert label.startswith("humpback whale, 13 m, 28.6 t") and "--set whale.length_m=13" in label
    preset = simulate(load_problem(PRESETS / "minke.yaml"))
    assert "paper" not in _time_label(preset) and whale_label(preset.problem).startswith(
        "minke whale, 8.5 m")


def test_a_length_sweep_derives_each_row_s_whale_through_the_normal_sweep_path(tmp_path):
    from lunge_ocp.sweep.design import load_sweep
    from lunge_ocp.sweep.runner import read_results, run_sweep

    sweep = ROOT / "problems" / "sweeps" / "species_scaling.yaml"
    plan = load_sweep(sweep, ["sweep.set=[whale.species=humpback, whale.length_m=13.0]"])
    run_sweep(plan, tmp_path / "s", executor="serial", progress=False, figures=False)
    data = read_results(tmp_path / "s" / "results.csv")
    lengths = np.asarray(data["whale.length_m"], float)
    mw = np.asarray(data["Mw_max_kg"], float)
    lo, hi = KR.species["humpback"].length_range_m  # weaned young to the largest adults
    inside = (lengths >= lo) & (lengths <= hi)  # rows outside fail with the reason
    assert np.all(np.isfinite(mw[inside])) and np.all(np.isnan(mw[~inside]))
    for L, m in list(zip(lengths[inside], mw[inside]))[::3]:
        one = simulate(load_problem(PRESETS / "humpback.yaml", [f"whale.length_m={float(L)!r}"]))
        assert m == pytest.approx(one.summary()["Mw_max_kg"], rel=1e-12)


def test_an_ocp_problem_runs_for_another_species(tmp_path):
    out = tmp_path / "shove"
    code = main(["solve", str(ROOT / "problems" / "ocp" / "min_energy_shove.yaml"),
                 "--set", "whale.species=humpback", "--set", "whale.length_m=13",
                 "--out", str(out), "--no-figures"])
    s = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    fill = s["ocp_problem"]["whale"]["fill_length_m"]
    assert code == 0 and s["status"] == "converged"
    assert fill == pytest.approx(KR.species["humpback"].ventral_groove_m(13)
                                 - KR.species["humpback"].mandible_m(13))
    assert s["L_end_m"] == pytest.approx(fill, abs=1e-6)


@pytest.mark.parametrize("name", sorted(p.stem for p in (ROOT / "problems" / "ocp").glob("*.yaml")))
def test_every_ocp_problem_runs_for_another_species(name, tmp_path, capsys):
    """Each optimal-control file takes ``--set whale.species=… --set whale.length_m=…``: it
    solves (exit 0, or 3 with its status) on the derived whale, never rejects the input."""
    out = tmp_path / name
    code = main(["solve", str(ROOT / "problems" / "ocp" / f"{name}.yaml"), "--set",
                 "whale.species=minke", "--set", "whale.length_m=8.5", "--intervals", "30",
                 "--no-checks", "--no-figures", "--out", str(out)])  # fmt: skip
    err = capsys.readouterr().err
    assert code in (0, 3), err
    s = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    whale = s["ocp_problem"]["whale"]
    assert (whale["species"], whale["length_m"]) == ("minke", 8.5)
    assert whale["mass_kg"] == pytest.approx(KR.species["minke"].body_mass_kg(8.5), rel=1e-12)


# --------------------------------------------------------------------------
# Each species from its own measurements
# --------------------------------------------------------------------------


def test_humpback_skull_width_is_the_measured_bizygomatic_allometry():
    """13 m humpback: 2.16 m measured (KR2018: 10^-0.69221 · 13^0.92087); the old rule,
    the fin whale's 2.2 m scaled by mandible length, gave 1.62 m (25 % short)."""
    p = load_problem(PRESETS / "humpback.yaml")
    measured = 10**-0.69221 * 13.0**0.92087
    assert measured == pytest.approx(2.156, abs=1e-3)
    assert p.whale.skull_width_m == pytest.approx(measured, rel=0.10)
    assert p.whale.skull_width_m == pytest.approx(measured, rel=1e-12)
    assert "measured" in p.whale.derived["whale.skull_width_m"].source


@pytest.mark.parametrize("species", SPECIES)
def test_lengths_at_the_edges_of_each_species_range(species, capsys):
    """Accepted from weaned young to the largest adults, refused just outside (one line)."""
    lo, hi = KR.species[species].length_range_m
    for length in (lo, hi):
        p = load_problem(PRESETS / f"{species}.yaml", [f"whale.length_m={length!r}"])
        assert p.whale.length_m == length
    for length in (round(lo - 0.1, 3), round(hi + 0.1, 3)):
        code = main(["validate", str(PRESETS / f"{species}.yaml"), "--set",
                     f"whale.length_m={length!r}"])
        err = capsys.readouterr().err.strip()
        # One line naming the file, the field, the value and the range expected.
        assert code == 2 and "\n" not in err and f"{species}.yaml: " in err
        assert f"whale.length_m = {length!r}" in err and f"{lo:g}-{hi:g} m" in err


def test_a_76_m_minke_lives_and_an_8_m_blue_whale_does_not(capsys):
    # Adult common minke whales are 7-8 m; an 8 m blue whale is a newborn calf (born at
    # 7-8 m), still half the length at which blue whales are weaned (about 16 m).
    minke = load_problem(PRESETS / "minke.yaml", ["whale.length_m=7.6"])
    assert minke.whale.mass_kg == pytest.approx(KR.species["minke"].body_mass_kg(7.6))
    code = main(["validate", str(PRESETS / "blue.yaml"), "--set", "whale.length_m=8"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err and "blue whales live, 16-29.9 m" in err


def _cites(number: float, text: str) -> bool:
    """``number`` (as ``%g``) stands in ``text`` as a number of its own (not inside 116)."""
    return re.search(rf"(?<![\d.]){re.escape(f'{number:g}')}(?![\d]|\.\d)", text) is not None


@pytest.mark.parametrize("species", SPECIES)
def test_each_end_of_a_range_is_the_number_its_source_gives_or_an_assumption(species):
    """A range end edited without its source (or a source without its number) fails here."""
    sp = KR.species[species]
    for end, source in zip(sp.length_range_m, sp.length_sources):
        assert _cites(end, source) or source.startswith("ASSUMPTION"), (species, end, source)
        # A cited end names where it comes from: a year, or a page's title in quotes.
        assert re.search(r"(19|20)\d\d|'[^']+'", source), (species, source)
    lo, hi = sp.length_range_m
    assert sp.length_source.startswith(f"lower end {lo:g} m: ")
    assert f"; upper end {hi:g} m: " in sp.length_source


def test_mouth_open_exponent_is_the_fit_through_the_species_medians():
    """Not the pooled filter-time exponent 1.79: the four medians (4.4 s at 22.5 m, 3.0 at
    18.5, 1.7 at 11.4, 1.8 at 8.1) give L^0.897 by least squares in log-log."""
    assert KR.time_exponent == pytest.approx(0.897, abs=0.001)
    L = np.log10([22.5, 18.5, 11.4, 8.1])
    D = np.log10([4.4, 3.0, 1.7, 1.8])
    assert KR.time_exponent == pytest.approx(np.polyfit(L, D, 1)[0], rel=1e-12)
    assert "1.79" not in KR.time_source
    hump = load_problem(PRESETS / "humpback.yaml").to_parameters()
    assert hump.t_close == pytest.approx(1.7 * (13 / 11.4) ** KR.time_exponent, rel=1e-9)


@pytest.mark.parametrize("species", ["brydes", "sei"])
def test_species_without_a_mouth_measurement_say_they_borrow(species):
    p = load_problem(PRESETS / f"{species}.yaml")
    d = p.whale.derived["mouth.time_scale"]
    assert "BORROWED" in d.formula and "BORROWED" in d.source
    fit = KR.time_fit
    assert p.to_parameters().t_close == pytest.approx(fit(p.whale.length_m), rel=1e-9)
    # ... while its skull width is its own measurement.
    sp = KR.species[species]
    assert p.whale.skull_width_m == pytest.approx(sp.bizygomatic_m(p.whale.length_m))


def test_ocp_thrust_bound_and_buffer_scale_with_the_whale():
    """The 20 kN thrust bound scales with the frontal area (like the thrust), the 500 kg
    buffer and the wall-mass threshold with the engulfment capacity: not the fin whale's."""
    from lunge_ocp.ocp.declaration import load_ocp_problem

    ocp = ROOT / "problems" / "ocp"
    sets = ["whale.species=humpback", "whale.length_m=13"]
    hump = load_ocp_problem(ocp / "min_energy_force.yaml", sets)
    fin = load_ocp_problem(ocp / "min_energy_force.yaml")
    cap = (KR.species["humpback"].engulfment_capacity_kg(13)
           / KR.species["fin"].engulfment_capacity_kg(20))
    assert hump.initial.buffer_mass_kg == pytest.approx(500 * cap, rel=1e-12)
    assert hump.ocp.constraints.wall_mass.kg == pytest.approx(500 * cap, rel=1e-12)
    area = hump.whale.frontal_area_m2 / fin.whale.frontal_area_m2
    assert hump.ocp.controls.thrust.bounds_N.opening[1] == pytest.approx(20000 * area)
    # The replay resolves the humpback's faster mouth with proportionally shorter steps.
    t_close = hump.to_parameters().t_close
    assert hump.ocp.solver.replay_dt_s == pytest.approx(0.0005 * t_close / 5.8712, rel=1e-4)
    assert fin.initial.buffer_mass_kg == 500  # the paper's whale keeps its file's values
    given = load_ocp_problem(ocp / "min_energy_force.yaml", [*sets, "initial.buffer_mass_kg=300"])
    assert given.initial.buffer_mass_kg == 300


def test_length_check_is_in_the_summary_and_first_in_explain(capsys):
    s = simulate(load_problem(PRESETS / "minke.yaml")).summary()
    entry = s["problem"]["whale"]["derived"]["length_check"]
    lo, hi = KR.species["minke"].length_range_m
    assert f"minke whales live at {lo:g}-{hi:g} m" in entry["formula"]
    assert entry["source"] == KR.species["minke"].length_source
    assert "'Antarctic Minke Whale'" in entry["source"]  # the page of the weaning length
    # No regression has its specimen lengths published: the text says so, and warns of nothing.
    assert all(sp.fitted_range_m is None for sp in KR.species.values())
    assert "not published" in entry["formula"] and "WARNING" not in entry["formula"]
    assert main(["validate", str(PRESETS / "minke.yaml"), "--explain"]) == 0
    out = capsys.readouterr().out
    assert out.index("length_check") < out.index("whale.mass_kg")


@pytest.mark.parametrize("length,warned", [(6.5, False), (7.6, True), (4.6, True)])
def test_a_length_outside_a_fitted_range_is_a_warning_in_summary_and_explain(
        length, warned, monkeypatch, capsys):
    """Were a fitted range entered (say 5-7 m for the minke), a length inside the species'
    range but outside it is accepted with a WARNING, first in ``validate --explain`` and in
    the summary's ``length_check``; a length inside it is not warned about."""
    import dataclasses

    sp = dataclasses.replace(KR.species["minke"], fitted_range_m=(5.0, 7.0))
    monkeypatch.setitem(KR.species, "minke", sp)
    sets = [f"whale.length_m={length!r}"]
    entry = simulate(load_problem(PRESETS / "minke.yaml", sets)).summary()[
        "problem"]["whale"]["derived"]["length_check"]
    assert ("WARNING" in entry["formula"]) is warned
    assert ("outside the lengths the regressions were fitted on (5-7 m)" in entry["formula"]) \
        is warned
    assert main(["validate", str(PRESETS / "minke.yaml"), "--set", sets[0], "--explain"]) == 0
    out = capsys.readouterr().out
    first = out.split("length_check", 1)[1].split("\n")[1]  # the formula line of the check
    assert ("WARNING" in first) is warned and out.count("WARNING") == int(warned)


@pytest.mark.parametrize("species", SPECIES)
def test_a_borrowed_mouth_open_fit_warns_outside_the_lengths_it_was_fitted_on(species, capsys):
    """Bryde's and sei whales take their mouth-open time from the fit through the measured
    species' medians (8.1-22.5 m); at a length outside those, the summary and ``validate
    --explain`` warn. A species with its own median is never warned about that fit."""
    lo, hi = KR.species[species].length_range_m
    medians = sorted(sp.mouth_open.length_m for sp in KR.species.values() if sp.mouth_open)
    assert KR.time_fit_lengths_m == (medians[0], medians[-1]) == (8.1, 22.5)
    borrows = KR.species[species].mouth_open is None
    for length in (lo, hi, (lo + hi) / 2):
        outside = not medians[0] <= length <= medians[-1]
        sets = [f"whale.length_m={length!r}"]
        formula = simulate(load_problem(PRESETS / f"{species}.yaml", sets)).summary()[
            "problem"]["whale"]["derived"]["length_check"]["formula"]
        warned = "borrowed mouth-open fit" in formula and "WARNING" in formula
        assert warned is (borrows and outside), (species, length, formula)
        assert main(["validate", str(PRESETS / f"{species}.yaml"), "--set", sets[0],
                     "--explain"]) == 0
        first = capsys.readouterr().out.split("length_check", 1)[1].split("\n")[1]
        assert ("WARNING" in first) is warned
    if species in ("brydes", "sei"):  # their ranges reach below the shortest median
        assert borrows and lo < medians[0]


def test_explain_markdown_has_a_row_per_derived_input_beside_the_reference():
    """The species page's table: every derived input (the length check aside) with the
    reference whale's value at the same path."""
    from lunge_ocp.inputs.species import explain_markdown
    from lunge_ocp.ocp.declaration import load_ocp_problem

    path = Path(__file__).resolve().parents[1] / "problems" / "ocp" / "min_energy_shove.yaml"
    derived = load_ocp_problem(path, ["whale.species=fin", "whale.length_m=20"]).resolved()
    table = explain_markdown(derived, load_ocp_problem(path).resolved()).splitlines()
    paths = [k for k in derived["whale"]["derived"] if k != "length_check"]
    assert len(table) == 2 + len(paths)
    mass = next(r for r in table if r.startswith("| `whale.mass_kg` |"))
    assert mass.split(" | ")[2] == "50000"  # the paper's fin whale's mass
