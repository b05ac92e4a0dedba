"""Docs that stand alone and cannot go stale.

- the generated blocks and pages are current (tables from the registries and the parser,
  numbers from the committed results);
- nothing points outside the repository;
- the README is a door (at most 250 lines) whose test command is the one ``.ci/run`` runs;
- the site builds with ``mkdocs build --strict`` (a broken link or reference fails);
- every ``bash`` and ``python`` block of the site and of the README runs, from a folder
  outside the repository, after a non-editable install;
- ``CITATION.cff`` is valid CFF 1.2.0.
"""

from __future__ import annotations

import os
import re
import runpy
import shutil
import subprocess
import sys
import venv
from pathlib import Path

import pytest

from conftest import ROOT

TABLES = runpy.run_path(str(ROOT / "docs" / "update_tables.py"), run_name="docs_tables")

#: The pages whose code blocks are run: the README and every Markdown page of the site.
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]

#: A block preceded by this marker is not run; the reason must say why.
SKIP = re.compile(r"<!-- docs-test: skip \((?P<reason>[^)]+)\) -->\s*$")
#: Fences the test runs; any other (text, console, yaml, json) is an example of output or input.
FENCE = re.compile(r"^```(?P<lang>bash|python)\s*$")


def code_blocks(path: Path) -> list[dict]:
    """Every ``bash``/``python`` block of a page: its language, text, line and skip reason."""
    lines = path.read_text(encoding="utf-8").splitlines()
    blocks, i = [], 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        j = i + 1
        while not lines[j].startswith("```"):
            j += 1
        skip = SKIP.match(lines[i - 1]) if i else None
        blocks.append({"lang": m["lang"], "code": "\n".join(lines[i + 1:j]), "line": i + 1,
                       "skip": skip["reason"] if skip else None})
        i = j + 1
    return blocks


@pytest.mark.parametrize(
    "name,tag", [(n, t) for n, blocks in TABLES["BLOCKS"].items() for t in blocks]
)
def test_generated_tables_are_current(name, tag):
    """Regenerate with ``python docs/update_tables.py``."""
    if tag == "layers":
        pytest.importorskip("tomllib")  # the layer table reads pyproject.toml (Python ≥ 3.11)
    text = (ROOT / name).read_text(encoding="utf-8")
    assert TABLES["block"](text, tag) == TABLES["BLOCKS"][name][tag]() + "\n"


@pytest.mark.parametrize("name", list(TABLES["PAGES"]))
def test_generated_pages_are_current(name):
    """The gallery lists exactly the committed figures (``python docs/update_tables.py``)."""
    assert (ROOT / name).read_text(encoding="utf-8") == TABLES["PAGES"][name]()


def test_gallery_shows_every_committed_figure():
    gallery = (ROOT / "docs" / "gallery.md").read_text(encoding="utf-8")
    shown = set(re.findall(r"\]\((results/[^)]+\.png)\)", gallery))
    committed = {p.relative_to(ROOT).as_posix() for p in (ROOT / "results").rglob("*.png")}
    assert committed and shown == committed


def test_command_reference_lists_every_subcommand_and_option():
    """The reference is the parser's: every subcommand and every option string appears."""
    reference = (ROOT / "docs" / "reference" / "cli.md").read_text(encoding="utf-8")
    for name, (_, parser) in TABLES["_subcommands"]().items():
        assert f"### `{name}`" in reference
        for action in parser._actions:
            for option in action.option_strings:
                if option not in ("-h", "--help"):
                    assert f"`{option}" in reference, (name, option)


def test_every_cap_is_in_the_one_list_the_documentation_shows():
    """A cap constant left out of ``CAPS`` would be enforced but documented nowhere."""
    from lunge_ocp.core import limits

    constants = {name for name in dir(limits)
                 if name.startswith("MAX_") and isinstance(getattr(limits, name), int)}
    assert constants == {cap.name for cap in limits.CAPS}
    assert all(getattr(limits, cap.name) == cap.value for cap in limits.CAPS)
    page = (ROOT / "docs" / "reference" / "behaviour.md").read_text(encoding="utf-8")
    for cap in limits.CAPS:
        assert f"| {cap.what} | {cap.value:,} {cap.unit} |" in page, cap.name


def _project_files():
    for folder in ("src", "problems", "docs", "tests"):
        for path in (ROOT / folder).rglob("*"):
            if path.is_file() and path.suffix in (".py", ".md", ".yaml", ".toml", ".txt", ".cff"):
                yield path
    for name in ("README.md", "ARCHITECTURE.md", "CHANGELOG.md", "CITATION.cff",
                 "pyproject.toml", "LICENSE", "mkdocs.yml"):
        if (ROOT / name).is_file():
            yield ROOT / name


def test_nothing_points_outside_the_repository():
    """The project stands alone: no spec file, issue number or shared folder it cannot ship."""
    # Built from pieces so that this file does not match itself.
    pattern = re.compile("|".join([r"BLFM" r"\.md", r"\bissues? " r"#?\d", r"\.\./" r"shared"]))
    hits = [
        f"{path.relative_to(ROOT)}:{i}"
        for path in _project_files()
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if pattern.search(line)
    ]
    assert hits == []


def test_license_matches_pyproject():
    text = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert text.startswith("MIT License")
    assert 'license = "MIT"' in (ROOT / "pyproject.toml").read_text(encoding="utf-8")


