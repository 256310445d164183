"""Ray casting over the world mesh with Embree (through ``embreex``): no Python loop per ray.

One ``RayCaster`` per world; the scene is built once and queried with batches of rays.
"""

from __future__ import annotations

from dataclasses import dataclass

import embreex.mesh_construction as _mc
import embreex.rtcore as _rtc
import embreex.rtcore_scene as _rs
import numpy as np

from sysnav.sim.mesh import WorldMesh


@dataclass
class Hits:
    """Per ray: distance (0 where nothing was hit within range), tag index (-1), triangle (-1)."""

    distance: np.ndarray
    tag: np.ndarray
    triangle: np.ndarray


class RayCaster:
    def __init__(self, mesh: WorldMesh) -> None:
        self.mesh = mesh
        self._device = _rtc.EmbreeDevice()
        self._scene = _rs.EmbreeScene(self._device)
        _mc.TriangleMesh(self._scene, np.ascontiguousarray(mesh.triangles, dtype=np.float32))

    @staticmethod
    def _origins(origins: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
        o = np.empty(shape, dtype=np.float32)
        o[...] = np.asarray(origins, dtype=np.float32)
        return o

    def distances(self, origins: np.ndarray, directions: np.ndarray, max_range: float = np.inf,
                  min_range: float = 0.0) -> np.ndarray:
        """Hit distances only (0 for a miss or out of range): the cheapest query, for LiDAR."""
        d = np.ascontiguousarray(directions, dtype=np.float32)
        dist = self._scene.run(self._origins(origins, d.shape), d, query="DISTANCE")
        dist[(dist > max_range) | (dist < min_range)] = 0.0
        return dist

    def cast(self, origins: np.ndarray, directions: np.ndarray, max_range: float = np.inf,
             min_range: float = 0.0) -> Hits:
        """Cast rays (unit ``directions``); hits nearer than ``min_range`` or beyond
        ``max_range`` count as misses."""
        d = np.ascontiguousarray(directions, dtype=np.float32)
        res = self._scene.run(self._origins(origins, d.shape), d, output=1)
        tri = res["primID"]
        dist = res["tfar"]
        miss = (tri < 0) | (dist > max_range) | (dist < min_range)
        tri[miss] = -1
        dist[miss] = 0.0
        return Hits(dist, self.mesh.triangle_tag[tri], tri)

    def first_tag(self, origins: np.ndarray, targets: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For segments from ``origins`` to ``targets``: the tag first hit, its distance
        (inf for none) and the segment lengths, to tell a hit on the target from one before."""
        vec = np.asarray(targets, dtype=np.float64) - np.asarray(origins, dtype=np.float64)
        length = np.linalg.norm(vec, axis=-1)
        dirs = vec / np.maximum(length, 1e-9)[..., None]
        hits = self.cast(np.broadcast_to(origins, dirs.shape), dirs)
        return hits.tag, np.where(hits.tag >= 0, hits.distance, np.inf), length
