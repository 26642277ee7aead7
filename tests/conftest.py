"""Shared fixtures: small simulated recordings (pybullet, a few seconds) and the real recordings."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

# property tests draw the same examples every run: a red CI is reproducible, never a lucky draw
settings.register_profile("deterministic", derandomize=True, deadline=None)
settings.load_profile("deterministic")

# an xdist worker shares the cores with the other: one thread each for OpenMP (torch, OpenBLAS), set before
# anything imports them (a test that needs threads sets them itself)
if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ.setdefault("OMP_NUM_THREADS", "1")

# the labelling memo (label/memo.py) of a test session: its own folder, never the user's ~/.cache, removed at exit
if "AUTOGRASP_CACHE" not in os.environ:
    os.environ["AUTOGRASP_CACHE"] = tempfile.mkdtemp(prefix="autograsp-memo-")
    atexit.register(shutil.rmtree, os.environ["AUTOGRASP_CACHE"], True)

from autograsp.sim.pipeline import config_from_params
from autograsp.sim.record import SimConfig, simulate_sequence

REPO = Path(__file__).resolve().parents[1]
REALDATA = REPO.parent / "shared" / "realdata" / "arc-bin-pairs"


def small_config(**kw) -> SimConfig:
    """A 320x240 camera over a pile of 5 logs, the ideal sensor and no faults unless ``kw`` says otherwise:
    the default train split's physics, a quarter of the pixels."""
    base = dict(
        logs_min=5,
        logs_max=5,
        width=320,
        height=240,
        fx=307.5,
        fy=307.5,
        sensor="ideal",
        p_two_removed=0.0,
        p_nothing_removed=0.0,
        p_camera_bumped=0.0,
    )
    base.update(kw)
    return config_from_params(seed=base.pop("seed", 7), **base)


# fixtures that run pybullet (a simulated recording or pile): fixture -> the test module defining it (None: here)
PYBULLET_FIXTURES = {"sim_raw": None, "profile_recordings": "test_calibrate", "heap": "test_sim_heap"}


@pytest.hookimpl(tryfirst=True)  # before -m deselects: `pytest -m 'not slow'` leaves these out
def pytest_collection_modifyitems(config, items):
    """A test that takes a fixture of :data:`PYBULLET_FIXTURES` runs pybullet: it is marked slow, so the fast
    subset (``make test-fast``) never builds those fixtures. Tests that run pybullet or train a network
    themselves carry ``@pytest.mark.slow``."""
    for item in items:
        module = getattr(getattr(item, "module", None), "__name__", None)
        if any(
            name in getattr(item, "fixturenames", ()) and where in (None, module)
            for name, where in PYBULLET_FIXTURES.items()
        ):
            item.add_marker(pytest.mark.slow)
        # xdist (make test-fast, --dist loadgroup): every test marked ``torch`` runs on one worker, so the other
        # never imports torch (about 8 s of CPU per process; tests/lazy.py); the rest go test by test to
        # whichever worker is free (measured: 2-3 s faster than keeping each module on one worker)
        if item.get_closest_marker("torch"):
            item.add_marker(pytest.mark.xdist_group("torch"))


@pytest.fixture(scope="session")
def sim_raw(tmp_path_factory) -> Path:
    """raw_dir with one clean train sequence and one test sequence of 5 logs (pybullet: its users are slow)."""
    raw = tmp_path_factory.mktemp("raw")
    simulate_sequence(raw / "train" / "pile00", small_config(), "train", "pile00", faults=False)
    simulate_sequence(raw / "test" / "pile00", small_config(eye=(0.25, 0.2, 0.88)), "test", "pile00", faults=False)
    return raw


@pytest.fixture(scope="session")
def realdata() -> Path:
    if not REALDATA.is_dir():
        pytest.skip(f"real recordings not found at {REALDATA} (../shared is absent outside the team's checkout)")
    return REALDATA


def capsule_mask(shape, p0, p1, radius) -> np.ndarray:
    """A filled capsule (a log seen from above) from p0 to p1 (x, y) with the given radius, uint8 0/1."""
    import cv2

    m = np.zeros(shape, np.uint8)
    cv2.line(m, tuple(int(v) for v in p0), tuple(int(v) for v in p1), 1, thickness=int(2 * radius))
    cv2.circle(m, tuple(int(v) for v in p0), int(radius), 1, -1)
    cv2.circle(m, tuple(int(v) for v in p1), int(radius), 1, -1)
    return m
