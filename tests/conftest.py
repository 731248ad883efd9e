"""Test set-up: everything offline, shared fixtures."""

import hashlib
import json
import os
import tempfile
from pathlib import Path

import pytest

from drake_bridge.layout import stick_poses


def _make_offline() -> None:
    """DRAKE_ALLOW_NETWORK=none, so that any download fails loudly.

    Drake's default PackageMap declares the remote `drake_models` package when a Parser is
    made, and with networking denied it refuses unless that package is in Drake's download
    cache. The product never uses drake_models, so the tests give Drake a private cache
    (TEST_TMPDIR, Drake's test convention) holding an *empty* drake_models: parsers work,
    and any package://drake_models/... file still fails to resolve.
    """
    import pydrake

    meta_file = (Path(pydrake.__file__).parent / "share/drake/multibody/parsing/drake_models.json")
    meta = json.loads(meta_file.read_text())
    tmp = Path(tempfile.mkdtemp(prefix="drake_bridge_tests_"))
    strip = hashlib.sha256(meta.get("strip_prefix", "").encode()).hexdigest()
    (tmp / ".cache" / "drake" / "package_map" / f"{meta['sha256']}-{strip}").mkdir(parents=True)
    os.environ["TEST_TMPDIR"] = str(tmp)
    os.environ["DRAKE_ALLOW_NETWORK"] = "none"
    # The product's own caches (optimal designs, calibrations) start empty in every test
    # session: no test passes because of what an earlier run left in ~/.cache.
    os.environ["XDG_CACHE_HOME"] = str(tmp / ".cache")


_make_offline()


@pytest.fixture(scope="session")
def default_scenario():
    from drake_bridge.scenario import load_scenario

    return load_scenario()


@pytest.fixture(scope="session")
def full_calibration(default_scenario):
    """The default camera's full calibration (checkerboard + markers), once per session."""
    from drake_bridge.sessions.calibration import calibration_for

    return calibration_for(default_scenario, kind="full")


@pytest.fixture(scope="session")
def lab_calibration(default_scenario):
    from drake_bridge.sessions.calibration import calibration_for

    return calibration_for(default_scenario, kind="lab")


@pytest.fixture
def allow_meshcat(monkeypatch):
    """Meshcat is a server on localhost; tests that record a replay allow just that."""
    monkeypatch.setenv("DRAKE_ALLOW_NETWORK", "meshcat")


@pytest.fixture(scope="session")
def planned(default_scenario):
    """One rotate-and-move of the default scenario's stick 0 to the +Y tower's level 2:
    (kinematics, stick, rotation split, move)."""
    from drake_bridge.motion.primitives import rotate_and_move
    from drake_bridge.motion.rotation import plan_rotation
    from drake_bridge.robot import home_q, robot_kinematics
    from drake_bridge.station import make_planning_plant

    kin = robot_kinematics(default_scenario)
    _, plant, _, _ = make_planning_plant(default_scenario)
    stick = stick_poses(default_scenario)[0]
    split = plan_rotation(kin, (stick.x, stick.y, 0.025), (0.27, 0.343, 0.05), stick.yaw_deg, 90)
    move = rotate_and_move(kin, plant, home_q(default_scenario), (stick.x, stick.y), 0.025,
                           (0.27, 0.343), 0.05, split, t0=2.0)
    return kin, stick, split, move
