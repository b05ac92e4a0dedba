"""Shared fixtures: the paper's problem files and their simulations (run once per session)."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import pytest

from lunge_ocp import SimulationResult, load_problem, simulate

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "problems" / "potvin2009"


@cache
def run(stem: str, *overrides: str) -> SimulationResult:
    """Simulate ``problems/potvin2009/STEM.yaml`` (cached: results are read-only in tests)."""
    return simulate(load_problem(PAPER / f"{stem}.yaml", list(overrides)))


@pytest.fixture(scope="session")
def paper_dir() -> Path:
    return PAPER
