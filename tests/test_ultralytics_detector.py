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
