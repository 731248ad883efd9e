"""The lab as it exists: plant, camera, arm controller, suction cup (see diagram.py)."""

from drake_bridge.station.diagram import (  # noqa: F401
    Station,
    add_station,
    build_station,
    make_planning_plant,
    plant_config,
    resting_station,
    set_stick_masses,
)

__all__ = ["Station", "add_station", "build_station", "make_planning_plant", "plant_config",
           "resting_station", "set_stick_masses"]
