"""Regenerate the generated blocks of README.md and of the documentation site from the code
and from the committed results.

    python docs/update_tables.py          (after pip install, or with PYTHONPATH=src)

Each block sits between ``<!-- TAG:start -->`` and ``<!-- TAG:end -->``; whole generated
pages (the gallery) are listed in ``PAGES``.  ``tests/test_docs.py`` fails when one is out of
date, so that no number of the documentation is typed by hand: the tables come from the
registries and the argparse parser, the numbers from ``results/`` (the files the commands
wrote and that are committed).
"""

from __future__ import annotations

import argparse
import csv
import json
import runpy
from collections.abc import Callable
from pathlib import Path

import yaml

from lunge_ocp.commands.cli import build_parser, schema_models
from lunge_ocp.commands.ocp_report import EQUAL_MESH_ROW
from lunge_ocp.core.limits import MAX_SWEEP_RUNS, caps_markdown, collocation_points
from lunge_ocp.inputs.schema import parameter_paths_markdown, schema_markdown
from lunge_ocp.inputs.species import explain_markdown, length_table_markdown
from lunge_ocp.ocp.terms import registry_markdown
from lunge_ocp.physics.forces import drag_area_law_table, wall_law_table

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results"


# --------------------------------------------------------------------------- command line
def _subcommands() -> dict[str, tuple[str, argparse.ArgumentParser]]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {c.dest: c.help for c in sub._choices_actions}
    return {name: (helps.get(name, ""), p) for name, p in sub.choices.items()}


def _option_name(action: argparse.Action) -> str:
    if not action.option_strings:
        return (action.metavar or action.dest).upper()
    name = "/".join(action.option_strings)
    if action.nargs == 0:
        return name
    metavar = action.metavar or action.dest.upper()
    if action.choices:
        metavar = "{" + ",".join(map(str, action.choices)) + "}"
    return f"{name} {metavar}"


def _default(action: argparse.Action) -> str:
    value = action.default
    if action.nargs == 0 or value in (None, [], (), "", argparse.SUPPRESS):
        return ""
    text = str(value)
    # A default that is a path of this machine (the shipped problems folder) is not shown.
    return "" if Path(text).is_absolute() else f"`{text}`"


def _cell(text: str | None) -> str:
    return (text or "").replace("|", "\\|").replace("\n", " ")


def cli_reference() -> str:
    """Every subcommand with its usage line and every option, from the argparse parser."""
    top = build_parser()
    options = [a for a in top._actions if a.option_strings and a.dest != "help"]
    out = ["### Options of `lunge-ocp` itself", "",
           "Given before the subcommand (`lunge-ocp --quiet sweep ...`).", "",
           "| option | meaning |", "|---|---|"]
    out += [f"| `{_cell(_option_name(a))}` | {_cell(a.help)} |" for a in options]
    out.append("")
    for name, (summary, parser) in _subcommands().items():
        usage = " ".join(parser.format_usage().split())
        usage = usage.removeprefix("usage: ")
        out += [f"### `{name}`", "", f"{summary[:1].upper()}{summary[1:]}.", "",
                "```text", usage, "```", ""]
        actions = [a for a in parser._actions if not isinstance(a, argparse._HelpAction)]
        if actions:
            out += ["| argument | default | meaning |", "|---|---|---|"]
            out += [f"| `{_cell(_option_name(a))}` | {_cell(_default(a))} | {_cell(a.help)} |"
                    for a in actions]
            out.append("")
    return "\n".join(out).rstrip("\n")


def cli_table() -> str:
    """One row per subcommand: its options and what it does (the README's table)."""
    rows = ["| command | what it does |", "|---|---|"]
    for name, (summary, parser) in _subcommands().items():
        options = [a for a in parser._actions if not isinstance(a, argparse._HelpAction)]
        words = " ".join(
            _option_name(a) if not a.option_strings else f"[{_option_name(a)}]" for a in options
        )
        rows.append(f"| `{f'lunge-ocp {name} {_cell(words)}'.rstrip()}` | {_cell(summary)} |")
    return "\n".join(rows)


