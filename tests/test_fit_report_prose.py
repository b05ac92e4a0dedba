"""The fit report's sentences about the residuals are computed from the folder's files.

Each test reads the committed ``results/tags`` folder (no fitting), changes one file the
way a different fit would, and checks that the sentence follows the numbers: a verdict
typed by hand would not move.
"""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import numpy as np
import pytest

from lunge_ocp.commands.fit_report import (
    END_OF_OPENING_FACTOR,
    END_OF_OPENING_WINDOW_S,
    _t_max_fraction,
    read_fit_folder,
    write_report,
)

ROOT = Path(__file__).resolve().parents[1]
TAGS = ROOT / "results" / "tags"


@pytest.fixture()
def folder(tmp_path: Path) -> Path:
    out = tmp_path / "tags"
    shutil.copytree(TAGS, out)
    return out


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _near_end_of_opening(folder: Path) -> tuple[np.ndarray, list[dict[str, str]]]:
    """Which blfm in-sample residual rows lie within the window of their lunge's end of opening."""
    data = read_fit_folder(folder)
    s = data.summary
    frac = _t_max_fraction(s["template"])
    tau0 = s["template"]["mouth"]["time_scale"]
    t_close = s["fit_window"]["t_close_s"]
    closure = {r["lunge"]: t_close * float(r["time_scale"]) / tau0
               for r in data.fits if r["status"] == "converged"}
    rows = [r for r in _rows(folder / "residuals.csv")
            if (r["model"], r["scheme"]) == ("blfm", "in_sample") and r["lunge"] in closure]
    near = np.array([abs(float(r["t_since_open_s"]) - frac * closure[r["lunge"]])
                     <= END_OF_OPENING_WINDOW_S for r in rows])
    return near, rows


def test_end_of_opening_sentence_states_the_medians_of_the_residuals(folder: Path):
    near, rows = _near_end_of_opening(folder)
    res = np.array([float(r["residual_m_s"]) for r in rows])
    text = write_report(folder).read_text(encoding="utf-8")
    assert (f"the median residual is {np.median(res[near]):+.3f} m/s (median |residual| "
            f"{np.median(np.abs(res[near])):.3f} m/s, {int(near.sum())} samples)") in text
    a_near, a_away = np.median(np.abs(res[near])), np.median(np.abs(res[~near]))
    marked = a_near > END_OF_OPENING_FACTOR * a_away
    assert ("leaves a mark" in text) == marked
    assert ("leaves no mark" in text) == (not marked)


def test_a_kink_at_the_end_of_opening_turns_the_verdict(folder: Path):
    """Residuals made large near each lunge's end of opening: the report says so."""
    near, _ = _near_end_of_opening(folder)
    path = folder / "residuals.csv"
    all_rows = _rows(path)
    k = 0
    for r in all_rows:
        if (r["model"], r["scheme"]) == ("blfm", "in_sample") and r["lunge"] in {
                x["lunge"] for x in _rows(folder / "fits.csv") if x["status"] == "converged"}:
            if near[k]:
                r["residual_m_s"] = str(float(r["residual_m_s"]) + 0.2)
            k += 1
    with path.open("w", encoding="utf-8", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(all_rows[0]))
        w.writeheader()
        w.writerows(all_rows)
    text = write_report(folder).read_text(encoding="utf-8")
    assert "leaves a mark the tag speed does not share" in text


def test_the_count_of_numbers_per_lunge_is_the_fit_s(folder: Path):
    comp = _rows(folder / "comparison.csv")
    k = next(r["n_params"] for r in comp if (r["model"], r["scheme"]) == ("blfm", "in_sample"))
    text = write_report(folder).read_text(encoding="utf-8")
    assert f"with {k} numbers per lunge" in text


def test_the_time_scale_sentence_follows_the_profile(folder: Path, monkeypatch):
    """The report's sentence on τ quotes the profile's rows: its least and largest median
    RMS, the row at the template's τ and the rows where a fit failed (a profile with other
    numbers, here one made up, gives another sentence)."""
    from lunge_ocp.commands import fit_report

    rows = [{"time_scale": 0.6, "t_close_s": 3.52, "lunges": 5, "converged": 5,
             "median_rms_m_s": 0.041, "ids": []},
            {"time_scale": 0.749, "t_close_s": 4.40, "lunges": 5, "converged": 4,
             "median_rms_m_s": 0.052, "ids": []},
            {"time_scale": 0.9, "t_close_s": 5.28, "lunges": 5, "converged": 5,
             "median_rms_m_s": 0.087, "ids": [],
             "medians": {"wall_force.opening_gain": 0.123, "drag.CD2": 1.75}}]
    monkeypatch.setattr(fit_report, "time_scale_profile", lambda *a, **k: rows)
    text = write_report(folder, time_scales=(0.6, 0.749, 0.9)).read_text(encoding="utf-8")
    assert ("the median RMS runs from 0.041 m/s at τ = 0.6 (closure 3.52 s) to 0.087 m/s "
            "at τ = 0.9 (closure 5.28 s); at the template's τ = 0.749 it is 0.052 m/s; not "
            "every fit converged at τ = 0.749 (4 of 5)") in text
    assert "--time-scales 0.6,0.749,0.9`" in text
    # The other estimates' medians at each τ, in the file's parameter order.
    row = next(x for x in text.splitlines() if x.startswith("| 0.9 | 5.28 |"))
    assert row == "| 0.9 | 5.28 | 5 | 5 | 0.087 | 0.123 | – | 1.75 | – |"
    # ... and the figure beside it, written through the folder's manifest like REPORT.md.
    png = folder / "time_scale_profile.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "time_scale_profile.png" in (folder / ".lunge-ocp-output").read_text(encoding="utf-8")


