"""Output folders that never destroy a user's data and are written completely or not at all.

Rules (the command line and the Python API follow them alike):

* An output folder that exists and is not empty is refused unless
  ``overwrite=True`` (``--overwrite``), and even then only a folder this
  package wrote is replaced: every folder it writes holds the marker file
  :data:`MARKER`, and the marker lists every file the package wrote there
  (its manifest).  A folder holding any other file (one the user put there
  afterwards) is refused, in one line naming such a file, so ``--overwrite``
  only ever deletes files the package wrote.  An existing empty folder is
  simply filled.
* A command that adds a file to a folder it wrote earlier (``fit-report``
  adds ``REPORT.md``) goes through :func:`write_into_package_folder`: the
  folder must carry the marker, and an existing file is replaced only when
  the manifest lists it.
* An output path that is a file or a symbolic link is refused; so is one
  that contains (or is) the folder of an input file, the current folder or
  one of its ancestors.
* The folder is built in a temporary sibling ``.NAME.PID.XXXXXXXX.tmp``
  created with the process's umask, and renamed into place only when
  complete; a failing body, Ctrl-C or SIGTERM (see :func:`install_signal_handlers`)
  removes it.  Temporaries left by a killed process (SIGKILL) are removed by
  the next run that writes beside them (their process is gone and they
  carry the marker).
"""

from __future__ import annotations

import atexit
import hashlib
import json
import math
import os
import secrets
import shutil
import signal
import sys
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import one_line
from .input_files import read_input_text
from .problem import ProblemError

__all__ = [
    "MARKER",
    "OutputError",
    "Terminated",
    "atomic_directory",
    "check_output",
    "check_output_file",
    "default_output",
    "install_signal_handlers",
    "foreign_files",
    "is_package_folder",
    "seal_in_place",
    "write_into_package_folder",
    "jsonable",
    "raise_if_terminated",
    "restore_signal_handlers",
    "resumable_directory",
    "write_csv",
    "write_json",
    "write_text_atomic",
]

#: Name of the marker file inside every folder this package writes.
MARKER = ".lunge-ocp-output"

_MARKER_TEXT = (
    "This folder was written by lunge-ocp. With --overwrite, lunge-ocp may replace it; "
    "it never replaces a folder without this file.\n"
)


class OutputError(ProblemError):
    """An output path that cannot be used (exit status 2)."""

    def __init__(self, path: str | Path, expected: str, field: str = "--out"):
        shown = str(path) if str(path) else "''"
        self.source, self.field, self.value, self.expected = shown, field, str(path), expected
        Exception.__init__(self, f"{field} {shown}: expected {expected}")


class Terminated(KeyboardInterrupt):
    """Raised in the main thread by SIGTERM/SIGHUP so that every ``finally`` runs."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


#: Signals received since :func:`install_signal_handlers`.  Python ignores an exception
#: raised while a finaliser (``__del__``, a weakref or GC callback) runs, so the handler
#: also records the signal and :func:`raise_if_terminated` raises it again at the points
#: where work is committed: a lost raise then still never publishes a folder.
_RECEIVED: list[int] = []


def _raise_terminated(signum: int, _frame: Any) -> None:
    _RECEIVED.append(signum)
    raise Terminated(signum)


def raise_if_terminated() -> None:
    """Raise :class:`Terminated` if SIGTERM/SIGHUP arrived and its raise was lost."""
    if _RECEIVED:
        raise Terminated(_RECEIVED[0])


def install_signal_handlers() -> dict[int, Any]:
    """Make SIGTERM and SIGHUP raise :class:`Terminated` (Ctrl-C already raises).

    Returns
    -------
    dict
        The previous handlers, for :func:`restore_signal_handlers`.
    """
    previous: dict[int, Any] = {}
    _RECEIVED.clear()
    for name in ("SIGTERM", "SIGHUP"):
        sig = getattr(signal, name, None)
        if sig is not None:
            try:
                previous[sig] = signal.signal(sig, _raise_terminated)
            except ValueError:  # not the main thread: leave the default
                pass
    if previous and hasattr(signal, "pthread_sigmask"):
        # A mask inherited from the parent would hold the signals back until exit.
        signal.pthread_sigmask(signal.SIG_UNBLOCK, set(previous))
    return previous


def restore_signal_handlers(previous: dict[int, Any]) -> None:
    """Put back the handlers :func:`install_signal_handlers` replaced."""
    for sig, handler in previous.items():
        signal.signal(sig, handler)
    _RECEIVED.clear()  # a signal of the finished command must not stop the next one


# --------------------------------------------------------------------------
# Checks
# --------------------------------------------------------------------------


def is_package_folder(path: str | Path) -> bool:
    """True when ``path`` is a folder holding this package's marker file."""
    p = Path(path)
    return p.is_dir() and not p.is_symlink() and (p / MARKER).is_file()