# --------------------------------------------------------------------------- layers
#: What each layer's folder holds (the modules themselves are listed from the folder).
LAYER_ROLES = {
    "core": "leaves: numeric/symbolic back-ends (ops); names of phases, stages, terminations, "
            "solver statuses; exit codes and UsageError; named parameter sets; nested mappings; "
            "the documented caps on work; the YAML 1.2 reader; progress lines; deferred imports",
    "physics": "the equations, once, against ops (floats, numpy, CasADi)",
    "engine": "the Euler–Cromer step; the same step traced, printed as C, compiled, cached and "
              "run in batches or recorded as whole trajectories",
    "inputs": "problem files: the schema, the one loader and its kinds, --set; input files "
              "opened safely; output folders; species presets",
    "forward": "a forward run end to end: result, figures, the paper's report",
    "ocp": "declaration (TranscriptionSettings), collocation, NLP blocks, the transcription "
           "(CollocationNLP), solution, replay, guess, objective terms and constraints, the "
           "solve and its gates",
    "sweep": "sweep designs, runner, executors, indices, sensitivities, OCP sweeps, the "
             "backend agreement measurement, the species scaling study, figures",
    "fit": "tag records fitted lunge by lunge: opening rule, per-lunge OCP, batched replay "
           "gate, figures",
    "commands": "the command line and whole-report writers; they import the library, never "
                "the reverse",
}


def layers_table() -> str:
    """The layers of pyproject.toml, lowest first, with the modules of each folder."""
    import tomllib

    layers = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    out = ["| # | layer | folder: modules | what it holds |", "|---|---|---|---|"]
    for k, layer in enumerate(layers["tool"]["lunge_ocp"]["layers"]):
        folder = layer["modules"][0].split(".")[0]
        modules = sorted(m.stem for m in (ROOT / "src" / "lunge_ocp" / folder).glob("*.py")
                         if m.stem != "__init__")
        names = ", ".join(f"`{m}`" for m in modules)
        out.append(f"| {k} | {layer['name']} | `{folder}/`: {names} | "
                   f"{LAYER_ROLES.get(folder, '')} |")
    return "\n".join(out)


# --------------------------------------------------------------------------- committed results
def _report_headline(folder: str) -> str:
    """The bold headline line of a generated REPORT.md (its own words and numbers)."""
    for line in (RESULTS / folder / "REPORT.md").read_text(encoding="utf-8").splitlines():
        if line.startswith("**") and " of " in line.split("**")[1]:
            return line
    raise ValueError(f"results/{folder}/REPORT.md has no headline line")


def _number(value) -> str:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return str(value)
    if abs(value) >= 1000:
        return f"{value:,.0f}"
    return f"{value:.3g}"


def reproduce_headline() -> str:
    return _report_headline("potvin2009").rstrip(".") + " (`results/potvin2009/REPORT.md`)."


def reproduce_table() -> str:
    """Every number the paper reports for a run, and ours (results/potvin2009/report.json)."""
    rows = json.loads((RESULTS / "potvin2009" / "report.json").read_text(encoding="utf-8"))
    out = ["| run | quantity | the paper | ours | tolerance | within |",
           "|---|---|---|---|---|---|"]
    for r in rows:
        out.append(
            f"| {r['run']} | `{r['quantity']}` | {_cell(r['paper_text'])} | {_number(r['ours'])}"
            f" | {_cell(r['tolerance'])} | {'yes' if r['within'] else '**no**'} |"
        )
    return "\n".join(out)


