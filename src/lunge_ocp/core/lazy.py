"""The one table of deferred imports: each import made inside a function, and why.

A command line that answers at once cannot load CasADi, matplotlib, scipy or
SALib before it has parsed its arguments (``lunge-ocp --help`` would take ten
times ``import numpy``).  So a few imports are made where they are first
needed, inside a function, instead of at the top of their module.  Every such
import is listed here, by importing module (relative to ``lunge_ocp``) and
imported module (absolute), with its reason; ``tests/test_structure.py`` fails
on a function-local import, or an ``importlib.import_module`` call, that is
not in :data:`DEFERRED`, and on an entry that no longer matches an import.

Nothing imports this module at run time: it is the declaration the structure
test reads.
"""

from __future__ import annotations

__all__ = ["DEFERRED"]

_CASADI = "CasADi (~0.3 s) only when a step is traced or a CasADi expression is built"
_PLOTS = "matplotlib (~0.6 s) only when figures are drawn"
_SALIB = "SALib (with scipy.stats and pandas, ~1 s) only for the designs and indices it computes"
_SCIPY_FIT = ("scipy (~0.3 s of every optimal-control command's start-up) only for a fit: "
              "a minimum-energy solve reads no record and estimates nothing")
_COMMAND = "the command's implementation loads when the command runs, not for --help"
_RUNS = ("the command's implementation loads when the command runs, not for the command's "
         "own --help or an argument error")

