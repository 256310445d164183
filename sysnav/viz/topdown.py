"""Top-down pictures of a world: rooms by type, walls with door openings, objects, a scale bar.

Matplotlib with the Agg back-end, so it renders headless on a laptop or in CI.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.patches import Patch, Polygon as MplPolygon  # noqa: E402

from sysnav.sim.world import World, wall_piece_segments  # noqa: E402

ROOM_COLOURS = {
    "living_room": "#f6d6a8", "kitchen": "#c8e6c9", "bedroom": "#c5cae9", "bathroom": "#b2ebf2",
    "dining_room": "#ffe0b2", "office": "#d7ccc8", "hallway": "#eeeeee", "laundry": "#e1f5fe",
    "corridor": "#eeeeee", "classroom": "#fff9c4", "conference_room": "#f8bbd0", "lab": "#dcedc8",
    "lounge": "#ffccbc", "pantry": "#c8e6c9", "restroom": "#b2ebf2", "storage": "#cfd8dc",
}
OBJECT_RGB = {
    "black": "#222222", "white": "#f4f4f4", "gray": "#8a8a8a", "red": "#d32f2f",
    "orange": "#f57c00", "yellow": "#fbc02d", "green": "#388e3c", "blue": "#1976d2",
    "purple": "#7b1fa2", "pink": "#f06292", "brown": "#795548", "beige": "#d7c4a1",
}


def _room_colour(rtype: str) -> str:
    if rtype in ROOM_COLOURS:
        return ROOM_COLOURS[rtype]
    h = sum(ord(c) for c in rtype) % 360
    return matplotlib.colors.hsv_to_rgb((h / 360, 0.25, 0.95))


def draw_world(ax: Axes, world: World, labels: bool = True, object_labels: bool = True) -> None:
    """Draw ``world`` onto ``ax`` in map coordinates (metres)."""
    xmin, ymin, xmax, ymax = world.bounds()
    span = max(xmax - xmin, ymax - ymin)
    font = float(np.clip(260 / max(span, 1.0), 3.0, 9.0))
    for room in world.rooms:
        ax.add_patch(MplPolygon(room.polygon, closed=True, facecolor=_room_colour(room.type),
                                edgecolor="none", zorder=1))
    for wall in world.walls:
        for a, b, zb, _ in wall_piece_segments(wall, world.doors):
            if zb > 0.01:
                ax.plot([a[0], b[0]], [a[1], b[1]], color="#9e9e9e", lw=0.6, ls=":", zorder=3)
            else:
                ax.plot([a[0], b[0]], [a[1], b[1]], color="#263238",
                        lw=max(1.0, wall.thickness * 200 / max(span, 1.0) * 2), zorder=3,
                        solid_capstyle="butt")
    for door in world.doors:
        c = np.asarray(door.center)
        u = np.array([math.cos(door.yaw), math.sin(door.yaw)]) * door.width / 2
        colour = "#43a047" if door.extra.get("kind") == "opening" else "#e53935"
        ax.plot([c[0] - u[0], c[0] + u[0]], [c[1] - u[1], c[1] + u[1]], color=colour, lw=1.2,
                zorder=4, solid_capstyle="butt")
    for obj in world.objects:
        face = OBJECT_RGB.get(obj.color or "", "#bdbdbd")
        ax.add_patch(MplPolygon(obj.corners_xy(), closed=True, facecolor=face,
                                edgecolor="#37474f", lw=0.4,
                                zorder=6 if obj.support else 5, alpha=0.9))
        if object_labels:
            ax.text(obj.center[0], obj.center[1], obj.name.replace("_", " "),
                    fontsize=font * 0.55, ha="center", va="center", zorder=8, color="#111111",
                    clip_on=True)
    if labels:
        for room in world.rooms:
            p = room.shape.representative_point()
            ax.text(p.x, p.y, f"{room.type.replace('_', ' ')}\n{room.id}", fontsize=font,
                    ha="center", va="center", zorder=9, weight="bold", color="#1a237e",
                    alpha=0.75)
    _scale_bar(ax, xmin, ymin, span)
    ax.set_xlim(xmin - 0.05 * span, xmax + 0.05 * span)
    ax.set_ylim(ymin - 0.08 * span, ymax + 0.05 * span)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _scale_bar(ax: Axes, xmin: float, ymin: float, span: float) -> None:
    length = 1.0 if span < 8 else 2.0 if span < 20 else 5.0 if span < 60 else 10.0
    y = ymin - 0.05 * span
    ax.plot([xmin, xmin + length], [y, y], color="black", lw=2.5, solid_capstyle="butt")
    ax.text(xmin + length / 2, y + 0.012 * span, f"{length:g} m", ha="center", va="bottom",
            fontsize=7)


def render_world(world: World, out: str | Path, dpi: int = 150) -> None:
    """Write a top-down PNG of ``world`` with a legend of the room types present."""
    xmin, ymin, xmax, ymax = world.bounds()
    aspect = (ymax - ymin + 1) / max(xmax - xmin + 1, 1e-6)
    width = 10.0 if xmax - xmin < 30 else 16.0
    fig, ax = plt.subplots(figsize=(width, max(4.0, min(width * aspect + 1.5, 20.0))))
    draw_world(ax, world)
    types = sorted({r.type for r in world.rooms})
    handles = [Patch(facecolor=_room_colour(t), edgecolor="#555555", label=t.replace("_", " "))
               for t in types]
    handles += [Patch(facecolor="#e53935", label="door"),
                Patch(facecolor="#43a047", label="open-plan opening")]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8,
              frameon=False)
    ax.set_title(f"{world.name}: {len(world.rooms)} rooms, {world.floor_area():.0f} m², "
                 f"{len(world.objects)} objects")
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
