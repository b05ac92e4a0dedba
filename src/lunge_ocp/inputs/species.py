"""Rorqual species from body length: allometric parameter sets and the rules deriving the inputs.

A problem file may say ``whale: {species: humpback, length_m: 13.0}``; the
loader then calls :func:`resolve_whale` on the merged raw mapping, which
writes every whale input the BLFm needs and records, under
``whale.derived``, each value with its formula and source.

*Which whale is scaled from.*  The file's own ``extends`` chain: the whale
the layers *above* the one naming the species describe (for the shipped
presets the paper's fin whale, ``potvin2009/base.yaml``: fin, 20 m).  A
quantity measured per species (mass, mandible, ventral-groove length,
bizygomatic skull width, mouth-open duration) is taken from the species' own
measurements; one that is not (frontal area, the mouth curve's size, the
thrust, an optimal-control file's thrust bound and suction buffer) is the
reference whale's value times an allometric ratio of the two whales and is
labelled "derived (no measurement)" in ``whale.derived``.  So the paper's
whale at its own species and length differs from the preset of that species
only where the measurements differ from the paper's numbers.

*Which lengths.*  Each species is accepted from its length at weaning (the
smallest whale that feeds itself) to its largest measured adults
(:attr:`SpeciesAllometry.length_range_m`; each end with its source, or
labelled ASSUMPTION where none was found); a length outside is refused.  The
published coefficients come without the lengths they were fitted on (the
package that carries them holds slopes and intercepts only);
``whale.derived["length_check"]`` (shown by ``validate --explain`` and in
every summary) says so, and warns when a length lies outside a fitted range
once one is entered (:attr:`SpeciesAllometry.fitted_range_m`).

*What is explicit.*  A field written in the layer that names the species (or
its length), in any file that extends it, or by ``--set``, wins over the
derived one; fields inherited from above that layer are replaced.

The numbers here are published measurements of rorquals in general (sources
in each entry), not any one whale of a problem file.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..core.nested_mappings import get_by_path, merge_mappings, set_by_path
from ..physics.morphology import MouthArea

__all__ = [
    "Power",
    "SpeciesAllometry",
    "AllometrySet",
    "ALLOMETRY_SETS",
    "SPECIES",
    "SpeciesError",
    "resolve_whale",
    "derive_whale",
    "capacity_check",
    "DERIVED_PATHS",
    "explain",
    "explain_markdown",
    "whale_label",
    "length_table_markdown",
]


class SpeciesError(ValueError):
    """A species declaration that cannot be resolved: ``field``, ``value``, ``expected``."""

    def __init__(self, field: str, value: Any, expected: str):
        self.field, self.value, self.expected = field, value, expected
        super().__init__(f"{field} = {value!r}: expected {expected}")


@dataclass(frozen=True)
class Power:
    """``y = 10^a · L^b`` (``L`` total body length in m)."""

    b: float
    a: float

    def __call__(self, length: float) -> float:
        return 10.0**self.a * length**self.b

    def formula(self, unit: str) -> str:
        return f"10^{self.a:g} · L^{self.b:g} {unit}"


@dataclass(frozen=True)
class MouthOpen:
    """A measured median mouth-open duration (mouth opening to closure) at a body length."""

    duration_s: float
    length_m: float
    source: str


@dataclass(frozen=True)
class SpeciesAllometry:
    """One species of an allometric parameter set."""

    name: str
    latin: str
    body_mass_kg: Power
    engulfment_capacity_kg: Power
    mandible_m: Power
    ventral_groove_m: Power
    #: Bizygomatic (skull) width, m.
    bizygomatic_m: Power
    #: Lengths (m) the species reaches, from weaned young to the largest adults.
    length_range_m: tuple[float, float]
    #: Where each end of :attr:`length_range_m` comes from (lower end, upper end).
    length_sources: tuple[str, str]
    #: Typical adult length (m) of the shipped preset.
    typical_length_m: float
    mouth_open: MouthOpen | None = None
    #: Lengths (m) the regressions were fitted on, when the source gives them.
    fitted_range_m: tuple[float, float] | None = None

    @property
    def length_source(self) -> str:
        """Both ends of :attr:`length_range_m` with their sources, on one line."""
        (lo, hi), (lo_src, hi_src) = self.length_range_m, self.length_sources
        return f"lower end {lo:g} m: {lo_src}; upper end {hi:g} m: {hi_src}"


@dataclass(frozen=True)
class AllometrySet:
    """A registry entry named after its sources: species allometries, the scaling of mouth time."""

    name: str
    source: str
    species: Mapping[str, SpeciesAllometry]
    #: Where the mouth-open durations come from.
    time_source: str
    #: Exponent of the pooled scaling of engulfed volume with L (a check, not an input).
    volume_exponent: float

    @property
    def time_fit(self) -> Power:
        """Mouth-open duration ``D = 10^a L^b`` (s): least squares in log10 through the
        species' measured medians (an across-species fit; no within-species scaling of
        mouth-open time is measured)."""
        pts = [(m.length_m, m.duration_s) for m in
               (sp.mouth_open for sp in self.species.values()) if m is not None]
        x = [math.log10(L) for L, _ in pts]
        y = [math.log10(d) for _, d in pts]
        xm, ym = sum(x) / len(x), sum(y) / len(y)
        b = (sum((xi - xm) * (yi - ym) for xi, yi in zip(x, y))
             / sum((xi - xm) ** 2 for xi in x))
        return Power(b, ym - b * xm)

    @property
    def time_fit_lengths_m(self) -> tuple[float, float]:
        """The shortest and longest of the lengths :attr:`time_fit` was fitted on (m)."""
        lengths = [sp.mouth_open.length_m for sp in self.species.values() if sp.mouth_open]
        return min(lengths), max(lengths)

    @property
    def time_exponent(self) -> float:
        """The exponent of :attr:`time_fit`, used within a species (about 0.90)."""
        return self.time_fit.b


_KR2018 = ("Kahane-Rapport & Goldbogen 2018, J Morphol 279:1256-1268 "
           "(y = 10^a L^b; table of the R package rorqual.morpho, MIT)")
_KR2020 = "Kahane-Rapport et al. 2020, J Exp Biol 223:jeb224196 (video-tag medians)"
#: Each species' lengths: ``(lower end m, its source, upper end m, its source)``.  The lower
#: end is the length at weaning (the smallest whale that feeds itself, so the smallest that
#: lunges), the upper end the largest measured adult (where none was found, the top of the
#: adult lengths a source gives, and the text says so); each says where it comes from, and
#: an end no source gives is labelled ASSUMPTION with the reason for its value.
_LENGTHS: dict[str, tuple[float, str, float, str]] = {
    "blue": (
        16.0, "'young are weaned after seven or eight months, usually after attaining a "
              "length of 16 m' (Animal Diversity Web account of Balaenoptera musculus); "
              "'weaned at about 16 and 12 m' for blue and fin whales (Mackintosh & Wheeler "
              "1929, as quoted in a Discovery Reports study of sperm-whale growth)",
        29.9, "'at up to 29.9 metres (98 ft) in length' (Infogalactic 'Blue whale'); 'the "
              "longest scientifically measured individual blue whale was 30 metres (98 ft)' "
              "(Wikipedia 'Blue whale' as copied on homeicon.info), whaling-record lengths "
              "above 30.5 m held suspect there"),
    "fin": (
        11.0, "weaned at 11-13 m after 6-7 months' suckling (Institute of Marine Research, "
              "Norway, species page 'Fin whale', 2019); about 12 m (Mackintosh & Wheeler "
              "1929, as quoted for the blue whale)",
        25.9, "a 25.9 m (85 ft) female, its length confirmed by the whaling inspector "
              "F. A. Spencer (Southern Princess, 1936-38) (Wikipedia 'Fin whale' as copied on "
              "liquisearch.com); the "
              "longest measured by Mackintosh & Wheeler 1929 was 24.5 m, the longest reported "
              "27.3 m"),
    "humpback": (
        8.0, "approximately 8 to 10 m at independence (Clapham, Wetmore, Smith & Mead 1999, "
             "'Length at birth and at independence in humpback whales', J Cetacean Res "
             "Manage 1:141-146)",
        17.0, "'total length 1500-1700 cm' (15-17 m; Mittermeier & Wilson 2014, Handbook of "
              "the Mammals of the World 4, Lynx Edicions, 'Humpback Whale'): the top of the "
              "adult lengths, no larger measured one found (an older Wikipedia revision's "
              "single recorded 19 m specimen is not adopted)"),
    "minke": (
        4.6, "Antarctic minke calves weaned at 4.6 m after about six months' lactation "
             "(whalewatcher.eu, 'Antarctic Minke Whale'); no weaning length found for the "
             "common minke (born at 2.4-2.8 m)",
        10.7, "reported maximum lengths 9.1-10.7 m for females, 8.8-9.8 m for males "
              "(Wikipedia 'Minke whale' as copied on liquisearch.com); the longest Antarctic "
              "minke measured off South Africa 10.6 m (whalewatcher.eu)"),
    "brydes": (
        7.1, "ASSUMPTION, no weaning length found: about twice the birth length of 3.4-4 m "
             "(Whale Trail South Africa, 'Bryde's whale'), as the calves of the large "
             "rorquals about double their length while nursing (New Bedford Whaling Museum, "
             "'Reproduction and growth'); nursed for 6-12 months (whalewatcher.eu, 'Bryde's "
             "Whale')",
        16.5, "'measure between 11 and 16.5 meters' (Soleil Excursions, 'Bryde's whale', "
              "citing the Agoa marine-mammal sanctuary): the top of the adult lengths, no "
              "measured maximum found (others give adults 11.5-14.5 m, Whale Trail South "
              "Africa, and about 14 m at most in the western North Atlantic, Caldwell et al., "
              "'Whales, dolphins, and porpoises of the western North Atlantic')"),
    "sei": (
        8.0, "weaned at 6-9 months at 8-9 m (Whale Spotter Australia, 'Sei whale')",
        20.0, "'the largest known sei whale measured 20 meters' (Shefferly 1999, Animal "
              "Diversity Web, 'Balaenoptera borealis'); 'total length 1700-2000 cm', 20 m in "
              "Antarctic waters (Mittermeier & Wilson 2014, Handbook of the Mammals of the "
              "World 4, 'Sei Whale')"),
}


def _allometry(name: str, latin: str, mass: Power, capacity: Power, mandible: Power,
               vgb: Power, bizygomatic: Power, typical: float,
               mouth_open: MouthOpen | None = None) -> SpeciesAllometry:
    lo, lo_source, hi, hi_source = _LENGTHS[name]
    return SpeciesAllometry(name, latin, mass, capacity, mandible, vgb, bizygomatic, (lo, hi),
                            (lo_source, hi_source), typical, mouth_open)


ALLOMETRY_SETS: dict[str, AllometrySet] = {
    "kahane_rapport2018": AllometrySet(
        name="kahane_rapport2018",
        source=_KR2018,
        species={
            "blue": _allometry(
                "blue", "Balaenoptera musculus", Power(3.3346, 0.3129), Power(3.6671, -0.0147),
                Power(1.3669, -1.2199), Power(1.1752, -0.4807), Power(1.125, -1.11125), 22.5,
                MouthOpen(4.4, 22.5, _KR2020)),
            "fin": _allometry(
                "fin", "Balaenoptera physalus", Power(2.595, 1.2839), Power(3.5488, 0.1554),
                Power(1.2449, -1.0260), Power(1.1571, -0.4568), Power(1.14685, -1.15882),
                20.0, MouthOpen(3.0, 18.5, _KR2020)),
            "humpback": _allometry(
                "humpback", "Megaptera novaeangliae", Power(2.3373, 1.8535),
                Power(3.2460, 0.8584), Power(1.1621, -0.8340), Power(1.1634, -0.4125),
                Power(0.92087, -0.69221), 13.0, MouthOpen(1.7, 11.4, _KR2020)),
            "minke": _allometry(
                "minke", "Balaenoptera bonaerensis / acutorostrata", Power(1.8454, 2.1399),
                Power(3.1115, 0.6966), Power(0.9761, -0.6997), Power(1.2145, -0.5192),
                Power(0.9867, -0.9435), 8.5, MouthOpen(1.8, 8.1, _KR2020)),
            "brydes": _allometry(
                "brydes", "Balaenoptera edeni / brydei", Power(2.7429, 1.0765),
                Power(3.1206, 0.6060), Power(1.0478, -0.8347), Power(1.0896, -0.3598),
                Power(1.0944, -1.037), 13.5),
            "sei": _allometry(
                "sei", "Balaenoptera borealis", Power(2.4238, 1.4772), Power(3.0556, 0.7718),
                Power(1.1564, -0.9105), Power(0.9328, -0.1832), Power(0.96693, -0.93223),
                15.0),
        },
        time_source=("species' median mouth-open durations, " + _KR2020 + "; within a "
                     "species scaled by the exponent of the least-squares log-log fit "
                     "through those medians (an across-species fit, computed here: no "
                     "within-species measurement)"),
        volume_exponent=3.57,
    ),
}

#: Species names (of the default set) a problem file may give as ``whale.species``.
SPECIES: tuple[str, ...] = tuple(ALLOMETRY_SETS["kahane_rapport2018"].species)

#: Problem-file paths the resolution derives (unless given explicitly).
DERIVED_PATHS: tuple[str, ...] = (
    "whale.mass_kg",
    "whale.jaw_length_m",
    "whale.fill_length_m",
    "whale.frontal_area_m2",
    "whale.skull_width_m",
    "whale.ventral_length_max_m",
    "mouth.area_polynomial_m2",
    "mouth.area_table",
    "mouth.time_scale",
    "thrust.opening_N",
    "thrust.closing_N",
    "initial.buffer_mass_kg",
    "ocp.controls.thrust.bounds_N",
    "ocp.constraints.wall_mass.kg",
    "ocp.solver.replay_dt_s",
)

#: The thrust bound of an optimal-control file (scaled like the thrust).
THRUST_BOUNDS = "ocp.controls.thrust.bounds_N"
#: The replay step of an optimal-control file (scaled with the mouth clock).
REPLAY_DT = "ocp.solver.replay_dt_s"

#: ``whale.derived`` entries that are checks, not inputs.
CHECK_ENTRIES = ("engulfment_capacity_kg", "length_check")

_ABSENT = object()


def _has(data: Mapping[str, Any], dotted: str) -> bool:
    return get_by_path(data, dotted, _ABSENT) is not _ABSENT


def _names_whale(layer: Mapping[str, Any]) -> bool:
    return _has(layer, "whale.species") or _has(layer, "whale.length_m")


def mouth_open_duration(s: AllometrySet, species: str, length_m: float) -> tuple[float, str]:
    """Median mouth-open duration (s) of ``species`` at ``length_m``, and how it was obtained.

    The species' own measured median, scaled to ``length_m`` with the exponent
    of :attr:`AllometrySet.time_fit`; a species without a measurement (Bryde's,
    sei) borrows that across-species fit itself, and says so.
    """
    fit = s.time_fit
    m = s.species[species].mouth_open
    if m is None:
        return fit(length_m), (f"{fit.formula('s')}: BORROWED, no measurement for {species}: "
                               "the across-species fit through the measured species' medians")
    b = fit.b
    d = m.duration_s * (length_m / m.length_m) ** b
    return d, (f"{m.duration_s:g} s · (L/{m.length_m:g} m)^{b:.3g}: the {species} median, "
               f"scaled by the exponent of the across-species fit {fit.formula('s')}")


def length_check(s: AllometrySet, species: str, length_m: float) -> dict[str, Any]:
    """Where ``length_m`` lies against the species' range and the fits' fitted lengths.

    Two fits are checked: the species' allometric regressions (their fitted lengths,
    :attr:`SpeciesAllometry.fitted_range_m`, when published) and, for a species that
    borrows it (no mouth-open measurement of its own), the across-species mouth-open
    fit :attr:`AllometrySet.time_fit`, fitted on the measured species' median lengths.

    Returns
    -------
    ``{"value", "formula", "source"}`` (a ``whale.derived`` entry): ``formula``
    holds one ``WARNING`` per fit the length lies outside of, or says that the
    source does not give the lengths a fit was fitted on.
    """
    sp = s.species[species]
    lo, hi = sp.length_range_m
    fitted = sp.fitted_range_m
    if fitted is None:
        note = ("the lengths the regressions were fitted on are not published with the "
                "coefficients (rorqual.morpho's data-raw/ols.xlsx: species, measure, slope "
                "and intercept only, no specimen table): near either end of the range the "
                "allometry may be extrapolated")
    elif not fitted[0] <= length_m <= fitted[1]:
        note = (f"WARNING: {length_m:g} m lies outside the lengths the regressions were "
                f"fitted on ({fitted[0]:g}-{fitted[1]:g} m): extrapolated")
    else:
        note = f"inside the fitted lengths {fitted[0]:g}-{fitted[1]:g} m"
    if sp.mouth_open is None:
        t_lo, t_hi = s.time_fit_lengths_m
        if not t_lo <= length_m <= t_hi:
            note += (f"; WARNING: {length_m:g} m lies outside the lengths the borrowed "
                     f"mouth-open fit was fitted on ({t_lo:g}-{t_hi:g} m, the measured "
                     "species' medians): its mouth-open time is extrapolated")
    return {"value": float(length_m),
            "formula": f"{species} whales live at {lo:g}-{hi:g} m; {note}",
            "source": sp.length_source}


def length_table_markdown(allometry: str = "kahane_rapport2018") -> str:
    """The species' accepted lengths with the source of each end (the species page's table).

    Parameters
    ----------
    allometry : key of :data:`ALLOMETRY_SETS`

    Returns
    -------
    A markdown table, one row per species: the range, where each end comes from, and
    the lengths the regressions were fitted on (or that the source does not give them).
    """
    rows = ["| species | accepted lengths (m) | lower end: length at weaning | "
            "upper end: largest adult | lengths the regressions were fitted on |",
            "|---|---|---|---|---|"]
    for name, sp in ALLOMETRY_SETS[allometry].species.items():
        (lo, hi), (lo_src, hi_src) = sp.length_range_m, sp.length_sources
        fitted = (f"{sp.fitted_range_m[0]:g}-{sp.fitted_range_m[1]:g} m" if sp.fitted_range_m
                  else "not published")
        rows.append(f"| {name} | {lo:g}-{hi:g} | {lo:g} m: {lo_src} | {hi:g} m: {hi_src} | "
                    f"{fitted} |")
    return "\n".join(rows)


def _number(data: Mapping[str, Any], path: str) -> float:
    value = get_by_path(data, path, None)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SpeciesError(path, value, "a number in the whale the species is scaled from "
                           "(extends a file that gives it, e.g. potvin2009/base.yaml)")
    return float(value)


def _species_and_length(data: Mapping[str, Any], s: AllometrySet, what: str
                        ) -> tuple[str, float]:
    name = get_by_path(data, "whale.species", None)
    if not isinstance(name, str) or name not in s.species:  # a list is not hashable
        raise SpeciesError("whale.species", name, f"one of {', '.join(s.species)} ({what})")
    length = get_by_path(data, "whale.length_m", None)
    if isinstance(length, bool) or not isinstance(length, (int, float)) \
            or not math.isfinite(length):
        raise SpeciesError("whale.length_m", length, f"the total body length in m ({what})")
    lo, hi = s.species[name].length_range_m
    if not lo <= length <= hi:
        raise SpeciesError("whale.length_m", length,
                           f"a length where {name} whales live, {lo:g}-{hi:g} m, from weaned "
                           f"young to the largest adults ({what})")
    return name, float(length)


def _mouth_curve(data: Mapping[str, Any]) -> MouthArea | None:
    """The mouth curve a raw mapping gives (table or polynomial), or ``None``."""
    table = get_by_path(data, "mouth.area_table", None)
    try:
        if isinstance(table, Mapping):
            return MouthArea.from_table(table["t_s"], table["area_m2"])
        poly = get_by_path(data, "mouth.area_polynomial_m2", None)
        if isinstance(poly, list):
            return MouthArea.from_polynomial(poly)
    except (ValueError, TypeError, KeyError):
        return None  # validation reports the curve's fault itself
    return None


def derive_whale(reference: Mapping[str, Any], species: str, length_m: float,
                 allometry: str = "kahane_rapport2018", mouth: MouthArea | None = None
                 ) -> dict[str, dict[str, Any]]:
    """Every derived input of ``species`` at ``length_m``, scaled from ``reference``.

    Parameters
    ----------
    reference : a resolved raw problem mapping naming ``whale.species`` and
        ``whale.length_m`` and giving every input below (the whale to scale from)
    species, length_m : the whale to derive
    allometry : key of :data:`ALLOMETRY_SETS`
    mouth : the mouth curve ``P`` the whale will have, when given explicitly (for τ);
        default: the reference's

    Returns
    -------
    ``{path: {"value", "formula", "source"}}`` for :data:`DERIVED_PATHS`
    (those the reference has), plus ``engulfment_capacity_kg`` (a check).
    """
    s = ALLOMETRY_SETS[allometry]
    ref_name, ref_len = _species_and_length(reference, s, "of the whale scaled from")
    sp, ref = s.species[species], s.species[ref_name]
    L, Lr = float(length_m), ref_len
    src = s.source
    ref_tag = f"{ref_name} {Lr:g} m"
    out: dict[str, dict[str, Any]] = {}

    def put(path: str, value: Any, formula: str, source: str) -> None:
        out[path] = {"value": value, "formula": formula, "source": source}

    mass = sp.body_mass_kg(L)
    put("whale.mass_kg", mass, "Mc = " + sp.body_mass_kg.formula("kg"), f"{src}: body mass")
    mand = sp.mandible_m(L)
    put("whale.jaw_length_m", mand, "Ljaw = mandible length = " + sp.mandible_m.formula("m"),
        f"{src}: mandible (the paper takes Ljaw = L_palate)")
    vgb = sp.ventral_groove_m(L)
    put("whale.fill_length_m", vgb - mand,
        f"L_fill = L_VGB − L_mandible = {sp.ventral_groove_m.formula('m')} − "
        f"{sp.mandible_m.formula('m')}",
        f"{src}: ventral-groove blubber and mandible lengths; the paper's "
        "L_fill = L_long_max − L_palate")
    # Unmeasured inputs: the reference whale's value times an allometric ratio.
    girth = (mass / L) / (ref.body_mass_kg(Lr) / Lr)
    head = mand / ref.mandible_m(Lr)
    area = _number(reference, "whale.frontal_area_m2") * girth
    put("whale.frontal_area_m2", area,
        f"Ac1 = Ac1_ref · (Mc/L) / (Mc_ref/L_ref), Mc from the allometry ({ref_tag})",
        "derived (no measurement): scaled from the reference whale, mean cross-section "
        "∝ body volume / length")
    put("whale.skull_width_m", sp.bizygomatic_m(L),
        "w = bizygomatic width = " + sp.bizygomatic_m.formula("m"),
        f"{src}: bizygomatic skull width (measured)")
    vmax = get_by_path(reference, "whale.ventral_length_max_m", None)
    if vmax is not None:
        put("whale.ventral_length_max_m", float(vmax) * vgb / ref.ventral_groove_m(Lr),
            f"L_ventral_max = ref · L_VGB / L_VGB,ref ({ref_tag})",
            "derived (no measurement): scaled from the reference whale with the ventral "
            "grooves")
    elif _has(reference, "whale.ventral_length_max_m"):
        put("whale.ventral_length_max_m", None, "null, as in the reference whale",
            "the ventral-outline stop stays off")
    poly = get_by_path(reference, "mouth.area_polynomial_m2", None)
    table = get_by_path(reference, "mouth.area_table", None)
    if table is not None:
        t_ref = dict(table)
        t_ref["area_m2"] = [float(a) * head**2 for a in table["area_m2"]]
        put("mouth.area_table", t_ref,
            f"Ac = Ac_ref · (L_mandible / L_mandible,ref)^2 at the same t/τ ({ref_tag})",
            "derived (no measurement): scaled from the reference whale, mouth area grows "
            "with the head's size squared")
    elif poly is not None:
        put("mouth.area_polynomial_m2", [float(c) * head**2 for c in poly],
            f"c_k = c_k,ref · (L_mandible / L_mandible,ref)^2 ({ref_tag}); "
            "Ac(t) = Σ c_k (t/τ)^k",
            "derived (no measurement): scaled from the reference whale, mouth area grows "
            "with the head's size squared")
    curve = mouth if mouth is not None else _mouth_curve(reference)
    ref_curve = _mouth_curve(reference)
    if curve is not None:
        d, how = mouth_open_duration(s, species, L)
        dt_ref = get_by_path(reference, REPLAY_DT, None)
        tau_ref = get_by_path(reference, "mouth.time_scale", None)
        if isinstance(dt_ref, (int, float)) and isinstance(tau_ref, (int, float)) \
                and ref_curve is not None:
            # The replay resolves the lunge in the whale's own clock (dynamic similarity, as
            # the shove-gain bounds): a mouth that closes r times sooner gets r times the steps.
            t_ref = ref_curve.t_close * float(tau_ref)
            put(REPLAY_DT, float(dt_ref) * d / t_ref,
                f"dt = dt_ref · t_close / t_close,ref = {dt_ref:g} s · {d:.3g} s / {t_ref:.3g} s "
                f"({ref_tag})", "numerics, not a whale input: the replay's steps per mouth "
                "clock of the reference file")
        put("mouth.time_scale", d / curve.t_close,
            f"τ = D(L) / t_close of the mouth curve P, D = {how} = {d:.3g} s, "
            f"t_close(P) = {curve.t_close:.3g} s",
            f"{s.time_source}: the mouth closes after the species' median mouth-open time "
            "at this length" + (" (BORROWED for this species)" if sp.mouth_open is None
                                else ""))
    thrust_rule = ("derived (no measurement): scaled from the reference whale, the thrust "
                   "that balances the body's drag at a size-independent lunge speed (≈ 4 m/s; "
                   "Gough et al. 2022, Integr Org Biol) grows with the frontal area")
    for name in ("opening_N", "closing_N"):
        path = f"thrust.{name}"
        if _has(reference, path):
            put(path, _number(reference, path) * girth,
                f"T = T_ref · Ac1 / Ac1_ref ({ref_tag})", thrust_rule)
    # An optimal-control file's thrust bound: the same rule as the thrust itself.
    bounds = get_by_path(reference, THRUST_BOUNDS, None)
    if isinstance(bounds, Mapping):
        put(THRUST_BOUNDS, {k: [float(x) * girth for x in v] for k, v in bounds.items()},
            f"T_max = T_max,ref · Ac1 / Ac1_ref ({ref_tag})", thrust_rule)
    # The suction buffer (and the wall-mass threshold set to it): the same fraction of the
    # species' engulfment capacity as the reference whale's.
    cap_ratio = sp.engulfment_capacity_kg(L) / ref.engulfment_capacity_kg(Lr)
    for path in ("initial.buffer_mass_kg", "ocp.constraints.wall_mass.kg"):
        value = get_by_path(reference, path, None)
        if isinstance(value, (int, float)) and not isinstance(value, bool) and value:
            put(path, float(value) * cap_ratio,
                f"M = M_ref · capacity / capacity_ref ({ref_tag}; capacity from the allometry)",
                "derived (no measurement), an ASSUMPTION: the buffer is the same fraction of "
                "the engulfment capacity as the reference whale's")
    put("engulfment_capacity_kg", sp.engulfment_capacity_kg(L),
        "capacity = " + sp.engulfment_capacity_kg.formula("kg"),
        f"{src}: engulfment capacity (a check on Mw at fill, not an input; the BLFm's "
        "'full' is L = L_fill, a length, so the water it holds then comes from the "
        "dynamics, and the summary's engulfment_capacity fraction reports the gap)")
    out["length_check"] = length_check(s, species, L)
    return out


def resolve_whale(raw: Mapping[str, Any], layers: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """``raw`` with the whale of ``whale.species``/``whale.length_m`` derived (see module doc).

    Parameters
    ----------
    raw : the merged raw problem mapping (``extends`` chain and ``--set`` applied)
    layers : the mappings ``raw`` was merged from, root first (``--set`` last)

    Returns
    -------
    A new mapping; unchanged when no layer names a species or length.  Raises
    :class:`SpeciesError` on an unknown species or a length out of its range.
    """
    named = [i for i, layer in enumerate(layers) if _names_whale(layer)]
    if not named or get_by_path(raw, "whale.species", None) is None:
        return dict(raw)
    k = named[-1]
    allometry = get_by_path(raw, "whale.allometry", "kahane_rapport2018")
    if allometry not in ALLOMETRY_SETS:
        raise SpeciesError("whale.allometry", allometry, "one of " + ", ".join(ALLOMETRY_SETS))
    s = ALLOMETRY_SETS[allometry]
    species, length = _species_and_length(raw, s, "the whale to derive")
    explicit = {p for p in DERIVED_PATHS if any(_has(ly, p) for ly in layers[k:])}
    out = copy.deepcopy(dict(raw))
    whale = out.get("whale")
    if isinstance(whale, dict):
        whale.pop("derived", None)
    if k == 0:
        reference: Mapping[str, Any] | None = None
    else:
        above: dict[str, Any] = {}
        for layer in layers[:k]:
            above = merge_mappings(above, layer)
        reference = resolve_whale(above, layers[:k])
    mouth_given = {p for p in ("mouth.area_polynomial_m2", "mouth.area_table") if p in explicit}
    curve = _mouth_curve(raw) if mouth_given else None
    derived = derive_whale(reference, species, length, allometry, curve) \
        if reference is not None else _direct_only(s, species, length, curve)
    record: dict[str, dict[str, Any]] = {}
    for path, entry in derived.items():
        if path in CHECK_ENTRIES:
            record[path] = entry
        elif path in explicit:
            record[path] = {"value": get_by_path(out, path, None), "formula": "given explicitly",
                            "source": "the problem file or --set"}
        elif path.startswith("mouth.area_") and mouth_given:
            pass  # a mouth curve given in either form replaces the derived one
        else:
            set_by_path(out, path, entry["value"])
            record[path] = entry
    # One form of the mouth curve: the explicit one, else the derived one.
    forms = ("mouth.area_polynomial_m2", "mouth.area_table")
    chosen = mouth_given or {p for p in forms if p in record}
    for path in forms if chosen else ():
        if path not in chosen and get_by_path(out, path, None) is not None:
            set_by_path(out, path, None)
    set_by_path(out, "whale.derived", record)
    return out


def _direct_only(s: AllometrySet, species: str, length: float, curve: MouthArea | None
                 ) -> dict[str, dict[str, Any]]:
    """Without a reference whale, only the directly measured inputs (and the capacity check)."""
    ref = {"whale": {"species": species, "length_m": length, "frontal_area_m2": 1.0,
                     "skull_width_m": 1.0}}
    full = derive_whale(ref, species, length, s.name, curve)
    keep = ("whale.mass_kg", "whale.jaw_length_m", "whale.fill_length_m", "mouth.time_scale",
            "whale.skull_width_m", *CHECK_ENTRIES)
    return {k: v for k, v in full.items() if k in keep}


def capacity_check(resolved: Mapping[str, Any], mw_kg: float) -> dict[str, float] | None:
    """Engulfed mass against the species' engulfment capacity (``None`` without a species).

    Parameters
    ----------
    resolved : the validated problem as a mapping (``Problem.resolved()``)
    mw_kg : the engulfed water mass at fill (or closure), kg

    Returns
    -------
    ``{"capacity_kg", "Mw_kg", "fraction"}``.
    """
    entry = get_by_path(resolved, "whale.derived", {}) or {}
    cap = entry.get("engulfment_capacity_kg") if isinstance(entry, Mapping) else None
    if not cap:
        return None
    c = float(cap["value"])
    return {"capacity_kg": c, "Mw_kg": float(mw_kg), "fraction": float(mw_kg) / c}


def _shown(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list):
        return "[" + ", ".join(_shown(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{k}: {_shown(x)}" for k, x in v.items()) + "}"
    return str(v)


def explain(resolved: Mapping[str, Any]) -> list[str]:
    """Lines ``path = value  [formula; source]`` for every derived whale input.

    The length check comes first, so that a warning about the length (outside
    the lengths the regressions were fitted on) is the first thing read.
    """
    derived = get_by_path(resolved, "whale.derived", {}) or {}
    lines = []
    order = sorted(derived, key=lambda k: k != "length_check")
    for path in order:
        e = derived[path]
        lines.append(f"  {path} = {_shown(e.get('value'))}\n      {e.get('formula')}\n"
                     f"      source: {e.get('source')}")
    return lines


def explain_markdown(resolved: Mapping[str, Any], reference: Mapping[str, Any]) -> str:
    """:func:`explain` as a Markdown table, each derived input beside ``reference``'s value
    at the same path (the whale the species layer scales from; ``–`` where it has none).

    Parameters
    ----------
    resolved : a resolved problem whose whale the species layer derived
    reference : the resolved problem of the reference whale

    Returns
    -------
    A markdown table: input, derived value, reference value, formula, source.
    """
    def cell(text: Any) -> str:
        return str(text).replace("|", "\\|").replace("\n", " ")

    derived = get_by_path(resolved, "whale.derived", {}) or {}
    rows = ["| input | derived | reference | how | source |", "|---|---|---|---|---|"]
    for path, e in derived.items():
        if path == "length_check":
            continue
        ref = get_by_path(reference, path, None) if "." in path else None
        rows.append(f"| `{path}` | {cell(_shown(e.get('value')))} | "
                    f"{cell(_shown(ref)) if ref is not None else '–'} | "
                    f"{cell(e.get('formula'))} | {cell(e.get('source'))} |")
    return "\n".join(rows)


def whale_label(problem: Any) -> str:
    """Which whale a figure shows: species, length, and the ``--set`` overrides of the run.

    Parameters
    ----------
    problem : a validated problem (``None`` gives an empty label)

    Returns
    -------
    e.g. ``"humpback whale, 13 m, 28.6 t"`` or ``"fin whale, 20 m, 50 t  [--set a=1]"``.
    """
    if problem is None:
        return ""
    w = problem.whale
    parts = [f"{w.species} whale" if w.species else "whale"]
    if w.length_m:
        parts.append(f"{w.length_m:g} m")
    parts.append(f"{w.mass_kg / 1000:.3g} t")
    label = ", ".join(parts)
    sets = getattr(problem, "_overrides", ())
    if sets:
        shown = " ".join(f"--set {x}" for x in sets)
        label += f"  [{shown if len(shown) <= 80 else shown[:77] + '...'}]"
    return label
