"""The BLFm fitted to measured lunges, beside baselines, in and out of sample.

* :mod:`.tag_records` reads a records file by its column schema (:data:`CHANNELS`);
* :mod:`.opening` finds mouth opening in a speed trace (a registry of rules);
* :mod:`.config` reads the problem file's ``fit:`` section (fill, opening, variants);
* :mod:`.lunge` fits one lunge by one BLFm model (in sample and forecast);
* :mod:`.predict` replays the fits and predicts out of sample with the simulator;
* :mod:`.baselines` the referee's baselines (logistic decline, empirical template);
* :mod:`.results` the typed results;
* :mod:`.run` fits every lunge by every model and writes the output folder;
* :mod:`.fit_figures` draws the figures.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["FitSetup", "fit_lunge", "find_opening", "Lunge", "read_records", "fit_records"]

#: Re-exports, loaded on first access (PEP 562): a command's parser reads a constant of
#: ``fit.opening`` without loading the solver (CasADi, scipy); see ``core/lazy.py``.
_EXPORTS = {"FitSetup": "lunge", "fit_lunge": "lunge", "find_opening": "opening",
            "fit_records": "run", "Lunge": "tag_records", "read_records": "tag_records"}


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = _EXPORTS[name]
    if module == "lunge":
        mod = importlib.import_module("lunge_ocp.fit.lunge")
    elif module == "opening":
        mod = importlib.import_module("lunge_ocp.fit.opening")
    elif module == "run":
        mod = importlib.import_module("lunge_ocp.fit.run")
    else:
        mod = importlib.import_module("lunge_ocp.fit.tag_records")
    return getattr(mod, name)
