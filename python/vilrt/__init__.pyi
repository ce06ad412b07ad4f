"""Type stubs of the vilrt Python module (the extension vilrt._vilrt and the package's own types)."""
from __future__ import annotations

import os
from typing import Any, Dict, List, NamedTuple, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str
plan_format_version: int

PathLike = Union[str, os.PathLike]

class Error(RuntimeError):
    """Base of every vilrt error; str() is the C++ message with its category prefix."""
class InvalidArgumentError(Error, ValueError):
    """A wrong argument: unknown name, wrong shape or dtype, bad option."""
class InvalidModelError(Error):
    """A graph, model or plan that fails verification."""
class UnsupportedError(Error):
    """Valid input that vilrt does not implement."""
class IoError(Error, OSError):
    """A file missing, unreadable, truncated or corrupt."""
class DeviceError(Error):
    """No device, a missing feature, device lost."""
class InternalError(Error):
    """A bug in vilrt."""
class ConversionWarning(UserWarning):
    """An input array was converted (copied) to C-contiguous float32."""

class TensorInfo(NamedTuple):
    name: str
    shape: Tuple[int, ...]
    dtype: str

def compile(model_path: PathLike, output: PathLike, *, precision: str = "fp32", backend: str = "cpu",
            fp32_nodes: Sequence[str] = (), shapes: Optional[str] = None) -> str:
    """Compiles a model (.onnx or .vgraph) into a plan file, as `vilrt compile`; returns the plan's path.

    precision: "fp32" or "fp16"; backend: "cpu" or "vulkan"; fp32_nodes: source nodes kept FP32
    under fp16; shapes: ONNX input shapes, "rgb:1x3x96x320,geo:1x3x96x320".
    Raises IoError (file), InvalidModelError, UnsupportedError, InvalidArgumentError.
    """

class Engine:
    """A loaded, verified plan prepared for a backend. Immutable; share it between threads."""
    def __init__(self, plan: PathLike, *, backend: str = "auto", threads: int = 0, fallback: str = "allow-cpu",
                 profile: bool = False, log_config: bool = False) -> None:
        """backend: "auto" (the plan's), "cpu" or "vulkan"; threads: CPU workers per context (0 = one per
        core); fallback: "allow-cpu" (kernels the backend cannot run go to the CPU) or "strict"."""
    @property
    def inputs(self) -> List[TensorInfo]: ...
    @property
    def outputs(self) -> List[TensorInfo]: ...
    @property
    def backend(self) -> str: ...
    @property
    def plan_hash(self) -> int: ...
    def describe(self) -> str:
        """The effective configuration (the line logged at load)."""
    def fallback_report(self) -> Dict[str, Any]:
        """{"backend", "backends", "note", "kernels", "on_cpu": [{"index", "name", "kind", "reason"}]}."""
    def create_context(self) -> Context:
        """A new inference stream; it keeps this engine alive."""

class Context:
    """One inference stream of an Engine, used by one Python thread at a time."""
    @property
    def engine(self) -> Engine: ...
    @property
    def last_run_ms(self) -> float:
        """Milliseconds the last run() spent in the C++ ExecutionContext::run() alone (0 before the first
        run); run()'s wall time minus this is the Python call overhead."""
    def run(self, inputs: Optional[Dict[str, npt.ArrayLike]] = None) -> Dict[str, np.ndarray]:
        """Runs the model; returns {output name: float32 array}. C-contiguous float32 inputs are read in
        place; others are converted once with a ConversionWarning. The GIL is released while it runs.
        Inputs not in `inputs` come from set_input(). Raises InvalidArgumentError naming the input
        (unknown or missing name, wrong shape, non-numeric dtype)."""
    def set_input(self, name: str, array: npt.ArrayLike) -> None:
        """Binds an array for the following run() calls (read in place when C-contiguous float32)."""

class SegmentResult:
    mask: np.ndarray
    prob: np.ndarray
    prob_input: np.ndarray
    heatmap: Optional[np.ndarray]
    overlay: np.ndarray
    path: np.ndarray
    command: Dict[str, Any]
    latency: Dict[str, Any]
    geometry: str

class Pipeline:
    """Frames (camera image + LiDAR scan or depth) -> mask, probability, overlay, path, drive command."""
    def __init__(self, plan: PathLike, *, backend: str = "auto", threads: int = 0, geometry: str = "auto",
                 threshold: float = 0.5, heatmap: bool = True, adi_threads: int = 2) -> None: ...
    def segment(self, rgb: Union[PathLike, np.ndarray], *, lidar: Union[PathLike, np.ndarray, None] = None,
                calib: Optional[PathLike] = None, depth: Union[PathLike, np.ndarray, None] = None,
                depth_format: str = "kitti") -> SegmentResult:
        """rgb: image path or H x W x 3 uint8 BGR array; lidar: KITTI .bin path or N x 4 float32 array
        (needs a KITTI calib); depth: 16-bit PNG path (depth_format "kitti" mm / "orfd" m x 256) or
        H x W uint16 / float32 array in mm. The GIL is released while it runs."""
    def last_input(self, name: str) -> np.ndarray:
        """The network input of the last segment() exactly as the model saw it (1 x 3 x h x w copy)."""
    def describe(self) -> str: ...
    @property
    def input_size(self) -> Tuple[int, int]:
        """(height, width) of the plan's rgb input."""

def read_kitti_velodyne(path: PathLike) -> np.ndarray:
    """A KITTI velodyne .bin as an N x 4 float32 array (x, y, z, reflectance)."""
def read_velo_to_image(calib_path: PathLike) -> np.ndarray:
    """P2 * R0_rect * Tr_velo_to_cam of a KITTI calib file (3 x 4 float64)."""
def read_image(path: PathLike) -> np.ndarray:
    """An 8-bit colour image file as an H x W x 3 uint8 BGR array (as cv2.imread)."""
def write_png(path: PathLike, image: np.ndarray) -> None:
    """Writes an H x W (grey) or H x W x 3 (BGR) uint8 / uint16 array as a PNG file."""
def read_depth(path: PathLike, format: str = "kitti") -> np.ndarray:
    """A 16-bit depth PNG as H x W float32 millimetres."""
def compute_adi(points: np.ndarray, velo_to_image: np.ndarray, image_size: Tuple[int, int], *,
                min_forward_m: float = 5.0, interp_radius: int = 10, grad_radius: int = 3, gain: float = 20.0,
                gaussian_sigma: float = 2.0, threads: int = 2) -> np.ndarray:
    """ADI (H x W float32 in [0, 1]) at camera resolution image_size = (height, width)."""
def adi_to_tensor(adi: np.ndarray, input_size: Tuple[int, int], *, mean: Sequence[float] = ...,
                  std: Sequence[float] = ...) -> np.ndarray:
    """The geo network input (3 x h x w float32) of an ADI."""
def encode_depth3(depth_mm: np.ndarray, *, max_depth_mm: float = 12000.0) -> np.ndarray:
    """depth3 (H x W x 3 float32 in [-1, 1]) of a depth image in millimetres."""
def depth3_to_tensor(depth_mm: np.ndarray, input_size: Tuple[int, int], *, max_depth_mm: float = 12000.0) -> np.ndarray:
    """The geo network input (3 x h x w float32) of a depth image."""
