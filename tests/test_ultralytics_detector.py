"""The real-detector adapter: its pre- and post-processing on a synthetic panorama, its errors,
and the model itself where ultralytics and local weights exist."""

from __future__ import annotations

import importlib.util
import os

import numpy as np
import pytest

from sysnav.errors import SysNavInputError
from sysnav.perception.ultralytics_detector import (UltralyticsConfig, UltralyticsDetector,
                                                    box_mask, to_detections, unwrap_boxes,
                                                    wrap_pad)


def test_wrap_pad_and_unwrap_round_trip_across_the_seam():
    rgb = np.zeros((100, 400, 3), dtype=np.uint8)
    rgb[:, :10] = 255
    rgb[:, -15:] = 255
    padded, pad = wrap_pad(rgb, 0.1)
    assert padded.shape == (100, 480, 3) and pad == 40
    assert (padded[:, 25:40] == 255).all() and (padded[:, 40:50] == 255).all()
    box = np.array([[25.0, 10.0, 50.0, 90.0]])
    back = unwrap_boxes(box, pad, 400)
    assert back[0, 0] == pytest.approx(385.0) and back[0, 2] == pytest.approx(410.0)
    mask = box_mask(back[0], 100, 400)
    assert mask[10:90, :10].all() and mask[10:90, 385:].all() and not mask[:, 20:380].any()
    assert not mask[:10].any() and not mask[90:].any()


def test_duplicates_across_the_seam_merge_and_classes_map_to_prompts():
    boxes = np.array([[390.0, 10, 410, 50], [-10.0, 12, 10, 50], [100, 10, 150, 60]])
    dets = to_detections(boxes, np.array([0, 0, 1]), np.array([0.6, 0.8, 0.5]),
                         ["chair", "tv_monitor"], (100, 400), "pano_3")
    assert [d.category for d in dets] == ["chair", "tv_monitor"]
    assert dets[0].confidence == pytest.approx(0.8) and dets[0].image_id == "pano_3"


def test_missing_weights_are_a_clear_error(tmp_path):
    with pytest.raises(SysNavInputError, match="detector weights not found"):
        UltralyticsDetector(UltralyticsConfig(str(tmp_path / "yolov8s-world.pt")))


@pytest.mark.skipif(importlib.util.find_spec("ultralytics") is None,
                    reason="ultralytics is not installed (optional extra sysnav[detector])")
@pytest.mark.skipif(not os.environ.get("SYSNAV_YOLO_WORLD_WEIGHTS"),
                    reason="no local YOLO-World weights (set SYSNAV_YOLO_WORLD_WEIGHTS); none "
                           "can be downloaded here")
def test_real_model_runs_on_a_panorama():
    det = UltralyticsDetector(UltralyticsConfig(os.environ["SYSNAV_YOLO_WORLD_WEIGHTS"]))
    out = det.detect(np.zeros((512, 1024, 3), dtype=np.uint8), ["chair"], "p")
    assert isinstance(out, list)


class _Boxes:
    def __init__(self, xyxy, cls, conf) -> None:
        self.xyxy, self.cls, self.conf = xyxy, cls, conf

    def __len__(self) -> int:
        return len(self.xyxy)


class _Result:
    def __init__(self, boxes: _Boxes) -> None:
        self.boxes = boxes


class RedSquareModel:
    """A stand-in for YOLO-World with a real detector's limit: it finds the red blobs of its
    input at least ``min_side`` pixels across once the input is resized to ``imgsz``."""

    def __init__(self, min_side: float = 6.0) -> None:
        self.min_side = min_side
        self.inputs: list[tuple[int, int]] = []

    def set_classes(self, names) -> None:
        self.names = list(names)

    def predict(self, image, conf, imgsz, device, verbose):
        from scipy import ndimage

        self.inputs.append(image.shape[:2])
        resize = imgsz / max(image.shape[:2])
        red = (image[..., 0] > 200) & (image[..., 1] < 50)
        labels, _ = ndimage.label(red)
        boxes = []
        for sl in ndimage.find_objects(labels):
            rows, cols = sl
            if min(rows.stop - rows.start, cols.stop - cols.start) * resize >= self.min_side:
                boxes.append([cols.start, rows.start, cols.stop, rows.stop])
        xyxy = np.array(boxes, dtype=float).reshape(-1, 4)
        return [_Result(_Boxes(xyxy, np.zeros(len(xyxy)), np.full(len(xyxy), 0.7)))]


def _panorama_with_squares(squares: list[tuple[int, int, int]]) -> np.ndarray:
    """A 3840x1920 image with red squares (row, column, side in full pixels)."""
    full = np.full((1920, 3840, 3), 90, dtype=np.uint8)
    for r, c, side in squares:
        full[r:r + side, np.arange(c, c + side) % 3840] = (255, 0, 0)
    return full


def _working(full: np.ndarray) -> np.ndarray:
    return full[(np.arange(512) * 3.75).astype(int)][
        :, (np.arange(1024) * 3.75).astype(int)]


def test_tiles_of_the_full_image_find_what_the_working_image_is_too_small_for():
    """A 24-pixel square in a 3840x1920 panorama is 6 pixels of the 1024x512 working image:
    too small for the model there, found in its tile, its box back in working pixels."""
    from sysnav.types import HeldImage

    full = _panorama_with_squares([(1000, 1500, 24)])
    working = _working(full)
    model = RedSquareModel(min_side=12.0)
    det = UltralyticsDetector(UltralyticsConfig("unused.pt", image_size=1280), model=model)
    assert det.detect(working, ["cup"], "p") == []
    out = det.detect(working, ["cup"], "p", full=HeldImage(full))
    assert len(out) == 1 and out[0].category == "cup"
    rows, cols = np.nonzero(out[0].mask)
    assert abs(rows.min() - 1000 / 3.75) <= 1 and abs(rows.max() + 1 - 1024 / 3.75) <= 1
    assert abs(cols.min() - 1500 / 3.75) <= 1 and abs(cols.max() + 1 - 1524 / 3.75) <= 1
    # Every tile went to the model as a square of a quarter of the width, grown at its edges.
    assert all(abs(h - w) <= 2 * 144 + 1 for h, w in model.inputs[1:])


def test_an_object_cut_by_a_tile_edge_or_the_seam_is_one_detection():
    from sysnav.types import HeldImage

    full = _panorama_with_squares([(900, 960 - 40, 80), (300, 3840 - 30, 60)])
    det = UltralyticsDetector(UltralyticsConfig("unused.pt"), model=RedSquareModel())
    out = det.detect(_working(full), ["box"], "p", full=HeldImage(full))
    assert len(out) == 2
    areas = sorted(int(d.mask.sum()) for d in out)
    assert areas[0] == pytest.approx((60 / 3.75) ** 2, rel=0.35)
    assert areas[1] == pytest.approx((80 / 3.75) ** 2, rel=0.35)
    seam = [d for d in out if d.mask[:, 0].any()]
    assert len(seam) == 1 and seam[0].mask[:, -1].any()


def test_tile_grid_covers_the_panorama_with_square_wrapping_tiles():
    from sysnav.perception.ultralytics_detector import tile_grid

    tiles = tile_grid(3840, 1920, 4, 0.15)
    assert len(tiles) == 8
    seen = np.zeros((1920, 3840), dtype=bool)
    for rows, cols in tiles:
        seen[np.ix_(rows, cols)] = True
        assert len(cols) == 960 + 2 * 144
    assert seen.all()
    assert tiles[0][1][0] == 3840 - 144
