"""Take a build to the real UR3: its moves as a URScript program, or as CSV.

The moves (a build's moves.json, or a golden file) are one timeline: each move's
trajectory from its start, the arm held where the last one ended in between (the waits
while the camera looks). Sampled at the controller's rate (a CB3 runs 125 Hz), each sample
is one `servoj` of 1 / rate s, so the arm follows the planned spline; the suction output is
switched before the first sample at or after the plan's switching time. The plan's speeds
and accelerations are within `MotionLimits` (half the UR3's speeds); `speed_scale` < 1
stretches time uniformly (speeds scale by it, accelerations by its square). The program
first moves to the start with `movej` at 0.3 rad/s and ends with `stopj`.

Nothing is written for the real arm that it should not run: `check_samples` refuses a
timeline with a sample outside the UR3's joint ranges (+-360 deg) or a speed or
acceleration between samples beyond `MotionLimits` (the servoj stream is what the arm
follows, so its differences are what is checked), and `timeline` refuses a program of more
than MAX_SAMPLES samples before it allocates them.

Joint angles are the controller's (the product's convention, `kinematics.py`).
"""

from __future__ import annotations

import math
import re

import numpy as np

from drake_bridge.errors import InputError
from drake_bridge.motion.primitives import MotionLimits

CONTROLLER_RATE_HZ = 125.0   # the UR3 CB3's control loop (an e-Series runs 500)
START_SPEED = 0.3            # rad/s of the movej to the first sample
START_ACCELERATION = 0.5     # rad/s^2
# The UR3's position range on every joint (LAB_FACTS: +-360 deg).
UR3_JOINT_RANGE_RAD = 2.0 * math.pi
# About 2.2 h of servoj at 125 Hz: ~100 MB of program and ~50 MB of samples in memory.
MAX_SAMPLES = 1_000_000
MAX_MOVES_BYTES = 100_000_000   # a moves file read for export (a build's is ~1 MB)


class ExportError(InputError):
    """Bad export input (options, a moves file)."""


def check_rate(rate_hz: float, speed_scale: float) -> None:
    """ExportError naming the option unless the rate is in [1, 1000] Hz and the speed scale
    in (0, 1] (NaN is neither)."""
    if not 1.0 <= rate_hz <= 1000.0:
        raise ExportError(f"--rate-hz must be in [1, 1000] Hz, got {rate_hz:g}")
    if not 0.0 < speed_scale <= 1.0:
        raise ExportError(f"--speed-scale must be in (0, 1], got {speed_scale:g}")


def timeline(moves, *, rate_hz: float = CONTROLLER_RATE_HZ, speed_scale: float = 1.0):
    """(plan times (N,), joint angles (N, 6), suction on (N,)) of the moves sampled every
    speed_scale / rate_hz s of plan time (1 / rate_hz s of the robot's)."""
    if not moves:
        raise ExportError("no moves to export")
    check_rate(rate_hz, speed_scale)
    moves = sorted(moves, key=lambda m: m.trajectory.start_time())
    t0, t1 = moves[0].trajectory.start_time(), max(m.trajectory.end_time() for m in moves)
    step = speed_scale / rate_hz
    count = math.floor((t1 - t0) / step + 1e-9) + 1
    if count > MAX_SAMPLES:
        raise ExportError(f"the program would be {count} samples ({(t1 - t0) / speed_scale:.0f} s "
                          f"of robot time at {rate_hz:g} Hz, speed scale {speed_scale:g}); at "
                          f"most {MAX_SAMPLES} are written (a shorter moves file, a higher "
                          "--speed-scale or a lower --rate-hz)")
    times = t0 + step * np.arange(count)
    q = np.empty((len(times), 6))
    held = moves[0].trajectory.value(t0).ravel()
    k = 0
    for m in moves:
        a, b = m.trajectory.start_time(), m.trajectory.end_time()
        while k < len(times) and times[k] < a:
            q[k] = held
            k += 1
        inside = k + int(np.searchsorted(times[k:], b, side="right"))
        if inside > k:
            q[k:inside] = m.trajectory.vector_values(times[k:inside]).T
        k = inside
        held = m.trajectory.value(b).ravel()
    q[k:] = held
    switches = sorted((t, bool(on)) for m in moves for t, on in m.suction)
    suction = np.zeros(len(times), dtype=bool)
    for t, on in switches:
        suction[times >= t - 1e-12] = on
    return times, q, suction


def _move_at(moves, t: float) -> str:
    """Which move a plan time falls in, in words ('move 3 (place_2)' or 'the wait before
    move 4 (pick_3)')."""
    ordered = sorted(enumerate(moves), key=lambda im: im[1].trajectory.start_time())
    for i, m in ordered:
        if t < m.trajectory.start_time() - 1e-12:
            return f"the wait before move {i + 1} ({m.name})"
        if t <= m.trajectory.end_time() + 1e-12:
            return f"move {i + 1} ({m.name})"
    i, m = ordered[-1]
    return f"the hold after move {i + 1} ({m.name})"