def test_readme_is_a_door():
    """At most 250 lines; its links into the repository resolve."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 250
    for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text):
        if "://" not in target:
            assert (ROOT / target).exists(), target


def test_readme_test_command_is_the_one_ci_runs():
    """The README's second set-up command installs what .ci/run installs and runs its pytest."""
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    install = next(line for line in ci if re.match(r"python -m pip install .*'\.\[", line))
    extras = re.search(r"'(\.\[[^\]]*\])'", install)[1]
    pytest_line = next(line for line in ci if line.startswith("python -m pytest"))
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    expected = (f"python3 -m venv .venv && . .venv/bin/activate && pip install '{extras}' && "
                f"{pytest_line}")
    assert expected in [b["code"] for b in code_blocks(ROOT / "README.md")], expected
    assert readme.count(expected) == 1


def _is_set_up(code: str) -> bool:
    """A block that installs from the checkout or runs the test suite (which this test does
    itself, and must not recurse into)."""
    return bool(re.search(r"pip install '?\.|-m pytest|\bpytest\b", code))


def test_skipped_blocks_are_the_set_up_commands():
    """Only the blocks that install from the checkout or run the suite are not run, and each
    of those carries the marker (an unmarked ``pytest`` block would run the suite inside it)."""
    blocks = [(p.relative_to(ROOT).as_posix(), b) for p in PAGES for b in code_blocks(p)]
    skipped = [(name, b) for name, b in blocks if b["skip"]]
    assert skipped, "the set-up commands carry the marker"
    for name, b in blocks:
        assert bool(b["skip"]) == _is_set_up(b["code"]), (
            f"{name}:{b['line']}: a set-up block needs '<!-- docs-test: skip (why) -->' "
            "on the line before it, and only a set-up block may have it")


# --------------------------------------------------------------------------- the site
@pytest.mark.slow
def test_site_builds_strictly(tmp_path):
    """``mkdocs build --strict``: a broken link, page or API reference fails the build."""
    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocstrings")
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert (tmp_path / "site" / "reference" / "api" / "index.html").is_file()


# --------------------------------------------------------------------------- the examples
@pytest.fixture(scope="session")
def installed(tmp_path_factory) -> Path:
    """A fresh venv with the repository installed non-editable (``pip install ROOT``)."""
    where = tmp_path_factory.mktemp("docs_venv") / "venv"
    venv.EnvBuilder(with_pip=True).create(where)
    python = where / "bin" / "python"
    subprocess.run([str(python), "-m", "pip", "install", "--quiet", str(ROOT)], check=True,
                   timeout=900, cwd=where.parent)
    return where


def _blocks_to_run():
    for page in PAGES:
        blocks = [b for b in code_blocks(page) if not b["skip"]]
        if blocks:
            yield pytest.param(page, blocks, id=page.relative_to(ROOT).as_posix())


@pytest.mark.slow
@pytest.mark.parametrize("page,blocks", list(_blocks_to_run()))
def test_every_example_runs_from_outside_the_repository(installed, page, blocks, tmp_path):
    """Each page's blocks run in order in one empty folder outside the repository (a block
    may use what an earlier block of its page wrote), with the installed package only."""
    bin_dir = installed / "bin"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env.update(PATH=f"{bin_dir}{os.pathsep}{env.get('PATH', '')}", VIRTUAL_ENV=str(installed),
               MPLBACKEND="Agg")
    work = tmp_path / "work"
    work.mkdir()
    assert ROOT not in work.parents
    for b in blocks:
        assert not _is_set_up(b["code"]), f"{page}:{b['line']}: mark the set-up block"
        if b["lang"] == "bash":
            cmd = ["bash", "-e", "-o", "pipefail", "-c", b["code"]]
        else:
            cmd = [str(bin_dir / "python"), "-c", b["code"]]
        done = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True,
                              timeout=300)
        where = f"{page.relative_to(ROOT)}:{b['line']}"
        assert done.returncode == 0, f"{where}\n{b['code']}\n{done.stderr[-2000:]}"
    # the package that ran is the installed copy, not the checkout
    probe = subprocess.run([str(bin_dir / "python"), "-c",
                            "import lunge_ocp; print(lunge_ocp.__file__)"],
                           cwd=work, env=env, capture_output=True, text=True, check=True)
    assert str(ROOT / "src") not in probe.stdout


# --------------------------------------------------------------------------- citation
def test_citation_file_is_valid_cff():
    """CITATION.cff validates against the CFF 1.2.0 schema (cffconvert) and names the
    package's version and the works its numbers come from."""
    cff = ROOT / "CITATION.cff"
    exe = shutil.which("cffconvert", path=str(Path(sys.executable).parent)) or shutil.which(
        "cffconvert")
    if exe is None:
        pytest.skip("cffconvert is not installed (pip install cffconvert)")
    done = subprocess.run([exe, "--validate", "-i", str(cff)], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    import yaml

    data = yaml.safe_load(cff.read_text(encoding="utf-8"))
    import lunge_ocp

    assert data["cff-version"] == "1.2.0"
    assert str(data["version"]) == lunge_ocp.__version__
    dois = {r.get("doi") for r in data["references"]}
    assert {"10.1098/rsif.2008.0492", "10.1002/jmor.20846", "10.1242/jeb.224196",
            "10.1126/science.aax9044"} <= dois
    assert any(r["title"] == "stickleback" and r["license"] == "MIT" for r in data["references"])
