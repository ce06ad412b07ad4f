"""vilrt: compile LiteViLNet models into plans and run them from Python.

    import vilrt
    vilrt.compile("model.onnx", "model.plan")                 # as `vilrt compile`
    engine = vilrt.Engine("model.plan", backend="cpu")
    ctx = engine.create_context()                             # one per thread
    out = ctx.run({"rgb": rgb, "geo": geo})                   # {"logits": ndarray}
    pipe = vilrt.Pipeline("model.plan")                       # whole frames
    r = pipe.segment(rgb="image.png", lidar="scan.bin", calib="calib.txt")
    r.mask, r.overlay, r.command["v"], r.latency["total_ms"]

Errors are vilrt.Error subclasses, one per category (InvalidArgumentError, InvalidModelError,
UnsupportedError, IoError, DeviceError, InternalError), carrying the C++ message.
"""
from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple, Optional, Tuple

import numpy as np


class TensorInfo(NamedTuple):
    """An input or output of a plan: name, shape and element type ("float32")."""
    name: str
    shape: Tuple[int, ...]
    dtype: str


@dataclasses.dataclass
class SegmentResult:
    """What Pipeline.segment() returns (arrays at camera resolution unless named otherwise).

    mask: H x W uint8 (0/255 road); prob: H x W float32 road probability; prob_input: the same at
    network resolution; heatmap: H x W x 3 uint8 BGR or None; overlay: H x W x 3 uint8 BGR (mask
    tinted over the image, path drawn); path: N x 5 float64 (row, left, right, raw centre, smoothed
    centre), bottom-up; command: {"valid", "v", "omega", "curvature", ...}; latency: per-stage
    milliseconds {"preprocess_ms", "geometry_ms", "rgb_ms", "upload_ms", "model_ms",
    "download_ms", "postprocess_ms", "total_ms", "transfers_measured"}; geometry: "adi" or "depth3".
    """
    mask: np.ndarray
    prob: np.ndarray
    prob_input: np.ndarray
    heatmap: Optional[np.ndarray]
    overlay: np.ndarray
    path: np.ndarray
    command: dict
    latency: dict
    geometry: str


from ._vilrt import *  # noqa: E402,F401,F403
from ._vilrt import __version__, plan_format_version  # noqa: E402,F401