def ocp_table() -> str:
    """The reference optimal lunges (results/ocp/report.json)."""
    report = json.loads((RESULTS / "ocp" / "report.json").read_text(encoding="utf-8"))
    out = ["| problem | status | Ipopt iterations | objective J (J) | L(t_close) (m) |",
           "|---|---|---|---|---|"]
    for name, p in report["problems"].items():
        out.append(f"| `ocp/{name}` | {p['status']} | {p.get('iterations', '')} | "
                   f"{_number(p['J'])} | {p['L_end']:.2f} |")
    for p in report["runs"].values():
        out.append(f"| {p['name']} | {p['status']} | — | {_number(p['J'])} | {p['L_end']:.2f} |")
    return "\n".join(out)


def _kj(joules: float) -> str:
    return f"{joules / 1000:.1f} kJ"


def ocp_findings() -> str:
    """What the optima do, from the committed ``results/ocp/report.json`` (its ``values`` are
    the numbers ``REPORT.md`` names)."""
    report = json.loads((RESULTS / "ocp" / "report.json").read_text(encoding="utf-8"))
    v, problems, variants = report["values"], report["problems"], report["variants"]
    study = report["force_mesh_study"]
    graded = [r for r in study if r["name"] != EQUAL_MESH_ROW]
    equal = [r for r in study if r["name"] == EQUAL_MESH_ROW]
    thrust = "no thrust" if v["sh_thrust"] == 0 else f"thrust work {_kj(v['sh_thrust'])}"
    out = [
        f"- **Shove gain** (`min_energy_shove`, {problems['min_energy_shove']['status']}): "
        f"on one of κ's bounds over {v['sh_on_bounds']:.0%} of the engulfment time, at its "
        f"{v['kappa_max']:.2f} s⁻² upper bound from {v['kappa_on']:.2f} s to "
        f"{v['kappa_off']:.2f} s, {thrust}: {_kj(v['sh_J'])} of thrust + engulfment work "
        f"against run 1040's {_kj(v['r40_J'])}; with the re-acceleration work charged, "
        f"{_kj(v['sh_total'])} against {_kj(v['r40_total'])}.",
        f"- **Free force** (`min_energy_force`): {_kj(v['fo_J'])} with the file's buffer "
        f"({problems['min_energy_force']['status']}), {_kj(variants['force_no_buffer']['J'])} "
        f"without one ({variants['force_no_buffer']['status']}). Its first act is a pulse of "
        f"force on the buffer, {v['fo_pulse_peak_kN']:.1f} kN at {v['fo_pulse_peak_t']:.3f} s, "
        f"over (its first minimum) at {v['fo_pulse_end']:.3f} s.",
        "- **Its mesh study** (each mesh against twice its intervals): "
        + "; ".join(f"{r['name']}: {r['status']}, doubling moves J by {100 * abs(r['mesh']):.2f} %"
                    for r in graded[:1] + equal)
        + f"; the {len(graded)} graded meshes (60, 120, 240 intervals, with and without the "
        "buffer): " + ", ".join(sorted({r["status"] for r in graded})) + ".",
        f"- **The plug** (`exploit_plug`): J = {_kj(v['plug_J'])}, "
        f"{problems['exploit_plug']['status']}.",
    ]
    minke = next((r for r in report["species"] if r["species"] == "minke"), None)
    if minke is not None:
        out.append(
            f"- **An 8.5 m minke** (`--set whale.species=minke --set whale.length_m=8.5`), mouth "
            f"closing at {minke['t_close']:.2f} s: with the bounds rescaled, κ ≤ "
            f"{minke['kappa_hi']:.2f} s⁻², {minke['status']}; with the fin whale's bounds as "
            f"written (`--set ocp.controls.wall.bounds_reference=null`), {minke['written_status']}"
            + (f" ({minke['written_why']})" if minke.get("written_why") else "") + ".")
    return "\n".join(out)


