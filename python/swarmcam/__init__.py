"""swarmcam: the NASA Swarmathon Swarmie rover's camera, rendered, as numpy arrays.

    import swarmcam
    r = swarmcam.Renderer()                        # the default arena, the real camera
    f = r.render(pose=(0.8, -3.05, 90.0), turn_degps=30.0)
    f.image.shape, f.range.shape, len(f.labels["tags"])
    swarmcam.detect(f.image)

Everything here is the same code as the `swarmcam` command line: the same arguments give the
same bytes. Rendering and detection release the GIL.
"""

import os as _os

# The wheel carries the glTF models (swarmcam/assets, a link to the repository's assets/ in the
# sources): use them unless SWARMCAM_ASSETS names others. Worker processes inherit the choice.
_assets = _os.path.join(_os.path.dirname(__file__), "assets")
if _os.path.isfile(_os.path.join(_assets, "cube.gltf")):
    _os.environ.setdefault("SWARMCAM_ASSETS", _assets)

from ._native import (  # noqa: E402
    Dataset,
    Frame,
    Renderer,
    __version__,
    camera_info,
    deblur,
    detect,
    map_pixel,
    score,
    sweep,
)

__all__ = [
    "Dataset",
    "Frame",
    "Renderer",
    "camera_info",
    "deblur",
    "detect",
    "map_pixel",
    "score",
    "sweep",
    "__version__",
]
