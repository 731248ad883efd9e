"""What to build: bridge designs, their static-stability analysis, robustness, the optimizer.

    from drake_bridge.design import get_design, analyze_build
    design = get_design("harmonic")            # or "lab", "optimal", "my_bridge.yaml"
    analysis = analyze_build(design)           # every stage of the build order
"""

from drake_bridge.design.bridge import (  # noqa: F401
    BridgeDesign,
    Placement,
    harmonic_design,
    lab_design,
    two_tower_design,
)
from drake_bridge.design.stability import analyze, analyze_build, build_margin  # noqa: F401
from drake_bridge.errors import DesignError

__all__ = ["BridgeDesign", "Placement", "harmonic_design", "lab_design", "two_tower_design",
           "analyze", "analyze_build", "build_margin", "get_design", "DESIGNS"]

DESIGNS = ("harmonic", "lab", "optimal", "longest")


def get_design(name: str, *, n_sticks: int = 11, friction: float = 0.0,
               error_mm: float = 2.0) -> BridgeDesign:
    """A built-in design by name (`optimal` and `longest` are searched for the given friction
    and error),
    or the design in a file (a name ending .yaml, .yml or .json; see design/files.py)."""
    from drake_bridge.design.files import is_design_file, load_design_file

    if is_design_file(name):
        return load_design_file(name)
    if name == "harmonic":
        return harmonic_design(n_sticks)
    if name == "lab":
        return lab_design(n_sticks)
    if name == "optimal":
        from drake_bridge.design.optimizer import optimal_design_cached
        return optimal_design_cached(n_sticks=n_sticks, friction=friction, error_mm=error_mm).design
    if name == "longest":
        from drake_bridge.design.longest import longest_design_cached
        return longest_design_cached(n_sticks=n_sticks, friction=friction, error_mm=error_mm).design
    raise DesignError(f"design must be one of {', '.join(DESIGNS)}, got {name!r}")