def tags_headline() -> str:
    """What the committed fit of the 112 tag lunges found (results/tags/summary.json)."""
    s = json.loads((RESULTS / "tags" / "summary.json").read_text(encoding="utf-8"))
    rms, timing = s["rms_m_s"], s["timing"]
    converged = s["status_counts"]["converged"]
    head = (
        f"**{converged} of {s['lunges']} lunges converged with the replay confirmed, median RMS "
        f"{rms['median']:.3f} m/s** (quartiles {rms['p25']:.3f}–{rms['p75']:.3f} m/s), in "
        f"{timing['wall_s']:.0f} s with `--executor {timing['executor']}` and "
        f"{timing['workers']} workers (`results/tags/summary.json`)."
    )
    # The fit beside its baselines on the same samples, in and out of sample.
    rows = {(r["model"], r["scheme"]): r["median_rms_m_s"] for r in s.get("comparison", [])}
    schemes = [sc for sc in ("in_sample", "forecast", "leave_one_deployment_out")
               if any(k[1] == sc for k in rows)]
    parts = []
    for sc in schemes:
        best = min((k for k in rows if k[1] == sc), key=lambda k: rows[k])
        blfm = rows.get(("blfm", sc))
        vs = f", `blfm` {blfm:.3f}" if blfm is not None and best[0] != "blfm" else ""
        parts.append(f"{sc.replace('_', ' ')} `{best[0]}` ({rows[best]:.3f} m/s{vs})")
    if parts:
        head += (" Best median RMS on the same samples: " + "; ".join(parts)
                 + f". {s['lunges_at_bound']} of {s['lunges']} lunges have a parameter at a "
                 "bound" + (f" ({s['lunges_at_assumed_bound']} at a bound that is an "
                            "assumption, the others only at a physical 0: the nested model)"
                            if "lunges_at_assumed_bound" in s else "") + ".")
    return head


def sweeps_table() -> str:
    """The committed sweeps: runs, wall time and terminations (results/sweeps/*/summary.json)."""
    out = ["| sweep | design | runs | failed | wall (s) | terminations or statuses |",
           "|---|---|---|---|---|---|"]
    for path in sorted(RESULTS.glob("sweeps/*/summary.json")):
        s = json.loads(path.read_text(encoding="utf-8"))
        if "design" not in s:
            continue
        ends = s.get("terminations") or s.get("statuses") or {}
        ends_text = ", ".join(f"{k} {v}" for k, v in ends.items())
        out.append(f"| `sweeps/{s['name']}` | {s['design']} | {s['runs']} | {s['failures']} | "
                   f"{s['wall_s']:.2f} | {ends_text} |")
    return "\n".join(out)


def scaling_table() -> str:
    """Power-law exponents across species (results/sweeps/species_scaling/summary.json)."""
    s = json.loads((RESULTS / "sweeps" / "species_scaling" / "summary.json")
                   .read_text(encoding="utf-8"))
    quantities = list(next(iter(s["species"].values()))["fits"])
    out = ["| species | lengths | " + " | ".join(quantities) + " |",
           "|---|---|" + "---|" * len(quantities)]
    for name, sp in s["species"].items():
        exps = " | ".join(f"L^{sp['fits'][q]['exponent']:.2f}" for q in quantities)
        out.append(f"| {name} | {len(sp['lengths_m'])} | {exps} |")
    return "\n".join(out)


def bench_tables() -> str:
    """The committed `lunge-ocp bench` run (results/bench.json): one table per member."""
    b = json.loads((RESULTS / "bench.json").read_text(encoding="utf-8"))
    out = []
    for key, rows in b.items():
        if key in ("startup", "simulate", "batch_ratio"):  # the table of docs/bench_table.py
            continue
        if isinstance(rows, dict):
            rows = [rows]
        columns = [c for c in dict.fromkeys(k for r in rows for k in r)
                   if not any(isinstance(r.get(c), list | dict) for r in rows)]
        out += [f"`{key}`:", "", "| " + " | ".join(columns) + " |",
                "|" + "---|" * len(columns)]
        out += ["| " + " | ".join(_cell(_number(r.get(c, ""))) for c in columns) + " |"
                for r in rows]
        out.append("")
    return "\n".join(out).rstrip("\n")


