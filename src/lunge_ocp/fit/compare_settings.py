"""The settings of ``fit-records --compare-optimal`` that its parser shows (a leaf module:
``lunge-ocp fit-records --help`` reads them without loading the solver)."""

from __future__ import annotations

__all__ = ["GAIN_MARGIN", "THRUST_MODES"]

#: Upper bound of the free shove gain, as a multiple of the larger fitted gain.  1: the
#: smallest bound that contains the fitted lunge.  The optimum is bang-bang (the gain at
#: its bound, then 0), so J_optimal falls as the bound widens: the ratio at margin 1 is the
#: least over every bound containing the fitted gains — a whale that never pushed harder
#: than it did could have saved at least that much.
GAIN_MARGIN = 1.0
#: ``prescribed``: thrust as in the fit; ``free``: per interval within [0, max prescribed].
THRUST_MODES = ("prescribed", "free")
