"""Reading YAML safely: YAML 1.2 numbers, no duplicate keys, bounded size, depth and aliases.

Every YAML text the package reads — problem, optimal-control and sweep files,
and each ``--set PATH=VALUE`` value — goes through :func:`parse_yaml_bytes` or
:func:`parse_yaml`:

* **YAML 1.2** (ruamel.yaml, safe and pure): ``1e-5``, ``1.0e7``, ``1e+07``
  and ``.inf`` are numbers, as they are in JSON and in every language's float
  parser (PyYAML's YAML 1.1 reads the first three as text). ``yes``/``no``
  are text; booleans are ``true``/``false``.
* **Duplicate keys** are an error naming the key and its line (YAML says a
  mapping's keys are unique; silently keeping the last one hides typos).
* **Bounded work**, each cap checked on the event stream *before* any object
  is built, so a hostile file fails before it costs time or memory: the file's size,
  one ``--set`` value's length, the nesting depth and the values after alias expansion
  (:data:`MAX_FILE_BYTES`, :data:`MAX_VALUE_CHARS`, :data:`MAX_DEPTH`, :data:`MAX_NODES`,
  listed with every other cap and its reason in :data:`lunge_ocp.core.limits.CAPS`).
"""

from __future__ import annotations

import io
from typing import Any

from ruamel.yaml import YAML
from ruamel.yaml.error import MarkedYAMLError, YAMLError
from ruamel.yaml.events import (
    AliasEvent,
    CollectionEndEvent,
    CollectionStartEvent,
    ScalarEvent,
)

from .limits import MAX_DEPTH, MAX_FILE_BYTES, MAX_NODES, MAX_VALUE_CHARS

__all__ = [
    "MAX_DEPTH",
    "MAX_FILE_BYTES",
    "MAX_NODES",
    "MAX_VALUE_CHARS",
    "YamlInputError",
    "parse_yaml",
    "parse_yaml_bytes",
]


class YamlInputError(ValueError):
    """YAML text that cannot be used.

    Attributes
    ----------
    line : int or None
        1-based line of the fault, when known.
    expected : str
        What was expected, for the one-line message (``"valid YAML (...)"``).
    """

    def __init__(self, expected: str, line: int | None = None):
        super().__init__(expected)
        self.expected = expected
        self.line = line


def _loader() -> YAML:
    y = YAML(typ="safe", pure=True)  # pure: the C loader resolves YAML 1.1 numbers
    y.version = (1, 2)
    y.allow_duplicate_keys = False
    return y


def _line(exc: YAMLError) -> int | None:
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    return mark.line + 1 if mark is not None else None


def _check_events(text: str) -> None:
    """Depth and expanded size from the event stream (no objects built, no recursion)."""
    anchors: dict[str, int] = {}
    stack: list[list[Any]] = []  # [anchor, expanded size so far]
    total = 0
    for ev in _loader().parse(io.StringIO(text)):
        if isinstance(ev, CollectionStartEvent):
            stack.append([ev.anchor, 1])
            if len(stack) > MAX_DEPTH:
                raise YamlInputError(
                    f"at most {MAX_DEPTH} levels of nesting (the cap on nesting depth)",
                    ev.start_mark.line + 1,
                )
            continue
        if isinstance(ev, CollectionEndEvent):
            anchor, size = stack.pop()
            if anchor is not None:
                anchors[anchor] = size
            add = size
        elif isinstance(ev, ScalarEvent):
            add = 1
            if ev.anchor is not None:
                anchors[ev.anchor] = 1
        elif isinstance(ev, AliasEvent):
            add = anchors.get(ev.anchor, 1)
        else:
            continue
        if stack:
            stack[-1][1] += add
        else:
            total += add
        if total + sum(s for _, s in stack) > MAX_NODES:
            raise YamlInputError(
                f"at most {MAX_NODES:,} values after alias expansion (the cap on aliases)",
                ev.start_mark.line + 1,
            )


def parse_yaml(text: str, what: str = "YAML") -> Any:
    """Parse YAML 1.2 text into plain Python values (dict, list, str, int, float, bool, None).

    Parameters
    ----------
    text : str
        The YAML text (a file's contents or one ``--set`` value).
    what : str
        Used in the size message (``"a --set value"``).

    Returns
    -------
    Any
        The document, or ``None`` for an empty one.

    Raises
    ------
    YamlInputError
        On a syntax error, a duplicate key, or a cap exceeded (the message names it).
    """
    try:
        _check_events(text)
        return _loader().load(text)
    except YamlInputError:
        raise
    except MarkedYAMLError as exc:
        problem = (exc.problem or exc.context or "a syntax error").strip()
        if "duplicate key" in problem:
            problem = problem.split(" with value")[0]
            raise YamlInputError(f"unique keys ({problem})", _line(exc)) from None
        raise YamlInputError(f"valid YAML ({problem})", _line(exc)) from None
    except YAMLError as exc:
        raise YamlInputError(f"valid YAML ({exc})") from None
    except RecursionError:  # pragma: no cover - the depth cap comes first
        raise YamlInputError(f"at most {MAX_DEPTH} levels of nesting") from None


def parse_yaml_bytes(data: bytes) -> Any:
    """Parse a YAML file's bytes with the caps above (the file read by the inputs layer).

    Parameters
    ----------
    data : bytes
        The file's first bytes: at most ``MAX_FILE_BYTES + 1`` of them need be read
        (one more than the cap tells a file over it).

    Returns
    -------
    Any
        The document, or ``None`` for an empty file.

    Raises
    ------
    YamlInputError
        Not UTF-8, too large, or invalid YAML (see :func:`parse_yaml`).
    """
    if len(data) > MAX_FILE_BYTES:
        raise YamlInputError(f"a file of at most {MAX_FILE_BYTES:,} bytes (the cap on file size)")
    try:
        text = data.decode("utf-8-sig")  # a byte-order mark is not part of the text
    except UnicodeDecodeError:
        raise YamlInputError("a UTF-8 text file") from None
    return parse_yaml(text)


def check_value_size(text: str) -> None:
    """A ``--set`` value of at most :data:`MAX_VALUE_CHARS` characters."""
    if len(text) > MAX_VALUE_CHARS:
        raise YamlInputError(f"a value of at most {MAX_VALUE_CHARS:,} characters")