def _is_within(child: Path, parent: Path) -> bool:
    try:
        child.relative_to(parent)
    except ValueError:
        return False
    return True


def check_output(target: str | Path, inputs: Iterable[str | Path] = (), overwrite: bool = False,
                 resume: bool = False) -> Path:  # fmt: skip
    """Refuse an output path that would destroy or lose anything; return it resolved.

    Parameters
    ----------
    target : path
        The output folder asked for.
    inputs : paths
        Files (or folders) the command reads: none may lie inside ``target``.
    overwrite : bool
        Allow replacing an existing folder this package wrote.
    resume : bool
        Allow continuing in an existing folder this package wrote (sweeps).

    Returns
    -------
    Path
        ``target`` made absolute (symbolic links of its parents resolved).

    Raises
    ------
    OutputError
        With the one-line reason.
    """
    raw = str(target)
    if raw.strip() == "":
        raise OutputError(raw, "a folder name (got an empty path)")
    target = Path(target)
    if target.is_symlink():
        raise OutputError(target, "a folder path, not a symbolic link (it is left as it is)")
    if target.exists() and not target.is_dir():
        raise OutputError(target, "a folder path, not an existing file (it is left as it is)")
    try:
        full = target.parent.resolve() / target.name if target.name not in ("", ".", "..") \
            else target.resolve()
    except (OSError, RuntimeError) as exc:
        raise OutputError(target, f"a usable folder path ({exc.strerror or exc})") from None
    cwd = Path.cwd().resolve()
    if _is_within(cwd, full):
        raise OutputError(target, "a new or package-written folder, not the current folder "
                          "or one of its parents")  # fmt: skip
    if full.parent == full or str(full).startswith(("/proc/", "/sys/", "/dev/")) \
            or full in (Path("/proc"), Path("/sys"), Path("/dev")):
        raise OutputError(target, "a folder on a normal file system")
    for inp in inputs:
        try:
            ip = Path(inp).resolve()
        except (OSError, RuntimeError):
            continue
        if _is_within(ip, full):
            raise OutputError(target, f"a folder that does not contain the input {inp} "
                              "(it would be inside the folder that is replaced)")  # fmt: skip
    # The nearest existing ancestor must be a writable folder.
    anc = full.parent
    while not anc.exists():
        if anc.is_symlink():  # a dangling link
            raise OutputError(target, f"a path whose parent {anc} is not a dangling link")
        anc = anc.parent
    if not anc.is_dir():
        raise OutputError(target, f"a path whose parent {anc} is a folder (it is a file)")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise OutputError(target, f"a path in a writable folder ({anc} is not writable)")
    if full.is_dir() and any(full.iterdir()):
        marked = is_package_folder(full)
        if not (overwrite or resume):
            what = "written by lunge-ocp" if marked else "not written by lunge-ocp"
            hint = "; pass --overwrite to replace it" if marked else "; choose another --out"
            raise OutputError(target, f"a new or empty folder (it exists, is not empty and "
                              f"was {what}{hint})")  # fmt: skip
        if not marked:
            raise OutputError(target, "a folder written by lunge-ocp (it was not written by "
                              f"lunge-ocp: no {MARKER} inside; it is never replaced: choose "
                              "another --out)")  # fmt: skip
        if not os.access(full, os.W_OK | os.X_OK):
            raise OutputError(target, "a writable folder (it is read-only)")
        foreign = foreign_files(full) if not resume else []
        if foreign:
            _, listed = _read_marker(full)
            why = ("its marker lists no files (an older lunge-ocp wrote it)" if listed is None
                   else "lunge-ocp did not write it")
            raise OutputError(target, f"a folder holding only files lunge-ocp wrote (it also "
                              f"holds {foreign[0]!r}: {why}; --overwrite never deletes it: "
                              "move it or choose another --out)")  # fmt: skip
    return full


