"""The `drake-bridge design` report: a design, its stages, span, margin and robustness."""

from __future__ import annotations

import math
from typing import Any

from drake_bridge.design import DESIGNS, get_design
from drake_bridge.design.files import is_design_file, load_design_file
from drake_bridge.design.longest import longest_design_cached
from drake_bridge.design.robustness import e95, p_stand
from drake_bridge.design.stability import analyze_build
from drake_bridge.design.stability3d import stage_margins
from drake_bridge.errors import UsageError


def design_report(name: str, *, n_sticks: int = 11, friction: float = 0.0, error_mm: float = 2.0,
                  samples: int = 200) -> dict:
    """Everything `drake-bridge design` prints, as plain data (sticks numbered from 1 in the
    build order, as the plot numbers them)."""
    if name not in DESIGNS and not is_design_file(name):
        raise UsageError(f"--design must be one of {', '.join(DESIGNS)}, got {name!r}")
    if n_sticks < 3 or n_sticks % 2 == 0:
        raise UsageError(f"--sticks must be an odd number >= 3 (two mirrored towers and a top "
                         f"stick), got {n_sticks}")
    if friction < 0 or not math.isfinite(friction):
        raise UsageError(f"--friction must be >= 0, got {friction:g}")
    if error_mm < 0 or not math.isfinite(error_mm):
        raise UsageError(f"--error-mm must be >= 0, got {error_mm:g}")
    if samples < 10:
        raise UsageError(f"--samples must be >= 10, got {samples}")
    searched = None
    if name == "longest":
        searched = longest_design_cached(n_sticks=n_sticks, friction=friction, error_mm=error_mm)
        design = searched.design
    else:
        design = get_design(name, n_sticks=n_sticks, friction=friction, error_mm=error_mm)
    analysis = analyze_build(design, friction)
    final = analysis.final
    report: dict[str, Any] = {
        "design": design.name,
        "sticks": len(design.placements),
        "friction": friction,
        "error_mm": error_mm,
        "span_mm": design.span_mm(),
        "margin_mm": analysis.margin_mm,
        "buildable": analysis.buildable,
        "p_stand": p_stand(design, error_mm, friction=friction, samples=samples),
        "e95_mm": e95(design, friction=friction, samples=samples),
        "binding": [c.describe() for c in final.binding],
        "centre_xy": list(design.centre_xy),
        "placements": [
            {"stick": k + 1, "level": p.level, "y_mm": p.y_mm, "yaw_deg": p.yaw_deg,
             "stage_margin_mm": stage.margin_mm}
            for k, (p, stage) in enumerate(zip(design.placements, analysis.stages))],
        "_analysis": analysis,
    }
    if searched is not None:
        report["profile"] = design.notes.get("profile")
        report["profiles"] = [
            {"profile": r.profile, "span_mm": r.span_mm, "margin_mm": r.margin_mm,
             "p_stand": r.p_stand, "buildable": r.buildable, "reason": r.reason,
             "limit_mm": r.limit_mm, "limit_finished_mm": r.limit_finished_mm}
            for r in searched.profiles]
        report["unbuildable"] = None if searched.unbuildable is None else next(
            row for row in report["profiles"] if row["profile"] == searched.unbuildable.profile)
    return report


def _mm(value) -> str:
    return "-" if value is None else f"{value:.1f}"