def check_samples(moves, times, q, rate_hz: float = CONTROLLER_RATE_HZ, limits=None) -> None:
    """ExportError naming the move, the sample, the joint and the limit if any sample is
    outside the UR3's joint range, or the speed or acceleration from one servoj to the next
    (1 / rate_hz s apart on the robot's clock) is beyond `limits` (MotionLimits). A plan
    within the limits passes exactly: a difference quotient of a spline is a mean of its
    derivative over the samples it spans, so it never exceeds the derivative's peak."""
    limits = limits or MotionLimits()
    tol = 1e-9   # the float rounding of the differences, no more

    def refuse(k: int, joint: int, what: str) -> None:
        raise ExportError(f"sample {k} (plan time {times[k]:.3f} s, {_move_at(moves, times[k])})"
                          f", joint {joint + 1}: {what}; nothing written")

    bad = np.argwhere(~np.isfinite(q))
    if len(bad):
        refuse(int(bad[0][0]), int(bad[0][1]), "not a finite number")
    over = np.argwhere(np.abs(q) > UR3_JOINT_RANGE_RAD + tol)
    if len(over):
        k, j = map(int, over[0])
        refuse(k, j, f"{q[k, j]:.4f} rad is outside the UR3's range of +-360 deg "
                     f"(+-{UR3_JOINT_RANGE_RAD:.4f} rad)")
    for order, name, unit, limit in ((1, "speed", "rad/s", limits.velocity),
                                     (2, "acceleration", "rad/s^2", limits.acceleration)):
        if len(q) <= order:
            break
        rate = np.abs(np.diff(q, n=order, axis=0)) * rate_hz ** order
        ratio = rate / np.asarray(limit, dtype=float)
        k, j = (int(i) for i in np.unravel_index(int(np.argmax(ratio)), ratio.shape))
        if ratio[k, j] > 1.0 + tol:
            refuse(int(k) + 1, int(j), f"{name} {rate[k, j]:.4g} {unit} from one servoj to "
                   f"the next, over the limit {limit[j]:.4g} {unit} (MotionLimits: half the "
                   "UR3's rated speeds)")


def _joints(q) -> str:
    return "[" + ", ".join(f"{v:.6f}" for v in q) + "]"


def urscript(times, q, suction, *, rate_hz: float = CONTROLLER_RATE_HZ, output: int = 0,
             source: str = "", speed_scale: float = 1.0) -> str:
    """The program: a movej to the start, one servoj per sample, the suction output
    switched where the plan switches it, stopj at the end."""
    if not 0 <= output <= 7:
        raise ExportError(f"--suction-output must be a standard digital output 0..7, "
                          f"got {output}")
    dt = 1.0 / rate_hz
    lines = [
        "def drake_bridge_build():",
        f"  # drake-bridge export of {source or 'a build'}: {len(times)} samples at "
        f"{rate_hz:g} Hz, {len(times) * dt:.1f} s at speed scale {speed_scale:g}.",
        "  # Run it in URSim first, then on the arm at reduced speed (the pendant's speed",
        "  # slider) with the workspace clear and the emergency stop in reach.",
        f"  set_standard_digital_out({output}, {suction[0]})",
        f"  movej({_joints(q[0])}, a={START_ACCELERATION}, v={START_SPEED})",
    ]
    on = bool(suction[0])
    for k in range(len(times)):
        if bool(suction[k]) != on:
            on = bool(suction[k])
            lines.append(f"  set_standard_digital_out({output}, {on})")
        lines.append(f"  servoj({_joints(q[k])}, t={dt:.6f}, lookahead_time=0.1, gain=300)")
    lines += ["  stopj(2.0)", "end", "drake_bridge_build()", ""]
    return "\n".join(lines)


_SERVOJ = re.compile(r"^\s*servoj\(\[([^\]]*)\], t=([0-9.eE+-]+)")
_OUTPUT = re.compile(r"^\s*set_standard_digital_out\((\d+), (True|False)\)")


def read_urscript(text: str):
    """(joint angles (N, 6) of the servoj samples, [(sample index, on)] of the suction
    switches, before that sample, after the first one that sets its start value)."""
    q, switches = [], []
    for line in text.splitlines():
        m = _SERVOJ.match(line)
        if m:
            q.append([float(v) for v in m.group(1).split(",")])
            continue
        m = _OUTPUT.match(line)
        if m and q:
            switches.append((len(q), m.group(2) == "True"))
    return np.array(q), switches


def csv_text(times, q, suction, *, speed_scale: float = 1.0) -> str:
    """t (s of the robot's, from 0), q1..q6 (rad, the controller's), suction (0 / 1)."""
    t = (times - times[0]) / speed_scale
    rows = ["t,q1,q2,q3,q4,q5,q6,suction"]
    rows += [f"{tk:.6f}," + ",".join(f"{v:.6f}" for v in qk) + f",{int(s)}"
             for tk, qk, s in zip(t, q, suction)]
    return "\n".join(rows) + "\n"