def default_output(base: str | Path, stem: str, overrides: Sequence[str] = ()) -> Path:
    """``base/STEM``, or ``base/STEM-HASH8`` when there are ``--set`` overrides.

    The hash is the first 8 hex digits of the SHA-256 of the overrides, one
    per line in the order given, so two runs of one file with different
    overrides never share a folder and one set of overrides always finds its own.
    """
    if not overrides:
        return Path(base) / stem
    digest = hashlib.sha256("\n".join(overrides).encode("utf-8")).hexdigest()[:8]
    return Path(base) / f"{stem}-{digest}"


# --------------------------------------------------------------------------
# Temporary folders
# --------------------------------------------------------------------------

_LIVE: dict[Path, int] = {}  # temporary folder -> the process that made it


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def clean_stale(parent: Path, name: str) -> list[Path]:
    """Remove ``parent/.NAME.PID.*.tmp`` folders of processes that no longer exist."""
    removed = []
    if not parent.is_dir():
        return removed
    for p in parent.glob(f".{name}.*.tmp"):
        parts = p.name[len(name) + 2 : -4].split(".")
        try:
            pid = int(parts[0])
        except (ValueError, IndexError):
            continue
        if p.is_symlink() or not p.is_dir() or _pid_alive(pid):
            continue
        if (p / MARKER).is_file() or not any(p.iterdir()):
            shutil.rmtree(p, ignore_errors=True)
            removed.append(p)
            print(one_line(f"lunge-ocp: removed {p}, left by an interrupted run"),
                  file=sys.stderr)
    return removed


def _make_temp(parent: Path, name: str, kind: str) -> Path:
    parent.mkdir(parents=True, exist_ok=True)  # umask applies
    clean_stale(parent, name)
    while True:
        tmp = parent / f".{name}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
        try:
            os.mkdir(tmp)  # mode 0o777 & ~umask, unlike mkdtemp's 0o700
        except FileExistsError:
            continue
        break
    _LIVE[tmp] = os.getpid()
    _write_marker(tmp, kind)
    return tmp


def _write_marker(folder: Path, kind: str, files: Iterable[str] = ()) -> None:
    """The marker: what wrote the folder, and the manifest of the files it wrote."""
    text = _MARKER_TEXT + f"kind: {kind}\nfiles: {json.dumps(sorted(set(files)))}\n"
    write_text_atomic(folder / MARKER, text)


def _read_marker(folder: Path) -> tuple[str, set[str] | None]:
    """The marker's kind and manifest (``None``: a marker without one, or unreadable)."""
    kind, files = "", None
    try:
        text = read_input_text(folder / MARKER, "a lunge-ocp marker file", limit=10_000_001)
    except ProblemError:  # a FIFO in its place is never opened
        return kind, None
    for line in text.splitlines():
        if line.startswith("kind: "):
            kind = line[len("kind: "):]
        elif line.startswith("files: "):
            try:
                listed = json.loads(line[len("files: "):])
            except ValueError:
                return kind, None
            if isinstance(listed, list) and all(isinstance(f, str) for f in listed):
                files = set(listed)
    return kind, files


def _listing(folder: Path) -> list[str]:
    """Every file, link and empty folder below ``folder`` (relative, ``/``-separated)."""
    out = []
    for dirpath, dirnames, filenames in os.walk(folder):
        base = Path(dirpath)
        for name in filenames + [d for d in dirnames if (base / d).is_symlink()]:
            rel = (base / name).relative_to(folder).as_posix()
            if rel != MARKER:
                out.append(rel)
        if base != folder and not dirnames and not filenames:
            out.append(base.relative_to(folder).as_posix() + "/")
    return sorted(out)


def foreign_files(folder: str | Path) -> list[str]:
    """The files of a package folder that its marker does not list (the user's own).

    Parameters
    ----------
    folder : path
        A folder holding :data:`MARKER`.

    Returns
    -------
    list of str
        Relative paths, sorted; every file when the marker has no manifest (a
        folder written by a version of lunge-ocp that kept none).
    """
    folder = Path(folder)
    _, listed = _read_marker(folder)
    return [f for f in _listing(folder) if listed is None or f not in listed]


def _seal(folder: Path, exclude: Iterable[str] = ()) -> None:
    """Record every file now in ``folder`` (but ``exclude``) in its marker's manifest."""
    kind, listed = _read_marker(folder)
    skip = set(exclude)
    _write_marker(folder, kind, (listed or set()) | {f for f in _listing(folder)
                                                      if f not in skip})


#: Folders filled in place (sweeps) -> the files that were not the package's when opened.
_IN_PLACE: dict[Path, set[str]] = {}