def test_the_tag_s_own_scatter_is_computed_where_the_rms_is_stated(folder: Path):
    """The fit-statistics line sets the RMS beside the tag speed's own scatter about its
    1-s running mean, computed from residuals.csv (it typed "about 0.012 m/s" while the
    computed figure, stated further down, is 0.019 m/s)."""
    from lunge_ocp.commands.fit_report import _record_scatter

    rows = [r for r in _rows(folder / "residuals.csv")
            if (r["model"], r["scheme"]) == ("blfm", "in_sample")]
    scatter = _record_scatter(rows)
    text = write_report(folder).read_text(encoding="utf-8")
    line = next(x for x in text.splitlines() if x.startswith("- RMS residual over"))
    assert f"the tag speed's own scatter of a median {scatter:.3f} m/s" in line
    assert "0.012" not in line


def test_the_paper_s_run_is_read_from_its_problem_file(folder: Path, tmp_path: Path,
                                                      monkeypatch):
    """The comparison with the paper's run 1040 reads its inputs and its reported work from
    the shipped problem file (they were typed in the code): a file with another opening
    gain and another reported work gives another sentence."""
    from lunge_ocp.commands import fit_report

    run = ROOT / "problems" / "potvin2009" / "run1040.yaml"
    text = run.read_text(encoding="utf-8")
    other = tmp_path / "run1040_other.yaml"
    other.write_text(text.replace("opening_gain: 0.34", "opening_gain: 0.5").replace(
        "value: 211500", "value: 250000").replace("extends: base.yaml",
                                                  f"extends: {run.parent / 'base.yaml'}"),
                     encoding="utf-8")
    monkeypatch.setattr(fit_report, "PAPER_RUN", str(other))
    report = write_report(folder).read_text(encoding="utf-8")
    assert "run 1040's shove gains 0.5 / 0.085 s⁻²" in report
    assert "(50 t, 3 m/s, 250 kJ)" in report


def test_the_time_line_states_the_solver_share_of_the_summary(folder: Path):
    """The time line says how much of the workers' fitting time was Ipopt's and the
    sessions' builds, read from summary.json's counts (a folder written before they were
    counted says nothing of them)."""
    import json

    path = folder / "summary.json"
    s = json.loads(path.read_text(encoding="utf-8"))
    s["timing"].update(solves=1234, solver_s=60.0, session_build_s=2.5, model_fit_s=80.0)
    path.write_text(json.dumps(s), encoding="utf-8")
    line = next(x for x in write_report(folder).read_text(encoding="utf-8").splitlines()
                if x.startswith("- Time:"))
    assert ("of the workers' 80.0 s in model fits, 60.0 s (75%) inside Ipopt over 1,234 "
            "solves and 2.5 s building NLP sessions") in line
    for key in ("solves", "solver_s", "session_build_s", "model_fit_s"):
        s["timing"].pop(key)
    path.write_text(json.dumps(s), encoding="utf-8")
    line = next(x for x in write_report(folder).read_text(encoding="utf-8").splitlines()
                if x.startswith("- Time:"))
    assert "inside Ipopt" not in line


def test_the_starts_line_counts_the_lunges_one_start_reached(folder: Path):
    """The report counts, from fits.csv, the converged lunges whose kept optimum only one
    start reached (a folder without the column says nothing of it)."""
    path = folder / "fits.csv"
    rows = _rows(path)
    if "starts_at_best" not in rows[0]:
        for r in rows:
            r["starts_at_best"] = "3"
    for r in rows[:5]:
        r["starts_at_best"] = "1"
    ok = [r for r in rows if r["status"] == "converged"]
    one = sum(r["starts_at_best"] == "1" for r in ok)
    with path.open("w", encoding="utf-8", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    line = next(x for x in write_report(folder).read_text(encoding="utf-8").splitlines()
                if x.startswith("- **Starts**"))
    assert (f"in {len(ok) - one} of {len(ok)} converged lunges and from one start only in "
            f"{one}," in line)


def test_the_profile_outside_the_box_says_whether_the_bound_censors_a_better_fit(
        folder: Path, monkeypatch):
    """A held τ outside the free τ's box is set against the row at the nearer bound: the
    median RMS, the failures by status and, lunge by lunge, how many fit better outside (a
    made-up profile: the counts follow its rows, not a typed verdict)."""
    from lunge_ocp.commands import fit_report

    lo = fit_report.read_fit_folder(folder).summary["parameters"]["mouth.time_scale"]["bounds"][0]

    def lunges(rms: list[float | None]) -> list[dict]:
        return [{"lunge": f"x/{i}", "status": "converged" if r is not None else "infeasible",
                 "rms_m_s": r} for i, r in enumerate(rms)]

    rows = [{"time_scale": 0.45, "t_close_s": 2.64, "lunges": 4, "converged": 3,
             "status_counts": {"converged": 3, "infeasible": 1}, "median_rms_m_s": 0.040,
             "ids": lunges([0.01, 0.05, 0.06, None])},
            {"time_scale": lo, "t_close_s": 3.12, "lunges": 4, "converged": 4,
             "status_counts": {"converged": 4}, "median_rms_m_s": 0.033,
             "ids": lunges([0.02, 0.03, 0.04, 0.03])}]
    monkeypatch.setattr(fit_report, "time_scale_profile", lambda *a, **k: rows)
    text = write_report(folder, time_scales=(0.45, lo)).read_text(encoding="utf-8")
    assert (f"at τ = 0.45 (closure 2.64 s), 3 of 4 converge (1 `infeasible`), median RMS "
            f"0.040 m/s against 0.033 m/s at the bound τ = {lo:g}; of the 3 lunges converged "
            "at both, 1 have a lower RMS there") in text
