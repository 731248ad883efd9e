"""The build's pictures: the first camera view with its detections, the bridge from the
side (rendered), and a top and side view of designed against achieved positions."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drake_bridge import lab
from drake_bridge.design.bridge import BridgeDesign


def write_figures(out_dir: Path, handles, context, design: BridgeDesign, outcome,
                  first_frame, meshcat=None) -> dict:
    from drake_bridge.perception.detection import detect_sticks
    from drake_bridge.sessions.perceive import draw_overlay
    from drake_bridge.visualization import write_html_replay, write_png

    out_dir.mkdir(parents=True, exist_ok=True)
    files = {}
    if first_frame is not None:
        camera = handles.calibration.camera
        sticks = detect_sticks(first_frame, camera, handles.perception.method)
        files["camera"] = str(write_png(out_dir / "camera.png",
                                        draw_overlay(first_frame, sticks, camera)))
    side = handles.side_camera
    image = side.color_image_output_port().Eval(side.GetMyContextFromRoot(context))
    files["final"] = str(write_png(out_dir / "final.png",
                                   np.array(image.data[:, :, :3], dtype=np.uint8)))
    files["summary"] = str(plot_summary(out_dir / "summary.png", design, outcome))
    if meshcat is not None and handles.station.meshcat_visualizer is not None:
        files["replay"] = str(write_html_replay(handles.station.meshcat_visualizer, meshcat,
                                                out_dir / "replay.html"))
    return files


def plot_summary(path: Path, design: BridgeDesign, outcome) -> Path:
    """Top view (x-y) and side view (y-z): designed outlines, achieved sticks filled."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon, Rectangle

    fig, (top, side) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    L, W, H = lab.STICK_LENGTH * 1000, lab.STICK_WIDTH * 1000, lab.STICK_HEIGHT * 1000

    def footprint(x, y, yaw_deg):
        a = np.radians(yaw_deg)
        c, s = np.cos(a), np.sin(a)
        local = np.array([[L / 2, W / 2], [-L / 2, W / 2], [-L / 2, -W / 2], [L / 2, -W / 2]])
        xy = local @ np.array([[c, s], [-s, c]]) + [x * 1000, y * 1000]
        return xy[:, ::-1]  # drawn with y across, as the side view

    for po in outcome.placements:
        dx, dy, dz, dyaw = po.design
        top.add_patch(Polygon(footprint(dx, dy, dyaw), fill=False, ec="0.4", ls="--"))
        side.add_patch(Rectangle((dy * 1000 - L / 2, dz * 1000 - H / 2), L, H, fill=False,
                                 ec="0.4", ls="--"))
        if po.achieved is not None:
            ax, ay, az, ayaw = po.achieved
            colour = "tab:green" if outcome.stands else "tab:red"
            top.add_patch(Polygon(footprint(ax, ay, ayaw), alpha=0.45, fc=colour, ec=colour))
            half = L / 2 * abs(np.sin(np.radians(ayaw))) + W / 2 * abs(np.cos(np.radians(ayaw)))
            side.add_patch(Rectangle((ay * 1000 - half, az * 1000 - H / 2), 2 * half, H,
                                     alpha=0.45, fc=colour, ec=colour))
            side.annotate(f"{po.error_mm:.1f}", (ay * 1000, az * 1000), ha="center",
                          va="center", fontsize=7)
    for ax_, title in ((top, "top view (mm)"), (side, "side view (mm)")):
        ax_.set_aspect("equal")
        ax_.autoscale_view()
        ax_.set_title(title)
        ax_.grid(alpha=0.3)
    top.set_xlabel("y")
    top.set_ylabel("x")
    side.set_xlabel("y")
    side.set_ylabel("z")
    side.set_ylim(0, (design.levels + 1) * H)
    fig.suptitle(f"{design.name}: {'stands' if outcome.stands else 'does not stand'}, "
                 f"{outcome.levels} levels, span {outcome.span_mm:.1f} mm "
                 f"(dashed: design; filled: as built; numbers: error mm)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