def seal_in_place(folder: str | Path, final: bool = True) -> None:
    """Record what a command wrote into a folder of :func:`resumable_directory`.

    Every file now in the folder enters its manifest, except those that were
    there, unlisted, when the folder was opened (a user's file in a folder being
    resumed stays the user's).  Called once the first files are written
    (``final=False``: a run killed by SIGKILL then leaves them listed) and when
    the command ends, however it ends (and at exit for any folder still open).
    """
    folder = Path(folder)
    before = _IN_PLACE.pop(folder, None) if final else _IN_PLACE.get(folder)
    if before is not None and is_package_folder(folder):
        _seal(folder, before)


def _remove(path: Path) -> None:
    shutil.rmtree(path, ignore_errors=True)
    _LIVE.pop(path, None)


def _os_error(target: Path, exc: OSError) -> OutputError:
    return OutputError(target, f"a folder that can be written ({exc.strerror or exc})")


@contextmanager
def atomic_directory(target: str | Path, overwrite: bool = False, inputs: Iterable[Any] = (),
                     kind: str = "") -> Iterator[Path]:  # fmt: skip
    """Yield a temporary folder beside ``target``; on success it becomes ``target``.

    Parameters
    ----------
    target : path
        The output folder.  It may be absent or an empty folder; a non-empty
        one is replaced only when it is a package folder and ``overwrite`` is true.
    overwrite : bool
        Replace an existing package folder.
    inputs : paths
        Input files that must not lie inside ``target``.
    kind : str
        The command, recorded in the marker file.

    Yields
    ------
    Path
        The temporary folder to fill.  If the body raises (or the process is
        interrupted), it is removed and ``target`` is left as it was.
    """
    target = Path(target)
    full = check_output(target, inputs, overwrite)
    try:
        tmp = _make_temp(full.parent, full.name, kind)
    except OSError as exc:
        raise _os_error(target, exc) from None
    try:
        yield tmp
        raise_if_terminated()
        _seal(tmp)  # everything in the private temporary folder is the package's
        _swap_in(tmp, full, overwrite)
    except BaseException:
        _remove(tmp)
        raise
    _LIVE.pop(tmp, None)


_SWAP_SIGNALS = {getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n)}


def _swap_in(tmp: Path, full: Path, overwrite: bool) -> None:
    """Rename ``tmp`` to ``full``; a previous package folder is moved aside, then removed.

    The two renames run with SIGINT/SIGTERM/SIGHUP held back, so an interruption finds
    either the previous folder or the new one in place, never neither.
    """
    old = None
    if full.exists() or full.is_symlink():
        check_output(full, (), overwrite)  # it may have changed while we worked
    mask = hasattr(signal, "pthread_sigmask")
    if mask:
        signal.pthread_sigmask(signal.SIG_BLOCK, _SWAP_SIGNALS)
    try:
        if full.exists():
            if any(full.iterdir()):
                old = full.with_name(f".{full.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
                full.rename(old)
            else:
                full.rmdir()
        try:
            tmp.rename(full)
        except BaseException:
            if old is not None:  # put the previous folder back
                old.rename(full)
                old = None
            raise
    finally:
        if mask:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, _SWAP_SIGNALS)
    if old is not None:
        _LIVE[old] = os.getpid()
        _remove(old)


def resumable_directory(target: str | Path, overwrite: bool = False, resume: bool = False,
                        inputs: Iterable[Any] = (), kind: str = "sweep") -> Path:  # fmt: skip
    """A package folder that is filled in place (sweeps append ``results.csv`` chunk by chunk).

    With ``resume`` an existing package folder is returned as it is; with
    ``overwrite`` an existing package folder is replaced by a new empty one;
    otherwise the folder must be absent or empty.  The new folder gets the
    marker before anything else is written into it, so an interrupted sweep
    leaves a folder that ``--resume`` or ``--overwrite`` may use and nothing else.

    Returns
    -------
    Path
        The folder, created if need be.
    """
    target = Path(target)
    full = check_output(target, inputs, overwrite, resume)
    if resume and is_package_folder(full):
        _IN_PLACE[full] = set(foreign_files(full))
        return full
    _IN_PLACE[full] = set()
    try:
        tmp = _make_temp(full.parent, full.name, kind)
        try:
            _swap_in(tmp, full, overwrite)
        except BaseException:
            _remove(tmp)
            raise
        _LIVE.pop(tmp, None)
    except OSError as exc:
        raise _os_error(target, exc) from None
    return full


