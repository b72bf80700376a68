"""Type stubs of swarmcam's extension module (re-exported by the `swarmcam` package)."""

import os
from typing import Any, Callable, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

__version__: str

Pose = Tuple[float, float, float]
"""A rover pose: x_m, y_m (metres, arena frame), heading_deg (counter-clockwise from +x)."""

class Frame:
    """One rendered frame."""

    image: npt.NDArray[np.uint8]
    """(rows, cols, 3) 8-bit sRGB: the bytes `swarmcam render` writes."""
    range: npt.NDArray[np.float32]
    """(rows, cols) range from the lens, metres; inf where nothing was hit."""
    ids: npt.NDArray[np.uint32]
    """(rows, cols) instance ids: (model + 1) << 24 | object index; 0 for nothing."""
    radiance: Optional[npt.NDArray[np.float32]]
    """(rows, cols, 3) linear radiance before the sensor, cd/m^2; None unless exr=True."""
    labels: dict
    """Exactly the JSON of `swarmcam render --labels`; each tag's `read` says whether the
    detection core decodes it in this frame."""
    def overlay(self, scale: int = 2, legend: bool = True) -> npt.NDArray[np.uint8]:
        """The frame with its labels drawn, as `swarmcam render --overlay` draws them."""

class Renderer:
    """Renders what the Swarmie's camera sees.

    scene: None (the default arena), a TOML scene file's path, or its text.
    camera: "swarmie", "gazebo", or a ROS camera_info YAML path.
    adapter: the Vulkan adapter whose name contains this.
    """

    adapter: str
    def __init__(
        self, scene: Optional[str] = None, camera: str = "swarmie", adapter: Optional[str] = None
    ) -> None: ...
    def render(
        self,
        pose: Pose,
        speed_mps: float = 0.0,
        turn_degps: float = 0.0,
        lighting: Optional[str] = None,
        exposure_ms: Optional[float] = None,
        min_exposure_ms: Optional[float] = None,
        polarizer: bool = False,
        seed: int = 0,
        exr: bool = False,
        jpeg_quality: Optional[int] = None,
        rolling_shutter_ms: float = 0.0,
    ) -> Frame:
        """One frame from `pose` (see `help(swarmcam.Renderer.render)` for every unit)."""
    def render_many(
        self,
        poses: Sequence[Pose],
        speed_mps: float = 0.0,
        turn_degps: float = 0.0,
        lighting: Optional[str] = None,
        exposure_ms: Optional[float] = None,
        min_exposure_ms: Optional[float] = None,
        polarizer: bool = False,
        seed: int = 0,
        exr: bool = False,
        jpeg_quality: Optional[int] = None,
        rolling_shutter_ms: float = 0.0,
    ) -> list[Frame]:
        """A frame from each pose in one call; frame k has seed + k."""

class Dataset:
    """Frame i of `swarmcam dataset --seed SEED --config CONFIG` as ds[i]; picklable."""

    def __init__(
        self,
        config: Optional[str] = None,
        seed: int = 0,
        count: int = 1000,
        adapter: Optional[str] = None,
    ) -> None: ...
    def __len__(self) -> int: ...
    def __getitem__(self, index: int) -> Tuple[npt.NDArray[np.uint8], dict]: ...
    def preview(self) -> npt.NDArray[np.uint8]:
        """The mosaic `swarmcam dataset` writes as preview.png: 16 frames with labels drawn."""

def detect(image: npt.NDArray[np.uint8]) -> list[dict[str, Any]]:
    """Every tag36h11 tag in a (rows, cols, 3) RGB or (rows, cols) grey image."""

def deblur(
    image: npt.NDArray[np.uint8],
    exposure_ms: float,
    speed_mps: float = 0.0,
    turn_degps: float = 0.0,
    camera: str = "swarmie",
    nsr: float | None = None,
) -> npt.NDArray[np.uint8]:
    """The image deblurred from the rover's known motion during the exposure (grey)."""

def camera_info(camera: str = "swarmie") -> dict[str, Any]:
    """The camera's ROS sensor_msgs/CameraInfo fields."""

def map_pixel(
    row: float,
    col: float,
    model: str = "camera",
    pose: Pose = (0.0, 0.0, 0.0),
    camera: str = "swarmie",
    height_m: float = 0.0,
) -> dict[str, Any]:
    """A pixel to the ground, as `swarmcam map --json`."""

def sweep(
    param: str,
    values: list[float],
    *,
    frames: int = 20,
    seed: int = 0,
    speed_mps: float = 0.0,
    turn_degps: float = 0.0,
    exposure_ms: float | None = None,
    lighting: str = "indoor",
    camera: str = "swarmie",
    detector: Callable[[npt.NDArray[np.uint8]], list[dict[str, Any]]] | None = None,
    detector_name: str = "callable",
    pixel_centre: float = 0.5,
    frames_out: str | os.PathLike[str] | None = None,
) -> dict[str, Any]:
    """A sweep as `swarmcam sweep --json`, with `detector` read beside the detection core."""

def score(
    labels: str | os.PathLike[str],
    detections: str | os.PathLike[str] | list[dict[str, Any]] | dict[str, Any],
    *,
    pixel_centre: float = 0.5,
    require: list[str] = ...,
    min_side_px: float = 10.0,
    min_visible_fraction: float = 1.0,
) -> dict[str, Any]:
    """Any detector's output against the labels, as `swarmcam score --json`."""
