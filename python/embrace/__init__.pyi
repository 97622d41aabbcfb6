"""Type stubs of embrace (see the module's docstrings)."""

import os
from typing import Any, Dict, Iterable, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import sampling as sampling

PathLike = Union[str, os.PathLike[str]]
__version__: str

class InputError(Exception):
    """Bad input: what the command line exits 2 on, with its message."""

class Partial:
    """The exact sums of a range of a render's samples, as a partial file holds them."""

    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def samples(self) -> List[Tuple[int, int]]: ...
    def save(self, path: PathLike) -> None: ...

class Scene:
    path: str
    def __init__(self, path: PathLike, info: Dict[str, Any]) -> None: ...
    def info(self) -> Dict[str, Any]: ...
    @property
    def cameras(self) -> int: ...
    @property
    def camera(self) -> Optional[Dict[str, Any]]: ...
    @property
    def materials(self) -> List[Dict[str, Any]]: ...
    @property
    def bounds(self) -> Tuple[Tuple[float, float, float], Tuple[float, float, float]]: ...
    @property
    def triangles(self) -> int: ...

class Render:
    image: npt.NDArray[np.float32]
    alpha: npt.NDArray[np.float32]
    variance: npt.NDArray[np.float32]
    spp_map: npt.NDArray[np.uint32]
    aov: Dict[str, npt.NDArray[np.float32]]
    stats: Dict[str, Any]
    partial: Optional[Partial]

def load(path: PathLike) -> Scene: ...
def render(
    scene: Union[Scene, PathLike],
    *,
    env: Optional[PathLike] = None,
    width: int = 512,
    height: int = 512,
    spp: Optional[int] = None,
    time: Optional[float] = None,
    strategy: str = "mis",
    sampler: str = "sobol",
    seed: int = 0,
    threads: Optional[int] = None,
    aov: Sequence[str] = (),
    noise_threshold: Optional[float] = None,
    camera: Optional[int] = None,
    samples: Optional[Tuple[int, int]] = None,
    quiet: bool = True,
    **options: Any,
) -> Any:
    """A :class:`Render`, or with ``samples=(a, b)`` a :class:`Partial`."""

def load_partial(path: PathLike) -> Partial: ...
def merge(parts: Iterable[Union[Partial, PathLike]], *, denoise: bool = False, quiet: bool = True) -> Render: ...
def compare(
    scene: Union[Scene, PathLike],
    *,
    methods: Sequence[str],
    spp: Optional[Sequence[int]] = None,
    times: Optional[Sequence[float]] = None,
    reference: Optional[PathLike] = None,
    seeds: int = 4,
    out: Optional[PathLike] = None,
    quiet: bool = True,
    **options: Any,
) -> List[Dict[str, Any]]: ...
def read_exr(path: PathLike) -> Dict[str, Any]:
    """Every channel of an OpenEXR file by full name as float32 (H, W); text attributes under "attributes"."""