#: importing module -> {imported module -> reason}.  ``importlib.import_module`` with a
#: computed name is entered under the name ``importlib.import_module``.
DEFERRED: dict[str, dict[str, str]] = {
    "__init__": {
        "lunge_ocp.engine.simulate": "PEP 562 re-export: `import lunge_ocp` loads nothing heavy",
        "lunge_ocp.forward.api": "PEP 562 re-export: `import lunge_ocp` loads nothing heavy",
        "lunge_ocp.forward.result": "PEP 562 re-export: `import lunge_ocp` loads nothing heavy",
        "lunge_ocp.inputs.problem": "PEP 562 re-export: `import lunge_ocp` loads nothing heavy",
        "lunge_ocp.inputs.schema": "PEP 562 re-export: `import lunge_ocp` loads nothing heavy",
        "lunge_ocp.physics.model": "PEP 562 re-export: `import lunge_ocp` loads nothing heavy",
    },
    "ocp.__init__": {
        "lunge_ocp.ocp.declaration": "PEP 562 re-export: ocp.declaration (validate) without "
        "the solver, CasADi and scipy",
        "lunge_ocp.ocp.solve": "PEP 562 re-export: ocp.declaration (validate) without the "
        "solver, CasADi and scipy",
        "lunge_ocp.ocp.session": "PEP 562 re-export: ocp.declaration (validate) without the "
        "solver, CasADi and scipy",
    },
    "fit.__init__": {
        "lunge_ocp.fit.lunge": "PEP 562 re-export: a fit constant (a command's --help) without "
        "the solver, CasADi and scipy",
        "lunge_ocp.fit.opening": "PEP 562 re-export: a fit constant (a command's --help) "
        "without the solver, CasADi and scipy",
        "lunge_ocp.fit.run": "PEP 562 re-export: a fit constant (a command's --help) without "
        "the solver, CasADi and scipy",
        "lunge_ocp.fit.tag_records": "PEP 562 re-export: a fit constant (a command's --help) "
        "without the solver, CasADi and scipy",
    },
    "sweep.__init__": {
        "lunge_ocp.engine.batch": "PEP 562 re-export: sweep.design (validate) without the "
        "runner and the sensitivities (CasADi)",
        "lunge_ocp.sweep.design": "PEP 562 re-export: sweep.design (validate) without the "
        "runner and the sensitivities (CasADi)",
        "lunge_ocp.sweep.runner": "PEP 562 re-export: sweep.design (validate) without the "
        "runner and the sensitivities (CasADi)",
        "lunge_ocp.sweep.sensitivity": "PEP 562 re-export: sweep.design (validate) without the "
        "runner and the sensitivities (CasADi)",
    },
    "core.ops": {"casadi": _CASADI},
    "physics.morphology": {"casadi": _CASADI + " (a tabulated mouth as an interpolant)"},
    "engine.kernel": {
        "casadi": _CASADI + " (a kernel missing from the disk cache)",
        "lunge_ocp.engine.c_emitter": "the C generator (and CasADi) only when a kernel is "
        "not in the disk cache",
        "importlib.metadata": "CasADi's version for the kernel cache key, read once, on the "
        "first kernel asked for",
    },
    "forward.result": {"lunge_ocp.forward.run_figures": _PLOTS},
    "fit.run": {"lunge_ocp.fit.fit_figures": _PLOTS + " (not with --no-figures, nor in "
                "the workers)"},
    "fit.optimal_compare": {"lunge_ocp.fit.compare_figures": _PLOTS},
    "commands.fit_report": {"lunge_ocp.fit.fit_figures": _PLOTS + " (the τ profile's figure, "
                            "only with --time-scales)"},
    "ocp.solve": {"lunge_ocp.ocp.optimum_figures": _PLOTS},
    "ocp.transcription": {
        "scipy.interpolate": _SCIPY_FIT + " (a tracking record read as a spline)",
        "scipy.sparse": _SCIPY_FIT + " (the estimates' covariance)",
        "scipy.sparse.linalg": _SCIPY_FIT + " (the estimates' covariance)",
    },
    "sweep.executors": {"dask.distributed": "dask is an optional dependency ([distributed])"},
    "sweep.sweep_figures": {"matplotlib": _PLOTS, "matplotlib.pyplot": _PLOTS,
                            "matplotlib.colors": _PLOTS, "matplotlib.patches": _PLOTS},
    "sweep.design": {"SALib.sample": _SALIB},
    "sweep.indices": {"SALib.analyze": _SALIB},
    "commands.optimal_control": {
        "lunge_ocp.commands.ocp_report": "ocp-report (its sweeps, the paper's runs and "
        "matplotlib, ~0.4 s) only when it runs: `solve --no-figures` draws nothing",
        "lunge_ocp.inputs.output": _RUNS + " (pydantic)",
        "lunge_ocp.ocp.declaration": _RUNS + " (pydantic)",
        "lunge_ocp.ocp.solve": _RUNS + " (CasADi)",
        "lunge_ocp.ocp.speed_record": _RUNS + " (the engine)",
    },
    "commands.fits": {
        "lunge_ocp.fit.optimal_compare": _RUNS + " (CasADi, scipy)",
        "lunge_ocp.fit.run": _RUNS + " (CasADi, scipy)",
        "lunge_ocp.inputs.output": _RUNS + " (pydantic)",
        "lunge_ocp.commands.fit_report": _RUNS + " (CasADi, scipy)",
    },
    "commands.studies": {
        "lunge_ocp.inputs.output": _RUNS + " (pydantic)",
        "lunge_ocp.sweep.design": _RUNS + " (pydantic)",
        "lunge_ocp.sweep.runner": _RUNS + " (the engine, CasADi)",
        "lunge_ocp.sweep.sensitivity": _RUNS + " (CasADi)",
        "lunge_ocp.sweep.agreement": _RUNS + " (the engine)",
    },
    "commands.bench": {
        "lunge_ocp.commands.fit_bench": _RUNS + " (CasADi, scipy)",
        "lunge_ocp.commands.ocp_bench": _RUNS + " (CasADi)",
        "lunge_ocp.commands.sweep_bench": _RUNS + " (the engine, CasADi)",
    },
    "commands.scaling": {"lunge_ocp.sweep.species_scaling": _RUNS + " (the sweeps, "
                         "matplotlib)"},
    "commands.sweep_bench": {
        "SALib.analyze.sobol": "the first import of SALib is what the sobol row measures",
        "SALib.sample.sobol": "the first import of SALib is what the sobol row measures",
    },
    "commands.cli": {
        "importlib.import_module": "EXTENSIONS: a command module loads when one of its "
        "commands runs (or for --help of that command)",
        "lunge_ocp.forward.api": _COMMAND + " (simulate: the engine)",
        "lunge_ocp.forward.reproduce": _COMMAND + " (reproduce: the engine and matplotlib)",
        "lunge_ocp.ocp.declaration": _COMMAND + " (validate, schema: the ocp: section)",
        "lunge_ocp.sweep.design": _COMMAND + " (validate, schema: the sweep: section)",
        "lunge_ocp.fit.config": _COMMAND + " (validate of a fit template: the fit package "
        "and its solver)",
        "lunge_ocp.inputs.species": _COMMAND + " (validate --explain)",
        "lunge_ocp.inputs.output": "after the arguments are parsed: --help and argument errors "
        "load neither pydantic nor the problem loader (~0.4 s)",
        "lunge_ocp.inputs.problem": "after the arguments are parsed: --help and argument "
        "errors load neither pydantic nor the problem loader (~0.4 s)",
        "lunge_ocp.inputs.schema": _COMMAND + " (schema: the pydantic models)",
        "lunge_ocp.core.parameter_sets": _COMMAND + " (sets, reproduce: the installed sets)",
    },
}