def bench_startup() -> str:
    """The start-up / forward / batch-ratio table of docs/bench_table.py, same JSON."""
    table = runpy.run_path(str(ROOT / "docs" / "bench_table.py"), run_name="bench_table")["table"]
    report = json.loads((RESULTS / "bench.json").read_text(encoding="utf-8"))
    if not any(k in report for k in ("startup", "simulate", "batch_ratio")):
        return "*(`results/bench.json` predates these members: `lunge-ocp bench` writes them)*"
    return table(report).rstrip("\n")


def batch_rate() -> str:
    """The batch's rates of the committed `lunge-ocp bench` run (its `batch` rows)."""
    rows = json.loads((RESULTS / "bench.json").read_text(encoding="utf-8")).get("batch") or []
    if not rows:
        return "*(`results/bench.json` has no `batch` member: `lunge-ocp bench` writes it)*"
    # Each executor at its largest batch: run 1040 at dt = 0.01 s.
    largest: dict[str, dict] = {}
    for r in rows:
        if r["runs"] >= largest.get(r["executor"], {"runs": -1})["runs"]:
            largest[r["executor"]] = r
    return "\n".join(f"- {r['executor']}: **{r['runs_per_s']:,.0f} lunges/s** "
                     f"({r['runs']:,} runs of run 1040 at dt = 0.01 s)"
                     for r in largest.values()) + \
        "\n\n(`results/bench.json`; all its figures on the [benchmarks](../benchmarks.md) page.)"


def caps_table() -> str:
    """The caps on work (``lunge_ocp.core.limits.CAPS``), with figures computed here: the
    collocation points of the shipped optimal-control problems and the time of a sweep at
    the run cap at the committed benchmark's batch rate."""
    from lunge_ocp.ocp.declaration import load_ocp_problem

    points = {path.stem: collocation_points(load_ocp_problem(path).ocp.transcription)
              for path in sorted((ROOT / "problems" / "ocp").glob("*.yaml"))}
    notes = {"MAX_COLLOCATION_POINTS": f"the shipped `problems/ocp` use "
                                       f"{min(points.values()):,}–{max(points.values()):,}"}
    rows = json.loads((RESULTS / "bench.json").read_text(encoding="utf-8")).get("batch") or []
    if rows:
        best = max(rows, key=lambda r: r["runs_per_s"])
        notes["MAX_SWEEP_RUNS"] = (f"{MAX_SWEEP_RUNS / best['runs_per_s']:.0f} s of runs at "
                                   f"the compiled batch's {best['runs_per_s']:,.0f} runs/s "
                                   "(`results/bench.json`)")
    return caps_markdown(notes)


def backends_sentence() -> str:
    """The committed agreement of the compiled and numpy back-ends (``results/backends.json``,
    written by ``lunge-ocp check-backends``)."""
    d = json.loads((RESULTS / "backends.json").read_text(encoding="utf-8"))
    parts = d["samplings"]
    first = parts[0]
    bases = [b.removesuffix(".yaml").replace("run", "") for b in first["bases"]]
    spreads = " and ".join(f"{p['spread']:g}" for p in parts if p["spread"])
    worst = max(((p, out, x) for p in parts for out, x in p["max_rel_diff_of_value"].items()),
                key=lambda item: item[2])
    where = ("over the whole ranges" if not worst[0]["spread"]
             else f"within a factor {worst[0]['spread']:g}")
    n = d["label_mismatches"]
    labels = "no label difference" if not n else f"{n} label difference{'s' * (n != 1)}"
    return (f"`lunge-ocp check-backends --samples {first['samples']} --seed {first['seed']}` "
            f"(`results/backends.json`) draws {d['runs']:,} runs around runs "
            f"{', '.join(bases[:-1])} and {bases[-1]} — every batched input over its whole "
            "documented range (the schema's bounds, extremes included), then within a factor "
            f"{spreads} of the paper's values — and measures a largest difference of "
            f"{d['max_rel_diff']:.1e} and {labels}. Relative to the value "
            f"itself the largest is {worst[2]:.1e} (`{worst[1]}`, in the sampling {where}).")


