"""One JPEG encoder for the stored panoramas and the images sent to a VLM."""

from __future__ import annotations

import io

import numpy as np


def encode_jpeg(rgb: np.ndarray, size: tuple[int, int] | None = None, quality: int = 85
                ) -> bytes:
    """The image's first three channels as JPEG bytes, resized to ``size`` (width, height)
    when given."""
    from PIL import Image

    img = Image.fromarray(np.ascontiguousarray(rgb[..., :3]).astype(np.uint8))
    if size is not None and size != img.size:
        img = img.resize(size)
    buf = io.BytesIO()
    img.save(buf, format="JPEG", quality=quality)
    return buf.getvalue()
