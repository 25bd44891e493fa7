"""Fixtures of the real-data tests: the data folder (skip cleanly without it) and the NuBot helpers."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

REAL = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "real"


@pytest.fixture(scope="session")
def real() -> Path:
    """The folder of real catadioptric data (outside the repository); the test skips without it."""
    if not REAL.is_dir():
        pytest.skip(f"real data not found at {REAL}")
    return REAL


@pytest.fixture(scope="session")
def nubot(real):
    """tests/real/nubot.py as a module (the tests here import no sibling modules directly)."""
    if not (real / "nubot-msl-omni" / "pic_save0.bmp").is_file():
        pytest.skip("nubot-msl-omni pictures not found")
    spec = importlib.util.spec_from_file_location("probdet_tests_nubot", Path(__file__).with_name("nubot.py"))
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses resolve their annotations through it
    spec.loader.exec_module(module)
    return module
