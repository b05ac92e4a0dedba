"""The command line loads a heavy library only for a command that needs it.

Each case runs in a fresh interpreter and lists the heavy top-level packages it
imported; the lists are what the design fixes (``core/lazy.py``), not timings.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import subprocess
import sys

import pytest

from lunge_ocp.commands.cli import EXTENSIONS
from lunge_ocp.engine.kernel import compiled_available

from conftest import ROOT

HEAVY = ("casadi", "matplotlib", "scipy", "SALib", "dask", "pandas", "pydantic")


def _loaded_after(code: str, tmp_path=None) -> set[str]:
    probe = (
        "import sys, json\n"
        f"{code}\n"
        f"print(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r}))))"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "MPLBACKEND": "Agg"}
    if tmp_path is not None:
        env["LUNGE_OCP_CACHE"] = str(tmp_path)
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True,
                         text=True, check=True, cwd=ROOT, timeout=300)  # fmt: skip
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


def _cli(*argv: str) -> str:
    return f"from lunge_ocp.commands.cli import main\nmain({list(argv)!r})"


def test_help_loads_no_heavy_library():
    assert _loaded_after(_cli("--help")) == set()


def _every_command() -> list[str]:
    """Every subcommand of ``lunge-ocp``, the core ones and every EXTENSIONS module's."""
    from lunge_ocp.commands.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sorted(sub.choices)


@pytest.mark.parametrize("command", _every_command())
def test_every_command_s_help_loads_no_heavy_library(command):
    """``lunge-ocp CMD --help`` answers at once for every command (including one added
    later to EXTENSIONS): a command module imports its implementation when the command
    runs (the fits, the sweeps and the benchmarks imported CasADi, scipy or matplotlib at
    their tops: `fit-records --help` took 1.6 s)."""
    code = ("import sys\nfrom lunge_ocp.commands.cli import main\n"
            f"try:\n    main([{command!r}, '--help'])\nexcept SystemExit:\n    pass")
    assert _loaded_after(code) == set(), command


def test_import_lunge_ocp_loads_no_heavy_library():
    assert _loaded_after("import lunge_ocp") == set()


def test_a_reexport_loads_on_access():
    assert _loaded_after("import lunge_ocp\nlunge_ocp.load_problem") == {"pydantic"}


@pytest.mark.parametrize("argv", [("validate", "potvin2009/run1040"),
                                  ("validate", "problems/ocp/min_energy_shove.yaml"),
                                  ("schema", "--kind", "ocp"), ("sets",)])
def test_validate_and_schema_load_no_solver_or_plotting(argv):
    assert _loaded_after(_cli(*argv)) <= {"pydantic"}


@pytest.mark.slow  # compiles two kernels into an empty cache (~10 s)
@pytest.mark.skipif(not compiled_available(), reason="no C compiler")
def test_simulate_with_a_cached_kernel_does_not_import_casadi(tmp_path):
    """The kernel's cache key is known before tracing: a cache hit needs no CasADi."""
    run = _cli("simulate", "potvin2009/run1040", "--no-figures", "--overwrite", "--out",
               str(tmp_path / "o"))  # fmt: skip
    first = _loaded_after(run, tmp_path / "cache")
    assert "casadi" in first  # traced and compiled
    assert "casadi" not in _loaded_after(run, tmp_path / "cache")
    assert "matplotlib" not in first  # --no-figures


def test_solve_without_figures_does_not_import_matplotlib(tmp_path):
    """``solve --no-figures`` draws nothing: neither the optimum's figures nor ocp-report's
    module (its sweeps and figures) load (the command imported ocp_report at its top)."""
    run = _cli("solve", "problems/ocp/prescribed_1040.yaml", "--no-figures", "--no-checks",
               "--out", str(tmp_path / "o"))  # fmt: skip
    loaded = _loaded_after(run, tmp_path / "cache")
    assert "casadi" in loaded and "matplotlib" not in loaded


def test_a_minimum_energy_solve_with_every_check_does_not_import_scipy(tmp_path):
    """scipy serves the fits only (a record's spline, the estimates' covariance): a
    minimum-energy solve, its replay, robustness and mesh checks included, does not pay
    its start-up (the transcription imported it at its top)."""
    run = _cli("solve", "problems/ocp/min_energy_shove.yaml", "--no-figures",
               "--out", str(tmp_path / "o"))  # fmt: skip
    loaded = _loaded_after(run, tmp_path / "cache")
    assert "casadi" in loaded and "scipy" not in loaded


@pytest.mark.parametrize("module", sorted(EXTENSIONS))
def test_extension_table_lists_what_the_module_adds(module):
    """``--help`` lists these commands from the table: it must say what the module adds."""
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    importlib.import_module(module).add_commands(sub)
    assert {a.dest: a.help for a in sub._choices_actions} == EXTENSIONS[module]
