"""The `drake-bridge design` report: a design, its stages, span, margin and robustness."""

from __future__ import annotations

import math

from drake_bridge.design import DESIGNS, get_design
from drake_bridge.design.robustness import e95, p_stand
from drake_bridge.design.stability import analyze_build


def design_report(name: str, n_sticks: int = 11, friction: float = 0.0, error_mm: float = 2.0,
                  samples: int = 200) -> dict:
    """Everything `drake-bridge design` prints, as plain data (sticks numbered from 1 in the
    build order, as the plot numbers them)."""
    from drake_bridge.design.files import is_design_file

    if name not in DESIGNS and not is_design_file(name):
        raise ValueError(f"--design must be one of {', '.join(DESIGNS)}, got {name!r}")
    if n_sticks < 3 or n_sticks % 2 == 0:
        raise ValueError(f"--sticks must be an odd number >= 3 (two mirrored towers and a top "
                         f"stick), got {n_sticks}")
    if friction < 0 or not math.isfinite(friction):
        raise ValueError(f"--friction must be >= 0, got {friction:g}")
    if error_mm < 0 or not math.isfinite(error_mm):
        raise ValueError(f"--error-mm must be >= 0, got {error_mm:g}")
    if samples < 10:
        raise ValueError(f"--samples must be >= 10, got {samples}")
    design = get_design(name, n_sticks, friction, error_mm)
    analysis = analyze_build(design, friction)
    final = analysis.final
    return {
        "design": design.name,
        "sticks": len(design.placements),
        "friction": friction,
        "error_mm": error_mm,
        "span_mm": design.span_mm(),
        "margin_mm": analysis.margin_mm,
        "buildable": analysis.buildable,
        "p_stand": p_stand(design, error_mm, friction, samples),
        "e95_mm": e95(design, friction, samples),
        "binding": [c.describe() for c in final.binding],
        "centre_xy": list(design.centre_xy),
        "placements": [
            {"stick": k + 1, "level": p.level, "y_mm": p.y_mm, "yaw_deg": p.yaw_deg,
             "stage_margin_mm": stage.margin_mm}
            for k, (p, stage) in enumerate(zip(design.placements, analysis.stages))],
        "_analysis": analysis,
    }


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
    return "\n".join(lines)
