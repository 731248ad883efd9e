"""Where the product's model and scenario files live (all shipped, nothing is downloaded)."""

from __future__ import annotations

import os
from pathlib import Path


def models_dir() -> Path:
    """The `models/` folder: $DRAKE_BRIDGE_MODELS, else the one beside the package."""
    override = os.environ.get("DRAKE_BRIDGE_MODELS")
    path = Path(override) if override else Path(__file__).resolve().parents[1] / "models"
    if not (path / "ur3.urdf").is_file():
        raise FileNotFoundError(
            f"drake_bridge models not found in {path} (set DRAKE_BRIDGE_MODELS to the "
            "repository's models/ folder)")
    return path


def model_file(name: str) -> str:
    """Absolute path of a file in `models/`, e.g. model_file('stick.sdf')."""
    path = models_dir() / name
    if not path.is_file():
        raise FileNotFoundError(f"no model file {path}")
    return str(path)


def default_scenario_file() -> str:
    return model_file("scenarios/default.yaml")


def cache_dir() -> Path:
    """The per-user cache folder ($XDG_CACHE_HOME/drake_bridge, else ~/.cache/drake_bridge).
    An empty or relative $XDG_CACHE_HOME is ignored, as the XDG base directory spec says
    (a relative one would write the cache wherever the command runs)."""
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    base = Path(xdg) if xdg and Path(xdg).is_absolute() else Path.home() / ".cache"
    return base / "drake_bridge"
