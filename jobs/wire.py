"""Box stacks as task fields: little-endian float64 bytes in base64 text (exact, and cheap)."""

from __future__ import annotations

import base64
import binascii

import numpy as np


def encode_boxes(boxes: np.ndarray) -> str:
    """The text of a stack of boxes (any shape; the reader knows ``n_x``)."""
    return base64.b64encode(np.ascontiguousarray(boxes, dtype="<f8").tobytes()).decode("ascii")


def decode_boxes(text: str, n_x: int) -> np.ndarray:
    """The ``(k, 2, n_x)`` stack of boxes that :func:`encode_boxes` wrote as ``text``."""
    try:
        raw = base64.b64decode(text, validate=True)
    except binascii.Error as exc:
        raise ValueError(f"boxes are not base64 text: {exc}") from None
    if len(raw) % (16 * n_x):
        raise ValueError(f"{len(raw)} bytes are not a whole number of boxes of {n_x} variables")
    return np.frombuffer(raw, dtype="<f8").astype(float).reshape(-1, 2, n_x)
