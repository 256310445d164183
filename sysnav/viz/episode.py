"""The picture of one episode (``topdown.png``): what the robot built beside the truth.

Left, the robot's own map with its scene graph (rooms, doorways, viewpoints, objects), its
trajectory and the object it stopped at; right, the true world with the same trajectory and
the goal's target instances outlined.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon as MplPolygon  # noqa: E402

from sysnav.perception.mapping import OccupancyMap  # noqa: E402
from sysnav.scene.graph import SceneGraph  # noqa: E402
from sysnav.sim.world import World  # noqa: E402
from sysnav.viz.scene_graph import draw_scene_graph  # noqa: E402
from sysnav.viz.topdown import draw_world  # noqa: E402


def render_episode(out: str | Path, world: World, occ: OccupancyMap, graph: SceneGraph,
                   trajectory: np.ndarray, target_ids: list[str], title: str,
                   stopped_at: str | None = None) -> None:
    fig, (left, right) = plt.subplots(1, 2, figsize=(16, 8))
    g = occ.grid
    if g is not None:
        img = np.full(g.shape + (3,), 0.82)
        img[occ.free()] = 1.0
        img[occ.occupied()] = 0.15
        extent = (g.origin_x, g.origin_x + g.cols * g.resolution, g.origin_y,
                  g.origin_y + g.rows * g.resolution)
        left.imshow(img, origin="lower", extent=extent, zorder=0, interpolation="nearest")
    draw_scene_graph(left, graph, highlight={stopped_at} if stopped_at else set())
    draw_world(right, world, labels=True, object_labels=False)
    objs = world.object_by_id()
    for tid in target_ids:
        if tid in objs:
            right.add_patch(MplPolygon(objs[tid].corners_xy(), closed=True, fill=False,
                                       edgecolor="#d00000", lw=2.5, zorder=10))
    for ax in (left, right):
        if len(trajectory):
            ax.plot(trajectory[:, 0], trajectory[:, 1], color="#f77f00", lw=1.6, zorder=11,
                    label="trajectory")
            ax.plot(trajectory[0, 0], trajectory[0, 1], "o", color="#f77f00", ms=7, zorder=12)
            ax.plot(trajectory[-1, 0], trajectory[-1, 1], "*", color="#d00000", ms=14,
                    zorder=12)
        xmin, ymin, xmax, ymax = world.bounds()
        ax.set_xlim(xmin - 1, xmax + 1)
        ax.set_ylim(ymin - 1, ymax + 1)
        ax.set_aspect("equal")
    left.set_title("robot's map and scene graph")
    right.set_title("truth: rooms, objects, targets (red)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    plt.close(fig)
