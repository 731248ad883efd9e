"""Helpers for tests of the planner's decisions: a planner at home, a build as measured."""

from drake_bridge.task.receding import MeasuredStick, target_pose


def as_built(design, errors_mm):
    """The first len(errors_mm) placements, measured that far along the axis off design."""
    out = []
    for i, e in enumerate(errors_mm):
        x, y, _, _ = target_pose(design, design.placements[i])
        out.append(MeasuredStick(i, design.placements[i].level, x, y + e / 1000, 90.0))
    return out


def home_planner(scenario, design, config=None):
    """(BridgePlanner, q_home): the build's planner on its own plant, the arm at home."""
    from drake_bridge.robot import home_q
    from drake_bridge.task.planner import BridgePlanner

    return BridgePlanner(scenario, design, config=config), home_q(scenario)


UNTIMED = "TOPPRA found no timing within the joint limits"


def untime_the_first_split(monkeypatch) -> None:
    """The placement planner's first rotate-and-move fails as a path TOPPRA cannot time
    does; the later ones plan as usual."""
    import drake_bridge.motion.placement as placement
    from drake_bridge.motion.primitives import PlanningError

    real, calls = placement.rotate_and_move, []

    def first_untimed(*args, **kwargs):
        calls.append(1)
        if len(calls) == 1:
            raise PlanningError(UNTIMED)
        return real(*args, **kwargs)

    monkeypatch.setattr(placement, "rotate_and_move", first_untimed)
