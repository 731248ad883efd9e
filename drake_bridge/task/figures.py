"""The build's pictures: the first camera view with its detections, the bridge from the
side (rendered), and a top and side view of designed against achieved positions."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from drake_bridge import lab
from drake_bridge.design.bridge import BridgeDesign
from drake_bridge.outputs import save_figure
from drake_bridge.perception.detection import detect_sticks
from drake_bridge.sessions.perceive import draw_overlay
from drake_bridge.visualization import write_png


def write_figures(out_dir: Path, handles, context, design: BridgeDesign, outcome,
                  first_frame, meshcat=None) -> dict:

    out_dir.mkdir(parents=True, exist_ok=True)
    files = {}
    if first_frame is not None:
        camera = handles.calibration.camera
        sticks = detect_sticks(first_frame, camera, handles.perception.method)
        files["camera"] = str(write_png(out_dir / "camera.png", caption_camera(
            draw_overlay(first_frame, sticks, camera), handles.perception.method,
            len(sticks))))
    side = handles.side_camera
    image = side.color_image_output_port().Eval(side.GetMyContextFromRoot(context))
    # Pixels per mm on the bridge's plane: the side camera's focal length over its distance.
    focal = side.default_color_render_camera().core().intrinsics().focal_y()
    distance = side.default_X_PB().translation()[0] - design.centre_xy[0]
    files["final"] = str(write_png(out_dir / "final.png", caption_final(
        np.array(image.data[:, :, :3], dtype=np.uint8), design, outcome,
        focal / distance / 1000)))
    files["summary"] = str(plot_summary(out_dir / "summary.png", design, outcome))
    if meshcat is not None and handles.station.replay is not None:
        files["replay"] = str(handles.station.replay.write_html(meshcat, out_dir / "replay.html"))
    return files


def _band(image: np.ndarray, lines: list[str], bar_px: float | None = None,
          bar_label: str = "") -> np.ndarray:
    """The image with a white band below it: the lines of text, and a scale bar."""
    h, w = image.shape[:2]
    band = np.full((22 * len(lines) + 12, w, 3), 255, np.uint8)
    for i, line in enumerate(lines):
        cv2.putText(band, line, (8, 20 + 22 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1,
                    cv2.LINE_AA)
    if bar_px:
        x1, y = w - 12, 18
        x0 = int(round(x1 - bar_px))
        cv2.rectangle(band, (x0, y - 1), (x1 - 1, y + 1), (0, 0, 0), -1)   # exactly bar_px
        cv2.putText(band, bar_label, (x0, y + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0),
                    1, cv2.LINE_AA)
    return np.concatenate([image, band], axis=0)


def outcome_words(outcome) -> str:
    levels = f"{outcome.levels} level" + ("" if outcome.levels == 1 else "s")
    return (f"{'stands' if outcome.stands else 'does not stand'}, {levels}, span "
            f"{outcome.span_mm:.1f} mm, {outcome.sticks_placed} of {outcome.sticks_total} "
            "sticks placed")


def caption_final(image: np.ndarray, design: BridgeDesign, outcome,
                  px_per_mm: float) -> np.ndarray:
    """final.png: the bridge from the side, after the settling window, with what it shows."""
    return _band(image, [f"{design.name} design: {outcome_words(outcome)}",
                         "seen from the +x side after settling; the bridge axis (world y) "
                         "runs left to right"], 50 * px_per_mm, "50 mm")


def caption_camera(image: np.ndarray, method: str, found: int) -> np.ndarray:
    """camera.png: the first overhead frame with what perception made of it."""
    return _band(image, [f"first overhead frame, perception '{method}': {found} sticks",
                         "arrow: a stick, yellow end to green end; red x: seen, no yaw",
                         "numbers: detections 1..N of this frame (not placements); red "
                         "cubes: calibration markers"])


def plot_summary(path: Path, design: BridgeDesign, outcome) -> Path:
    """Top view (x-y) and side view (y-z): designed outlines, achieved sticks filled."""
    # A Figure of its own, not pyplot: no backend switched, nothing left open (a notebook
    # calling this keeps its inline plots).
    from matplotlib.figure import Figure
    from matplotlib.patches import Polygon, Rectangle

    fig = Figure(figsize=(8, 6.5))
    top, side = fig.subplots(2, 1)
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
    ys = [1000 * p.design[1] for p in outcome.placements]
    y_range = (min(ys) - L / 2 - 10, max(ys) + L / 2 + 10)
    hx = 1000 * design.centre_xy[0]
    for ax_, title in ((top, "top view (mm)"), (side, "side view (mm)")):
        ax_.set_aspect("equal")
        ax_.set_xlim(*y_range)
        ax_.set_title(title)
        ax_.grid(alpha=0.3)
    top.set_ylim(hx - 40, hx + 40)
    top.set_xlabel("world y")
    top.set_ylabel("world x")
    side.set_xlabel("world y")
    side.set_ylabel("z")
    side.set_ylim(0, (design.levels + 1) * H)
    from matplotlib.lines import Line2D
    colour = "tab:green" if outcome.stands else "tab:red"
    side.legend(handles=[Line2D([], [], color="0.4", ls="--", label="designed"),
                         Rectangle((0, 0), 1, 1, fc=colour, alpha=0.45, label="as built"),
                         Line2D([], [], ls="", marker="$1.0$", color="k",
                                label="placement error (mm)")],
                loc="upper right", fontsize=8)
    fig.suptitle(f"{design.name} design: {outcome_words(outcome)}")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    return path
