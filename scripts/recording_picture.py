"""A picture of a rerun recording's last moment, drawn from the ``.rrd`` file alone (rerun's
own reader): the map, rooms, path, objects, viewpoints, scene-graph edges, target and LiDAR
from above, beside the last panorama with its detections and the last reasoner lines.

Run: ``python scripts/recording_picture.py RUN.rrd --out PNG`` (the README's picture is
``sysnav demo --record demo.rrd`` drawn this way).
"""

from __future__ import annotations

import argparse
import io
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402


def last_values(path: Path) -> dict[str, dict[str, object]]:
    """Per entity, each component's value at the latest ``sim_time`` it was logged."""
    from rerun.chunk import RrdReader

    latest: dict[str, tuple[int, dict[str, object]]] = {}
    texts: list[tuple[int, str]] = []
    for chunk in RrdReader(path).stream():
        batch = chunk.to_record_batch()
        if chunk.is_static or "sim_time" not in batch.schema.names:
            continue
        t = batch.column("sim_time").cast("int64").to_pylist()
        entity = chunk.entity_path.lstrip("/")
        cols = {n.split(":", 1)[1]: batch.column(n) for n in batch.schema.names if ":" in n}
        for i, ti in enumerate(t):
            if entity == "reasoner":
                texts.append((ti, " ".join(cols["text"][i].as_py())))
            elif entity not in latest or ti >= latest[entity][0]:
                latest[entity] = (ti, {k: c[i].as_py() for k, c in cols.items()})
    out = {k: v for k, (_, v) in latest.items()}
    out["reasoner"] = {"lines": [s for _, s in sorted(texts)][-6:]}
    return out


def draw(values: dict[str, dict[str, object]], out: Path) -> None:
    fig = plt.figure(figsize=(13, 6.4), dpi=100)
    top = fig.add_axes([0.02, 0.05, 0.42, 0.9])
    pano = fig.add_axes([0.47, 0.42, 0.52, 0.55])
    text = fig.add_axes([0.47, 0.02, 0.52, 0.36])
    m = values.get("world/map")
    if m:
        # One image: its components are lists of one.
        w, h = m["format"][0]["width"], m["format"][0]["height"]
        img = np.frombuffer(bytes(m["buffer"][0]), dtype=np.uint8).reshape(h, w)
        x0, y0 = m["translation"][0][:2]
        s = m["scale"][0][0]
        top.imshow(img, cmap="gray", origin="lower", extent=(x0, x0 + w * s, y0, y0 + h * s),
                   vmin=0, vmax=255)
    rooms = values.get("world/rooms", {})
    for strip, label in zip(rooms.get("strips") or [], rooms.get("labels") or []):
        xy = np.asarray(strip)[:, :2]
        top.plot(xy[:, 0], xy[:, 1], lw=1.2)
        top.text(*xy.mean(axis=0), label, fontsize=7, ha="center")
    for strip in values.get("world/edges", {}).get("strips") or []:
        xy = np.asarray(strip)[:, :2]
        top.plot(xy[:, 0], xy[:, 1], color="tab:purple", lw=0.4, alpha=0.6)
    lidar = np.asarray(values.get("world/lidar", {}).get("positions") or np.zeros((0, 3)))
    if len(lidar):
        top.scatter(lidar[:, 0], lidar[:, 1], s=0.2, color="tab:cyan")
    objs = values.get("world/objects", {})
    for c, hs, label in zip(objs.get("centers") or [], objs.get("half_sizes") or [],
                            objs.get("labels") or []):
        top.add_patch(plt.Rectangle((c[0] - hs[0], c[1] - hs[1]), 2 * hs[0], 2 * hs[1],
                                    fill=False, color="tab:orange", lw=0.8))
        top.text(c[0], c[1], label, fontsize=5, color="tab:brown")
    vps = np.asarray(values.get("world/viewpoints", {}).get("positions") or np.zeros((0, 3)))
    if len(vps):
        top.scatter(vps[:, 0], vps[:, 1], marker="^", color="tab:green", s=25)
    for strip in values.get("world/path", {}).get("strips") or []:
        xy = np.asarray(strip)[:, :2]
        top.plot(xy[:, 0], xy[:, 1], color="tab:red", lw=1.5)
    tgt = values.get("world/target", {}).get("positions") or []
    if tgt:
        top.scatter([tgt[0][0]], [tgt[0][1]], marker="*", s=200, color="gold",
                    edgecolors="black")
    known = np.argwhere(img != 128) if m else np.zeros((0, 2))
    if len(known):
        (r0, c0), (r1, c1) = known.min(axis=0), known.max(axis=0)
        top.set_xlim(x0 + (c0 - 20) * s, x0 + (c1 + 20) * s)
        top.set_ylim(y0 + (r0 - 20) * s, y0 + (r1 + 20) * s)
    top.set_aspect("equal")
    top.set_title("map, rooms, graph, path and target (last moment)", fontsize=9)
    p = values.get("camera/panorama")
    if p:
        pano.imshow(Image.open(io.BytesIO(bytes(p["blob"][0]))))
        det = values.get("camera/panorama/detections", {})
        for c, hs, label in zip(det.get("centers") or [], det.get("half_sizes") or [],
                                det.get("labels") or []):
            pano.add_patch(plt.Rectangle((c[0] - hs[0], c[1] - hs[1]), 2 * hs[0], 2 * hs[1],
                                         fill=False, color="yellow", lw=1))
            pano.text(c[0] - hs[0], c[1] - hs[1] - 3, label, fontsize=6, color="yellow")
    pano.set_axis_off()
    pano.set_title("last panorama and its detections", fontsize=9)
    text.set_axis_off()
    text.text(0, 1, "reasoner, last decisions:\n" + "\n".join(
        values["reasoner"]["lines"]), va="top", fontsize=7, family="monospace", wrap=True)
    fig.savefig(out)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rrd")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    if not Path(args.rrd).is_file():
        print(f"error: no recording {args.rrd}", file=sys.stderr)
        return 2
    draw(last_values(Path(args.rrd)), Path(args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
