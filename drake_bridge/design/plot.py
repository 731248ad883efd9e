"""Side view of a bridge (the bridge's vertical plane) with the balancing contact forces."""

from __future__ import annotations

from pathlib import Path

from drake_bridge import lab
from drake_bridge.design.bridge import LEVEL_MM, STICK_MM
from drake_bridge.design.stability import StabilityResult
from drake_bridge.outputs import save_figure

BLOCK_COLOURS = ("#f2d11a", "#80268f", "#1aad40")  # yellow, purple, green


STICK_WEIGHT_N = lab.STICK_MASS * 9.81
PLOT_SOFTWARE = "drake_bridge design --plot"   # marks a plot as ours (it may be replaced)


def is_design_plot(path) -> bool:
    try:
        with open(path, "rb") as f:
            return PLOT_SOFTWARE.encode() in f.read(4096)
    except OSError:
        return False


def plot_side_view(result: StabilityResult, path: str | Path, title: str = "") -> Path:
    """The side view (draw_side_view) written to a PNG."""
    # A Figure of its own, not pyplot: no backend switched, nothing left open (a notebook
    # calling this keeps its inline plots).
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.2))
    draw_side_view(result, fig.subplots(), title)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    save_figure(fig, path, dpi=120, metadata={"Software": PLOT_SOFTWARE})
    return path


def draw_side_view(result: StabilityResult, ax, title: str = "") -> None:
    """The sticks seen from the side with the contact forces of a balancing solution
    (arrows, red where a contact has no room left) on a matplotlib Axes."""
    from matplotlib.patches import Rectangle

    ys = [s.y_mm for s in result.sticks]
    left, right = min(ys) - STICK_MM, max(ys) + STICK_MM
    ax.axhspan(-8, 0, color="#ccc7bd", zorder=0)
    for i, s in enumerate(result.sticks):
        z0 = (s.level - 1) * LEVEL_MM
        for b, colour in enumerate(BLOCK_COLOURS):
            y0 = s.y_mm - STICK_MM / 2 + b * STICK_MM / 3
            ax.add_patch(Rectangle((y0, z0), STICK_MM / 3, LEVEL_MM, facecolor=colour,
                                   edgecolor="black", lw=0.6, alpha=0.85, zorder=1))
        ax.text(s.y_mm, z0 + LEVEL_MM / 2, str(i + 1), ha="center", va="center", fontsize=8,
                color="white", zorder=3)
    scale = 12.0  # mm of arrow per stick weight
    lowest = 0.0  # the lowest arrow tail (mm): the axes reach below it
    if result.forces is not None:
        for contact, f in zip(result.contacts, result.forces):
            binding = contact in result.binding
            for p, (py, pz) in enumerate(contact.points(0.0)):
                n, t = f[2 * p], f[2 * p + 1]
                if abs(n) + abs(t) < 1e-6:
                    continue
                fy, fz = (n, t) if contact.kind == "end" else (t, n)
                lowest = min(lowest, pz - scale * fz)
                ax.annotate("", xy=(py, pz), xytext=(py - scale * fy, pz - scale * fz),
                            arrowprops=dict(arrowstyle="->", lw=1.4,
                                            color="red" if binding else "black"), zorder=4)
    top = max(s.level for s in result.sticks) * LEVEL_MM + 20
    if result.forces is not None:   # the force scale, top left: one stick's weight
        y0 = left + 5
        ax.annotate("", xy=(y0 + scale, top - 8), xytext=(y0, top - 8),
                    arrowprops=dict(arrowstyle="->", lw=1.4, color="black"))
        ax.text(y0 + scale + 3, top - 8, f"one stick's weight ({STICK_WEIGHT_N:.2f} N); red: "
                "binding contacts; numbers: the build order", va="center", fontsize=8)
    ax.set_xlim(left, right)
    ax.set_ylim(min(-10.0, lowest - 5.0), top)
    ax.set_aspect("equal")
    ax.set_xlabel("offset from the bridge centre along the bridge (mm)")
    ax.set_ylabel("height (mm)")
    ax.set_title(title or f"margin {result.margin_mm:.2f} mm")
