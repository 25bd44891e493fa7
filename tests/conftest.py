"""Shared fixtures: the default camera and small synthetic sequences."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from probdet.io.camera_file import load_camera

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT.parent / "shared" / "data"


@pytest.fixture(scope="session")
def camera():
    """The shipped default camera (320x240, mirror focus 1.04 m above the floor)."""
    return load_camera(ROOT / "models" / "cameras" / "default.yaml")


@pytest.fixture
def rng():
    return np.random.default_rng(3125)