def fin_derivation_table() -> str:
    """Every input the species layer derives for a 20 m fin whale, with its formula and
    source (the loader's own ``whale.derived``, as ``validate --explain`` shows it), beside
    the paper's whale's value."""
    from lunge_ocp.ocp.declaration import load_ocp_problem

    path = ROOT / "problems" / "ocp" / "min_energy_shove.yaml"
    derived = load_ocp_problem(path, ["whale.species=fin", "whale.length_m=20"]).resolved()
    table = explain_markdown(derived, load_ocp_problem(path).resolved())
    return table.replace("| input | derived | reference |",
                         "| input | fin 20 m | the paper's whale |", 1)


def kdp_ranges() -> str:
    """How each run of the committed ``kdp_range`` sweep ends, as contiguous ranges of its
    one input (``results/sweeps/kdp_range/results.csv``)."""
    with (RESULTS / "sweeps" / "kdp_range" / "results.csv").open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    name = next(k for k in rows[0] if k not in ("run", "termination") and "." in k)
    rows.sort(key=lambda r: float(r[name]))
    spans: list[list] = []
    for r in rows:
        if spans and spans[-1][0] == r["termination"]:
            spans[-1][2] = float(r[name])
        else:
            spans.append([r["termination"], float(r[name]), float(r[name])])
    parts = [f"`{label}` for {lo:.3g}–{hi:.3g}" for label, lo, hi in spans]
    return (f"`kdp_range` ({len(rows)} runs, `results/sweeps/kdp_range/results.csv`), "
            f"`{name}` against how the run ends: " + ", ".join(parts) + ".")


def _float(value) -> str:
    return f"{value:.3f}" if isinstance(value, int | float) else ""


# --------------------------------------------------------------------------- gallery
#: Folder of results/ → (section title, what its figures show).
GALLERY_SECTIONS: dict[str, tuple[str, str]] = {
    "potvin2009": ("The paper's runs (`lunge-ocp reproduce`)",
                   "The paper's fin whale (Potvin et al. 2009), one row per run of "
                   "`problems/potvin2009/`."),
    "ocp": ("Optimal lunges (`lunge-ocp ocp-report`)",
            "Optimal controls and states of every `problems/ocp/` file and of the six "
            "species presets."),
    "sweeps": ("Sensitivity studies (`lunge-ocp sweep`, `sensitivity`, `species-scaling`)",
               "The committed sweeps of `problems/sweeps/` and the local sensitivities."),
    "tags": ("Tag records (`lunge-ocp fit-records`)",
             "The BLFm fitted to the 112 tagged blue-whale lunges of `problems/tags/`."),
}


def _problem_description(name: str) -> str:
    """The shipped problem file's ``name: description`` line for a results folder, if any."""
    path = ROOT / "problems" / f"{name}.yaml"
    if not path.is_file():
        return ""
    data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    text = data.get("description") or ""
    return f"`{name}`: {text}" if text else f"`{name}`"