def format_report(report: dict) -> str:
    lines = [f"design {report['design']}: {report['sticks']} sticks, friction "
             f"{report['friction']:g}, placement error +-{report['error_mm']:g} mm",
             f"{'stick':>5} {'level':>5} {'y offset (mm)':>14} {'stage margin (mm)':>18}"]
    for p in report["placements"]:
        lines.append(f"{p['stick']:5d} {p['level']:5d} {p['y_mm']:14.3f} "
                     f"{p['stage_margin_mm']:18.3f}")
    lines += [
        f"span    {report['span_mm']:.2f} mm (outer end to outer end of the bottom sticks)",
        f"margin  {report['margin_mm']:.3f} mm (smallest over the build's stages)"
        + ("" if report["buildable"] else "  -- NOT BUILDABLE: a stage cannot stand"),
        f"stands  {report['p_stand']:.1%} under +-{report['error_mm']:g} mm placement errors",
        f"e95     {report['e95_mm']:.2f} mm (error survived with 95% probability)",
    ]
    if report["binding"]:
        lines.append("binding " + "; ".join(report["binding"]))
    if "profiles" in report:
        lines.append(f"profile {report['profile']} (the longest buildable of these, each "
                     f"searched for +-{report['error_mm']:g} mm at 95 %):")
        lines.append(f"  {'profile':<38} {'span (mm)':>9} {'margin':>7} {'stands':>7} "
                     f"{'placed exactly: built / finished (mm)':>38}")
        for row in report["profiles"]:
            limits = f"{_mm(row['limit_mm']):>19} / {_mm(row['limit_finished_mm']):<8}"
            if row["span_mm"] is None:
                lines.append(f"  {row['profile']:<38} {'-':>9} {'-':>7} {'-':>7} {limits}"
                             f"  {row['reason']}")
                continue
            lines.append(f"  {row['profile']:<38} {row['span_mm']:9.1f} "
                         f"{row['margin_mm']:7.2f} {row['p_stand']:7.0%} {limits}"
                         + ("" if row["buildable"] else f"  NOT BUILDABLE: {row['reason']}"))
        if report["unbuildable"] is not None:
            u = report["unbuildable"]
            lines.append(f"longer  {u['profile']}: {u['span_mm']:.1f} mm, but {u['reason']}")
        exact = [r for r in report["profiles"] if r["limit_finished_mm"] is not None]
        if exact:
            top = max(exact, key=lambda r: r["limit_finished_mm"])
            built = max((r for r in exact if r["limit_mm"] is not None),
                        key=lambda r: r["limit_mm"], default=None)
            lines.append(
                f"limit   placed exactly (no placement error), none of these profiles is "
                f"longer than {top['limit_finished_mm']:.1f} mm ({top['profile']}, finished)"
                + ("" if built is None else
                   f";\n        with every stage standing {built['limit_mm']:.1f} mm "
                   f"({built['profile']})"))
    return "\n".join(lines)


def analysis_report(path: str, *, friction: float = 0.0) -> dict[str, Any]:
    """`drake-bridge design --design FILE --analyze`: every stage of a design file by the
    3-D analysis (design/stability3d.py), sticks across the axis (x_mm) and turned off it
    included; a stage that falls is reported (its margin negative), not refused."""
    if not is_design_file(path):
        raise UsageError(f"--analyze needs --design FILE (.yaml, .yml, .json), got {path!r}")
    if friction < 0 or not math.isfinite(friction):
        raise UsageError(f"--friction must be >= 0, got {friction:g}")
    design = load_design_file(path, any_pose=True)
    margins = stage_margins(design, friction)
    return {
        "design": design.name, "analysis": "3-D", "sticks": len(design.placements),
        "friction": friction, "span_mm": design.span_mm(), "margin_mm": min(margins),
        "stands": min(margins) >= 0.0,
        "placements": [{"stick": k + 1, "level": p.level, "x_mm": p.x_mm, "y_mm": p.y_mm,
                        "yaw_deg": p.yaw_deg, "stage_margin_mm": m}
                       for k, (p, m) in enumerate(zip(design.placements, margins))]}


def format_analysis(report: dict[str, Any]) -> str:
    """analysis_report's text: one line per stage, then the smallest margin."""
    lines = [f"design {report['design']}: {report['sticks']} sticks, friction "
             f"{report['friction']:g}, 3-D analysis",
             f"{'stick':>5} {'level':>5} {'x (mm)':>8} {'y (mm)':>9} {'yaw (deg)':>9} "
             f"{'stage margin (mm)':>18}"]
    for p in report["placements"]:
        m = p["stage_margin_mm"]
        lines.append(f"{p['stick']:5d} {p['level']:5d} {p['x_mm']:8.2f} {p['y_mm']:9.2f} "
                     f"{p['yaw_deg']:9.2f} "
                     + (f"{m:18.3f}" if math.isfinite(m) else f"{'falls':>18}"))
    m = report["margin_mm"]
    lines.append(f"margin  {m:.3f} mm (smallest over the build's stages)" if math.isfinite(m)
                 else "margin  - (a stage falls whatever the contacts)")
    if not report["stands"]:
        lines[-1] += "  -- A STAGE FALLS"
    return "\n".join(lines)
