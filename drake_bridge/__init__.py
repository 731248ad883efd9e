"""drake_bridge: the bridge-building lab (UR3, suction cup, overhead camera) in one Drake
Diagram. `drake_bridge.build(scenario, design)` runs the whole lab and returns its report."""


def build(scenario=None, design="lab", seed=None, *, out_dir=None, html=False, options=None,
          progress=None):
    """Build a bridge in simulation; see drake_bridge.task.build.build."""
    from drake_bridge.task.build import build as _build

    return _build(scenario, design, seed, out_dir=out_dir, html=html, options=options,
                  progress=progress)


__all__ = ["build"]
