"""Drawing a scene graph from above: rooms by colour with labels, viewpoints, objects, edges.

Used for ``topdown.png`` (over the robot's map) and for inspecting a graph on its own.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.patches import Polygon as MplPolygon  # noqa: E402

from sysnav.scene.graph import SceneGraph  # noqa: E402

_PALETTE = plt.get_cmap("tab20")


def draw_scene_graph(ax: Axes, graph: SceneGraph, highlight: set[str] | None = None) -> None:
    highlight = highlight or set()
    rooms = list(graph.rooms.values())
    for k, room in enumerate(rooms):
        if len(room.polygon) >= 3:
            ax.add_patch(MplPolygon(room.polygon, closed=True, facecolor=_PALETTE(k % 20),
                                    alpha=0.35, edgecolor=_PALETTE(k % 20), lw=1.0, zorder=2))
        label = room.type.replace("_", " ") if room.type != "unknown" else "?"
        ax.text(room.centroid[0], room.centroid[1], f"{room.id}\n{label}\n{room.state}",
                fontsize=7, ha="center", va="center", zorder=9, weight="bold", color="#0d1b2a")
    for (a, b), door in graph.room_edges.items():
        ra, rb = graph.rooms.get(a), graph.rooms.get(b)
        if ra is None or rb is None:
            continue
        xs = [ra.centroid[0], door[0], rb.centroid[0]]
        ys = [ra.centroid[1], door[1], rb.centroid[1]]
        ax.plot(xs, ys, color="#6a040f", lw=1.5, zorder=6)
        ax.plot(door[0], door[1], marker="s", color="#6a040f", ms=5, zorder=7)
    vps = graph.viewpoints
    for v, o in graph.viewpoint_objects:
        if v in vps and o in graph.objects:
            p, q = vps[v].position, graph.objects[o].center
            ax.plot([p[0], q[0]], [p[1], q[1]], color="#adb5bd", lw=0.3, zorder=3)
    if vps:
        pts = np.array([v.position[:2] for v in vps.values()])
        ax.scatter(pts[:, 0], pts[:, 1], marker="^", s=28, color="#1d3557", zorder=8,
                   label="viewpoints")
    for o in graph.objects.values():
        colour = "#d00000" if o.id in highlight else ("#999999" if o.rejected else "#2a9d8f")
        ax.scatter([o.center[0]], [o.center[1]], s=22 if o.id in highlight else 10,
                   color=colour, zorder=8)
        ax.text(o.center[0], o.center[1] + 0.12, o.category.replace("_", " "), fontsize=4.5,
                ha="center", zorder=9, color=colour)


def render_scene_graph(graph: SceneGraph, out: str | Path, dpi: int = 150) -> None:
    fig, ax = plt.subplots(figsize=(9, 9))
    draw_scene_graph(ax, graph)
    ax.set_aspect("equal")
    ax.autoscale()
    ax.set_title(f"scene graph at t={graph.t:.1f} s: {len(graph.rooms)} rooms, "
                 f"{len(graph.viewpoints)} viewpoints, {len(graph.objects)} objects")
    fig.tight_layout()
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