def cleanup_temporaries() -> None:
    """Remove every temporary folder this process still has, and record what was written
    into folders filled in place (called at exit)."""
    for folder in list(_IN_PLACE):
        try:
            seal_in_place(folder)
        except OSError:
            pass
    for p, pid in list(_LIVE.items()):
        if pid == os.getpid():  # a forked worker must not remove its parent's folder
            _remove(p)


atexit.register(cleanup_temporaries)


# --------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------


def jsonable(value: Any) -> Any:
    """Plain JSON types; non-finite floats become ``None`` (JSON has no NaN)."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def check_output_file(path: str | Path, inputs: Iterable[Any] = (), overwrite: bool = False,
                      field: str = "--out") -> Path:  # fmt: skip
    """Refuse an output file that is a folder, a link, an input, or exists (unless overwrite)."""
    p = Path(path)
    if str(path).strip() == "" or p.name in ("", ".", ".."):
        raise OutputError(path, "a file name", field)
    if p.is_symlink() or p.is_dir():
        raise OutputError(p, "a file path (it is a folder or a link; it is left as it is)", field)
    if p.exists() and not overwrite:
        raise OutputError(p, "a new file (it exists; pass --overwrite to replace it)", field)
    for inp in inputs:
        if p.exists() and Path(inp).exists() and p.resolve() == Path(inp).resolve():
            raise OutputError(p, "a file that is not an input of the command", field)
    anc = p.absolute().parent
    while not anc.exists():
        anc = anc.parent
    if not anc.is_dir() or not os.access(anc, os.W_OK | os.X_OK):
        raise OutputError(p, f"a path in a writable folder ({anc} is not)", field)
    return p


def write_text_atomic(path: str | Path, text: str | bytes) -> None:
    """Write a file (text, or bytes such as a PNG) through a temporary sibling and a rename
    (complete or absent)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(f".{p.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        if isinstance(text, bytes):
            tmp.write_bytes(text)
        else:
            tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, p)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_into_package_folder(folder: str | Path, name: str, text: str | bytes,
                              field: str = "FOLDER") -> Path:  # fmt: skip
    """Add (or replace) one file in a folder lunge-ocp wrote, atomically.

    Parameters
    ----------
    folder : path
        The folder: it must carry :data:`MARKER`.
    name : str
        The file's name inside it (``REPORT.md``).  An existing file is replaced
        only when the marker's manifest lists it (lunge-ocp wrote it); a folder,
        a link or a file of the user's there is refused.
    text : str or bytes
        The file's contents (text, or the bytes of a figure).
    field : str
        The argument that named the folder, for the message.

    Returns
    -------
    pathlib.Path
        The file written (then listed in the manifest).
    """
    folder = Path(folder)
    if not is_package_folder(folder):
        raise OutputError(folder, f"a folder written by lunge-ocp (no {MARKER} inside: "
                          f"lunge-ocp writes {name} only into its own folders)", field)
    path = folder / name
    if path.is_symlink() or (path.exists() and not path.is_file()):
        raise OutputError(path, "a file path (it is a folder, a link or not a regular file; "
                          "it is left as it is)", field)  # fmt: skip
    _, listed = _read_marker(folder)
    if path.exists() and (listed is None or name not in listed):
        raise OutputError(path, f"a file lunge-ocp wrote (this {name} is not in the folder's "
                          f"{MARKER} list: it is never replaced)", field)  # fmt: skip
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(folder, "a writable folder (it is read-only)", field)
    write_text_atomic(path, text)
    kind, _ = _read_marker(folder)
    _write_marker(folder, kind, (listed or set()) | {name})
    return path


def write_json(path: str | Path, data: Any) -> None:
    Path(path).write_text(json.dumps(jsonable(data), indent=2) + "\n", encoding="utf-8")


def write_csv(path: str | Path, columns: dict[str, np.ndarray], fmt: str = "%.10g",
              block: int = 10_000) -> None:  # fmt: skip
    """A header line and one row per sample, written ``block`` rows at a time.

    The same bytes as one ``numpy.savetxt`` of the whole table, without building it
    (a million-step run would need another 150 MB for it).
    """
    names = list(columns)
    arrays = [np.asarray(columns[n], float) for n in names]
    n = len(arrays[0]) if arrays else 0
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(",".join(names) + "\n")
        for start in range(0, n, block):
            part = np.column_stack([a[start : start + block] for a in arrays])
            np.savetxt(fh, part, delimiter=",", fmt=fmt)