def gallery_page() -> str:
    """docs/gallery.md: every committed figure under results/, grouped by capability."""
    out = [
        "# Gallery",
        "",
        "<!-- Generated by docs/update_tables.py from the PNG files under results/; "
        "do not edit. -->",
        "",
        "Every figure committed under `results/`, written by the commands of "
        "`results/regenerate.sh` from the shipped problem files. Each folder's report "
        "says what the figures show.",
        "",
    ]
    for folder, (title, what) in GALLERY_SECTIONS.items():
        pngs = sorted((RESULTS / folder).rglob("*.png"))
        if not pngs:
            continue
        out += [f"## {title}", "", what, ""]
        if (RESULTS / folder / "REPORT.md").is_file():
            out += [f"Report: [results/{folder}/REPORT.md](results/{folder}/REPORT.md).", ""]
        by_dir: dict[Path, list[Path]] = {}
        for png in pngs:
            by_dir.setdefault(png.parent, []).append(png)
        for parent, files in by_dir.items():
            name = parent.relative_to(RESULTS).as_posix()
            out += [f"### {name}", ""]
            about = _problem_description(name)
            if about:
                out += [about, ""]
            for png in files:
                rel = png.relative_to(ROOT).as_posix()
                out.append(f"[![{name}: {png.stem}]({rel}){{ width=\"32%\" }}]({rel})")
            out.append("")
    return "\n".join(out).rstrip("\n") + "\n"


def _tags_csv_columns() -> str:
    with (ROOT / "problems" / "tags" / "blue_whale_lunges.csv").open(encoding="utf-8") as f:
        return ", ".join(f"`{c}`" for c in next(csv.reader(f)))


#: File → {tag: function returning the block}.
BLOCKS: dict[str, dict[str, Callable[[], str]]] = {
    "README.md": {
        "cli-table": cli_table,
        "reproduce-headline": reproduce_headline,
        "tags-headline": tags_headline,
    },
    "docs/reference/problem-files.md": {
        "schema": lambda: schema_markdown(schema_models()["problem"]),
        "schema-ocp": lambda: schema_markdown(schema_models()["ocp"]),
        "schema-sweep": lambda: schema_markdown(schema_models()["sweep"]),
    },
    "docs/reference/cli.md": {"cli": cli_reference},
    "docs/reference/behaviour.md": {"caps": caps_table},
    "docs/capabilities/simulate.md": {
        "reproduce-headline": reproduce_headline,
        "reproduce-table": reproduce_table,
    },
    "docs/capabilities/optimal-lunges.md": {"ocp-terms": registry_markdown, "ocp-table": ocp_table,
                                            "ocp-findings": ocp_findings},
    "docs/capabilities/sensitivity.md": {"sweeps-table": sweeps_table,
                                         "batch-rate": batch_rate,
                                         "backends": backends_sentence,
                                         "kdp-ranges": kdp_ranges},
    "docs/capabilities/species.md": {"length-table": length_table_markdown,
                                     "scaling-table": scaling_table,
                                     "fin-derivation": fin_derivation_table},
    "docs/capabilities/tag-records.md": {
        "tags-headline": tags_headline,
        "tags-columns": _tags_csv_columns,
    },
    "docs/architecture.md": {"layers": layers_table},
    "docs/benchmarks.md": {"bench": bench_tables, "bench-startup": bench_startup},
    "docs/model.md": {
        "wall-laws": wall_law_table,
        "drag-laws": drag_area_law_table,
        "parameter-paths": parameter_paths_markdown,
    },
}

#: Whole generated pages: file → function returning its text.
PAGES: dict[str, Callable[[], str]] = {"docs/gallery.md": gallery_page}


def block(text: str, tag: str) -> str:
    """The text between a tag's markers."""
    return text.split(f"<!-- {tag}:start -->\n")[1].split(f"<!-- {tag}:end -->")[0]


def replace_block(text: str, tag: str, content: str) -> str:
    start, end = f"<!-- {tag}:start -->\n", f"<!-- {tag}:end -->"
    head, rest = text.split(start, 1)
    _, tail = rest.split(end, 1)
    return head + start + content + "\n" + end + tail


def main() -> None:
    for name, blocks in BLOCKS.items():
        path = ROOT / name
        text = path.read_text(encoding="utf-8")
        for tag, make in blocks.items():
            text = replace_block(text, tag, make())
        path.write_text(text, encoding="utf-8")
    for name, make in PAGES.items():
        (ROOT / name).write_text(make(), encoding="utf-8")


if __name__ == "__main__":
    main()
