"""Problem files: reading, ``extends`` inheritance, ``--set`` overrides, validation.

A problem file states one run.  ``extends: base.yaml`` (a path relative to
the file) or ``extends: potvin2009`` (a named set, :mod:`.parameter_sets`)
inherits everything from another file: mappings merge key by key, anything
else (numbers, lists) is replaced.  A chain is at most
:data:`~lunge_ocp.core.limits.MAX_EXTENDS` files long.  Every field has its unit in
its name and a range (the sections are :mod:`.schema`'s, re-exported here with their reference
tables); the schema holds no whale: every number that describes a whale or a
run of the paper is required and comes from a problem file (the paper's fin
whale is ``problems/potvin2009/base.yaml``).  The defaults left are neutral
(no buffer, no wall force, no stage-1 thrust) or numerical settings.

One loader serves every kind of file (:func:`load`, with a
:class:`ProblemKind`: forward here, ``ocp`` and ``sweep`` in their modules):
read the ``extends`` chain, apply ``--set``, pass the mapping through the hook
:func:`prepare_raw`, check the kind, validate.

Bad input raises :class:`ProblemError`, whose one-line message names the
file, the field path, the value and what was expected.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from ..core.errors import _NO_VALUE, ProblemError, _short  # noqa: F401 (re-exported)
from ..core.limits import MAX_EXTENDS, step_cap_message
from ..core.nested_mappings import get_by_path, merge_mappings, set_by_path
from ..core.parameter_sets import ALIASES, resolve_reference
from ..core.yaml_io import (
    MAX_FILE_BYTES,
    YamlInputError,
    check_value_size,
    parse_yaml,
    parse_yaml_bytes,
)
from .input_files import read_input_bytes
from .schema import (
    PARAMETER_PATHS,
    Problem,
    _inner_model,
    field_bounds,
    field_info,
    parameter_paths_markdown,
    parameters_with,
    schema_markdown,
    schema_reference,
)
from .species import SpeciesError, resolve_whale

__all__ = [
    "MAX_EXTENDS",
    "ProblemError",
    "Problem",
    "ProblemKind",
    "FORWARD",
    "KINDS",
    "register_kind",
    "RawProblem",
    "Layer",
    "load",
    "load_problem",
    "load_raw",
    "read_problem",
    "prepare_raw",
    "validate_raw",
    "locate_problem",
    "apply_overrides",
    "validate_problem",
    "schema_reference",
    "schema_markdown",
    "set_by_path",
    "get_by_path",
    "field_info",
    "field_bounds",
    "PARAMETER_PATHS",
    "parameters_with",
    "parameter_paths_markdown",
]


# --------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------

def _read_yaml(path: Path, shown: str) -> dict[str, Any]:
    # The inputs layer's one opener: a FIFO, a device or a folder is refused by name.
    data = read_input_bytes(path, "a problem file", MAX_FILE_BYTES + 1)
    try:
        data = parse_yaml_bytes(data)
    except YamlInputError as exc:
        where = f"line {exc.line}" if exc.line is not None else None
        raise ProblemError(shown, where, _NO_VALUE, exc.expected) from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ProblemError(shown, None, data, "a mapping of fields at the top level")
    return data


@dataclass(frozen=True)
class Layer:
    """One file of an ``extends`` chain: its path as shown and its own mapping (no ``extends``)."""

    source: str
    data: dict[str, Any]


@dataclass(frozen=True)
class RawProblem:
    """A problem file read, merged and overridden, not yet validated.

    Attributes
    ----------
    source : str
        The file as shown in messages (the resolved file when it was named by a set).
    data : dict
        The merged mapping, overrides applied, after :func:`prepare_raw`.
    layers : tuple of Layer
        The ``extends`` chain, the base-most file first and the file itself last.
    overrides : tuple of str
        The ``PATH=VALUE`` overrides applied on top.
    merged : dict or None
        The mapping before :func:`prepare_raw` (``None`` while the hook runs).
    """

    source: str
    data: dict[str, Any]
    layers: tuple[Layer, ...]
    overrides: tuple[str, ...] = ()
    merged: dict[str, Any] | None = None

    def with_values(self, values: Mapping[str, Any]) -> dict[str, Any]:
        """The mapping to validate when some fields change (a sweep row, say).

        The changes are set on the mapping *before* :func:`prepare_raw`, and the
        hook runs again, so that inputs derived from a changed field follow it.

        Parameters
        ----------
        values : mapping of str to value
            Dotted field path → value.

        Returns
        -------
        dict
        """
        base = copy.deepcopy(self.merged if self.merged is not None else self.data)
        for path, value in values.items():
            set_by_path(base, path, value)
        return prepare_raw(base, self)


def locate_problem(path: str | Path) -> Path:
    """The file a command's ``FILE`` names: a path that exists, else a named set.

    Parameters
    ----------
    path : str or pathlib.Path
        A path, or a set name of :mod:`lunge_ocp.core.parameter_sets` (``potvin2009/run1040``).

    Returns
    -------
    pathlib.Path
        ``path`` itself when no set has that name (reading it then reports it missing).
    """
    found = resolve_reference(path)
    return found if found is not None else Path(path)


def _read_chain(path: Path, _chain: tuple[Path, ...] = ()) -> tuple[Layer, ...]:
    """The ``extends`` chain of ``path``, base-most first."""
    shown = str(path)
    real = path.resolve()
    if len(_chain) >= MAX_EXTENDS:
        raise ProblemError(shown, "extends", _NO_VALUE,
                           f"an extends chain of at most {MAX_EXTENDS} files (the cap on "
                           "extends; this chain is longer)")  # fmt: skip
    if real in _chain:
        cycle = " -> ".join(p.name for p in (*_chain, real))
        raise ProblemError(shown, "extends", path.name, f"no cycle of extends ({cycle})")
    data = _read_yaml(path, shown)  # the one function that reads a file
    parent = data.pop("extends", None)
    if parent is None:
        return (Layer(shown, data),)
    if not isinstance(parent, str) or not parent:
        raise ProblemError(
            shown, "extends", parent, "the path of another problem file, or a set name"
        )
    parent_path = resolve_reference(parent, path.parent)
    if parent_path is None:
        raise ProblemError(
            shown,
            "extends",
            parent,
            "an existing problem file (relative to this file) or a named set such as "
            f"{', '.join(sorted(ALIASES))} (file not found, no set of that name)",
        )
    return (*_read_chain(parent_path, (*_chain, real)), Layer(shown, data))


def load_raw(path: str | Path) -> dict[str, Any]:
    """The file's mapping with its ``extends`` chain merged in (not yet validated).

    Parameters
    ----------
    path : str or pathlib.Path
        A problem file, or a named set.

    Returns
    -------
    dict
    """
    merged: dict[str, Any] = {}
    for layer in _read_chain(locate_problem(path)):
        merged = merge_mappings(merged, layer.data)
    return merged


def prepare_raw(data: dict[str, Any], raw: RawProblem) -> dict[str, Any]:
    """THE HOOK: transform the merged, overridden mapping before it is validated.

    Every problem, of every kind, passes here once, after ``extends`` and
    ``--set`` and before the schema sees it.  This is where inputs derived
    from other inputs are filled in (a species preset from ``whale.species``
    and ``whale.length_m``, say): ``raw.layers`` and ``raw.overrides`` tell
    which file (or override) gave each field, so that an explicit field can
    win over a derived one (:func:`lunge_ocp.inputs.species.resolve_whale`).

    Parameters
    ----------
    data : dict
        The merged mapping (a copy: may be changed in place and returned).
    raw : RawProblem
        Where it came from (``raw.data`` is ``data`` before this hook).

    Returns
    -------
    dict
        The mapping to validate.
    """
    # A species preset: whale.species and whale.length_m give the whale's inputs.
    layers = [layer.data for layer in raw.layers]
    layers.append(apply_overrides({}, raw.overrides, raw.source))
    try:
        return resolve_whale(data, layers)
    except SpeciesError as exc:
        raise ProblemError(raw.source, exc.field, exc.value, exc.expected) from None


def read_problem(path: str | Path, overrides: Sequence[str] = ()) -> RawProblem:
    """Read a problem file: ``extends`` chain, ``--set`` overrides, then :func:`prepare_raw`.

    Parameters
    ----------
    path : str or pathlib.Path
        A problem file, or a named set (``potvin2009/run1040``).
    overrides : sequence of str
        ``PATH=VALUE`` overrides, values parsed as YAML.

    Returns
    -------
    RawProblem
    """
    located = locate_problem(path)
    source = str(path) if Path(path) == located else str(located)
    layers = _read_chain(located)
    merged: dict[str, Any] = {}
    for layer in layers:
        merged = merge_mappings(merged, layer.data)
    merged = apply_overrides(merged, overrides, source)
    raw = RawProblem(source, merged, layers, tuple(overrides))
    prepared = prepare_raw(copy.deepcopy(merged), raw)
    return RawProblem(source, prepared, layers, tuple(overrides), merged)


@dataclass(frozen=True)
class ProblemKind:
    """A kind of problem file: the schema it is validated against and what marks it.

    Attributes
    ----------
    name : str
        ``forward``, ``ocp``, ``sweep``, ...
    model : type
        The pydantic model of a whole file of this kind.
    section : str or None
        The top-level key that makes a file of this kind (``ocp``, ``sweep``);
        ``None`` for a forward problem.
    command : str
        The command that takes files of this kind (named in wrong-kind errors).
    needs_whale : bool
        Whether the file must name a whale.
    check : callable or None
        ``check(problem, source)``: cross-field checks after validation, raising
        :class:`ProblemError`.
    """

    name: str
    model: type[BaseModel]
    section: str | None = None
    command: str = "simulate"
    needs_whale: bool = True
    check: Callable[[Any, str], None] | None = None


#: Kinds by name; the modules that own a kind register it (:func:`register_kind`).
KINDS: dict[str, ProblemKind] = {}


def register_kind(kind: ProblemKind) -> ProblemKind:
    """Make a kind of problem file known to the loader (for wrong-kind messages)."""
    KINDS[kind.name] = kind
    return kind


#: What a file that names no whale is told to do.
NO_WHALE_HINT = (
    "`extends: potvin2009` (the paper's fin whale) or a whale: section "
    "(mass_kg, frontal_area_m2, skull_width_m, jaw_length_m, fill_length_m) "
    "with the water, mouth, drag, thrust and initial sections; `lunge-ocp schema` lists them"
)


def _check_kind(raw: RawProblem, kind: ProblemKind) -> None:
    """One-line errors for an empty file, a file of another kind, a file with no whale."""
    data = raw.data
    if not data:
        raise ProblemError(
            raw.source, None, _NO_VALUE, f"a problem, but the file is empty: give {NO_WHALE_HINT}"
        )
    for other in KINDS.values():
        if other is kind or other.section is None or other.section not in data:
            continue
        if kind.section is None or kind.section not in data:
            raise ProblemError(
                raw.source,
                other.section,
                _NO_VALUE,
                f"a {kind.name} problem file, but this is {_article(other.name)} {other.name} "
                f"file (run `lunge-ocp {other.command} {raw.source}`)",
            )
    if kind.section is not None and kind.section not in data:
        raise ProblemError(
            raw.source,
            kind.section,
            _NO_VALUE,
            f"{_article(kind.section)} {kind.section}: section (this file is a forward problem: "
            f"run `lunge-ocp {FORWARD.command} {raw.source}`, or add the section)",
        )
    if kind.needs_whale and "whale" not in data:
        raise ProblemError(raw.source, "whale", _NO_VALUE, f"a whale: give {NO_WHALE_HINT}")


def _article(word: str) -> str:
    return "an" if word[:1] in "aeiou" else "a"


def validate_raw(raw: RawProblem, kind: ProblemKind) -> Any:
    """Validate a :class:`RawProblem` as ``kind``; raise :class:`ProblemError` on the first fault.

    Parameters
    ----------
    raw : RawProblem
        What :func:`read_problem` returned.
    kind : ProblemKind
        The kind the command expects.

    Returns
    -------
    pydantic.BaseModel
        An instance of ``kind.model`` (its ``_source`` is the file).
    """
    _check_kind(raw, kind)
    problem = validate_problem(raw.data, raw.source, kind.model)
    # Before the checks: they resolve the file's relative paths against it.
    object.__setattr__(problem, "_source", raw.source)
    object.__setattr__(problem, "_overrides", raw.overrides)  # for the figures' labels
    if kind.check is not None:
        kind.check(problem, raw.source)
    return problem


def load(path: str | Path, overrides: Sequence[str] = (), kind: ProblemKind | None = None) -> Any:
    """The one problem loader: read, merge (``extends``), override (``--set``), validate.

    Parameters
    ----------
    path : str or pathlib.Path
        A problem file, or a named set (``potvin2009/run1040``).
    overrides : sequence of str
        ``PATH=VALUE`` overrides.
    kind : ProblemKind, optional
        :data:`FORWARD` (default), or the kind of another module
        (``lunge_ocp.ocp.declaration.OCP``, ``lunge_ocp.sweep.design.SWEEP``).

    Returns
    -------
    pydantic.BaseModel
        The validated problem.
    """
    return validate_raw(read_problem(path, overrides), kind or FORWARD)


def apply_overrides(data: dict[str, Any], overrides: Sequence[str], source: str) -> dict[str, Any]:
    """Apply ``PATH=VALUE`` overrides (values parsed as YAML) to a raw mapping."""
    out = copy.deepcopy(data)
    for item in overrides:
        path, sep, text = item.partition("=")
        path = path.strip()
        if not sep or not path or any(not k for k in path.split(".")):
            raise ProblemError(source, "--set", item, "PATH=VALUE with a dotted field path")
        try:
            check_value_size(text)
            value = parse_yaml(text)
        except YamlInputError as exc:
            raise ProblemError(source, path, text,
                               f"a YAML value after '=' ({exc.expected})") from None
        try:
            set_by_path(out, path, value)
        except IndexError as exc:
            raise ProblemError(source, "--set", item, str(exc)) from None
    return out


def validate_problem(data: dict[str, Any], source: str, model: type[BaseModel] = Problem) -> Any:
    """Validate a raw mapping into ``model``; raise :class:`ProblemError` on the first fault."""
    try:
        problem = model.model_validate(data)
    except ValidationError as exc:
        raise _to_problem_error(exc, source, model) from None
    if isinstance(problem, Problem):
        _check_consistency(problem, source)
    return problem


def load_problem(
    path: str | Path, overrides: Sequence[str] = (), model: type[BaseModel] = Problem
) -> Any:
    """Load, merge, override and validate a forward problem file (:func:`load`, :data:`FORWARD`).

    >>> p = load_problem("potvin2009/run1040", ["numerics.dt_s=0.005"])

    Parameters
    ----------
    path : str or pathlib.Path
        A problem file, or a named set.
    overrides : sequence of str
        ``PATH=VALUE`` overrides.
    model : type, optional
        A subclass of :class:`Problem` to validate against instead.

    Returns
    -------
    Problem
    """
    kind = FORWARD if model is Problem else ProblemKind(model.__name__, model)
    return load(path, overrides, kind)


def _to_problem_error(exc: ValidationError, source: str, model: type[BaseModel]) -> ProblemError:
    err = exc.errors()[0]
    loc = [str(x) for x in err["loc"]]
    field = ".".join(loc) if loc else None
    kind = err["type"]
    value = err.get("input", _NO_VALUE)
    if kind == "extra_forbidden":
        allowed = _allowed_keys(model, loc[:-1])
        return ProblemError(
            source,
            field,
            _NO_VALUE,
            f"a known key (unknown key; allowed here: {', '.join(allowed)})",
        )
    if kind == "missing":
        return ProblemError(source, field, _NO_VALUE, "this field (it is required)")
    msg = err["msg"]
    for prefix in ("Input should be ", "Value error, "):
        if msg.startswith(prefix):
            msg = msg[len(prefix) :]
    msg = msg[:1].lower() + msg[1:]
    return ProblemError(source, field, value, msg)


def _allowed_keys(model: type[BaseModel], loc: list[str]) -> list[str]:
    node: Any = model
    for key in loc:
        if isinstance(node, type) and issubclass(node, BaseModel) and key in node.model_fields:
            node = _inner_model(node.model_fields[key].annotation)
        elif key.isdigit():
            continue
        else:
            return []
    if isinstance(node, type) and issubclass(node, BaseModel):
        return sorted(node.model_fields)
    return []



def _check_consistency(p: Problem, source: str) -> None:
    """Checks that involve several fields; each names the field to change."""
    m = p.mouth
    if m.area_table is not None:
        t, a = m.area_table.t_s, m.area_table.area_m2
        if len(t) != len(a):
            raise ProblemError(
                source,
                "mouth.area_table.area_m2",
                a,
                f"as many values as mouth.area_table.t_s ({len(t)})",
            )
        if any(t2 <= t1 for t1, t2 in zip(t, t[1:])) or t[0] != 0:
            raise ProblemError(source, "mouth.area_table.t_s", t, "strictly ascending times from 0")
        if min(a) < 0 or max(a) <= 0:
            raise ProblemError(source, "mouth.area_table.area_m2", a, "areas ≥ 0, some > 0")
    elif m.area_polynomial_m2 is None:
        raise ProblemError(
            source, "mouth.area_polynomial_m2", None, "coefficients, or a mouth.area_table"
        )
    try:
        mouth = p.mouth_area()
    except ValueError as exc:
        raise ProblemError(
            source,
            "mouth.area_polynomial_m2",
            m.area_polynomial_m2,
            f"a mouth that opens and closes ({exc})",
        ) from None
    dt = p.numerics.dt_s
    span = (p.pre_engulfment.duration_s if p.has_pre else 0.0) + (
        mouth.t_close if p.has_engulfment else 0.0)
    too_many = step_cap_message(span, dt)
    if too_many:
        raise ProblemError(source, "numerics.dt_s", dt, too_many)
    sched = p.thrust.pre_engulfment
    if len(sched.start_s) != len(sched.force_N):
        raise ProblemError(
            source,
            "thrust.pre_engulfment.force_N",
            sched.force_N,
            f"as many values as thrust.pre_engulfment.start_s ({len(sched.start_s)})",
        )
    if sched.start_s[0] != 0 or any(b <= a for a, b in zip(sched.start_s, sched.start_s[1:])):
        raise ProblemError(
            source,
            "thrust.pre_engulfment.start_s",
            sched.start_s,
            "strictly ascending start times, the first 0",
        )
    if p.has_pre and p.pre_engulfment is None:
        raise ProblemError(
            source, "pre_engulfment.duration_s", _NO_VALUE,
            "this field when phases include pre_engulfment (the length of stage 1)",
        )  # fmt: skip
    if p.has_pre and p.pre_engulfment is not None and dt > p.pre_engulfment.duration_s:
        raise ProblemError(
            source,
            "numerics.dt_s",
            dt,
            f"at most the stage-1 duration ({p.pre_engulfment.duration_s:g} s)",
        )
    if p.has_engulfment:
        tau = m.time_scale
        t_max, t_close = tau * mouth.t_max, tau * mouth.t_close
        shortest = min(t_max, t_close - t_max)
        if dt > shortest:
            raise ProblemError(
                source,
                "numerics.dt_s",
                dt,
                f"at most the shortest stage ({shortest:.3g} s: opening "
                f"{t_max:.3g} s, closing {t_close - t_max:.3g} s)",
            )
        if float(mouth(dt / tau)) <= 0:
            raise ProblemError(
                source, "mouth", "Ac(dt) = 0", "a mouth area > 0 one step after opening"
            )


#: A forward-simulation problem file (``simulate``, ``validate``, ``reproduce``).
FORWARD = register_kind(ProblemKind("forward", Problem, None, "simulate"))
