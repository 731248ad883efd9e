"""The open loop, the lab's way: the sticks are detected once, every placement is planned
from that one frame, and a placement is taken to be where it was planned (nothing is
measured again). What the arm itself senses is still acted on: an empty pick is tried
again, a stick lost in the carry is reported and not looked for."""

from __future__ import annotations

import dataclasses
import math

from drake_bridge.perception.system import Detections
from drake_bridge.task.context import PlanningContext
from drake_bridge.task.receding import MeasuredStick
from drake_bridge.task.state import CycleKind, TaskState, same_stick


def open_loop_view(ctx: PlanningContext, s: TaskState,
                   detections: Detections, t: float) -> tuple[TaskState, Detections]:
    """(the state after the last cycle, the frame to plan from): the first frame, kept; a
    finished placement built where it was planned and its stick not picked again; a
    turned stick where it lay at the yaw it was turned to; a stick lost in the carry not
    picked again."""
    frame = s.frame if s.frame is not None else detections
    s = dataclasses.replace(s, frame=frame)
    c = s.cycle
    if c is None:
        return s, frame
    if c.kind == CycleKind.PLACE and not c.aborted:
        record = s.records[-1]
        x, y, _, yaw = record.target_xyz_yaw_rad
        built = MeasuredStick(c.placement, record.level, x, y, math.degrees(yaw))
        ctx.say(f"t = {t:6.1f} s  placed {c.placement + 1} of {len(ctx.targets)} (open "
                "loop: taken to be where it was planned)")
        s = dataclasses.replace(s, built=s.built + (built,), next_placement=c.placement + 1,
                                avoid=s.avoid + (c.stick_xy,))
    elif c.kind == CycleKind.TURN and not c.aborted:
        sticks = tuple(dataclasses.replace(d, yaw_deg=c.yaw_after_deg)
                       if same_stick((d.x, d.y), c.stick_xy) else d
                       for d in frame.sticks)
        frame = dataclasses.replace(frame, sticks=sticks)
        s = dataclasses.replace(s, frame=frame)
    elif c.aborted and c.grip_confirmed:
        s = dataclasses.replace(s, avoid=s.avoid + (c.stick_xy,))   # lost in the carry
    return dataclasses.replace(s, cycle=None), frame
