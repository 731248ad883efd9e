"""Test set-up: everything offline, shared fixtures."""

import hashlib
import json
import os
import tempfile
from pathlib import Path

import pytest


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


_make_offline()


@pytest.fixture(scope="session")
def default_scenario():
    from drake_bridge.scenario import load_scenario

    return load_scenario()


@pytest.fixture
def allow_meshcat(monkeypatch):
    """Meshcat is a server on localhost; tests that record a replay allow just that."""
    monkeypatch.setenv("DRAKE_ALLOW_NETWORK", "meshcat")
