"""embrace from Python: render, merge and compare into NumPy arrays.

Every function runs the command line's own code: ``render(scene, **options)`` turns its keyword
arguments into ``embrace render`` flags (``noise_threshold=0.02`` is ``--noise-threshold 0.02``,
``True`` a bare flag, a tuple a comma list, ``samples=(a, b)`` is ``--samples a..b``) and parses
them with the command line's parser, so every render option works by its flag name and the same
arguments give the same bits as the command line. Errors the command line exits 2 on raise
:class:`InputError` with its message; Ctrl-C stops a render at the next block and raises
``KeyboardInterrupt``. The GIL is released while the library works.
"""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from typing import Any, Dict, Iterable, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _embrace
from . import sampling
from ._embrace import InputError, Partial, read_exr

__all__ = [
    "InputError",
    "Partial",
    "Render",
    "Scene",
    "compare",
    "load",
    "load_partial",
    "merge",
    "read_exr",
    "render",
    "sampling",
]
__version__ = _embrace.__version__

PathLike = Union[str, "os.PathLike[str]"]


class Scene:
    """A glTF scene (``.gltf`` or ``.glb``) as ``embrace info --json`` describes it."""

    def __init__(self, path: PathLike, info: Dict[str, Any]):
        self.path = os.fspath(path)
        self._info = info

    def info(self) -> Dict[str, Any]:
        """``embrace info --json`` of the scene, as a dict."""
        return json.loads(json.dumps(self._info))

    @property
    def cameras(self) -> int:
        """The number of cameras in the file (``render(camera=i)`` picks one)."""
        return int(self._info["cameras"])

    @property
    def camera(self) -> Optional[Dict[str, Any]]:
        """The first camera (name, position, forward, yfov_deg, orthographic_ymag), or None."""
        return self._info["camera"]

    @property
    def materials(self) -> List[Dict[str, Any]]:
        """The materials: name, diffuse, specular, exponent, textured, emission, textures."""
        return self._info["materials"]

    @property
    def bounds(self) -> Tuple[Tuple[float, float, float], Tuple[float, float, float]]:
        """The world-space bounding box, (min, max)."""
        b = self._info["bounds"]
        return tuple(b["min"]), tuple(b["max"])

    @property
    def triangles(self) -> int:
        """The number of triangles."""
        return int(self._info["triangles"])

    def __repr__(self) -> str:
        return f"<embrace.Scene {self.path!r}: {self.triangles} triangles, {len(self.materials)} materials>"


def load(path: PathLike) -> Scene:
    """Loads a scene as ``embrace info --json`` does; an unreadable one raises InputError."""
    return Scene(path, json.loads(_embrace.scene_info(os.fspath(path))))


class Render:
    """A finished render (or merge) in memory.

    ``image``: float32 (H, W, 3), C-contiguous, linear Rec.709 (the EXR's R, G, B; denoised under
    ``denoise=True``); ``alpha``: (H, W), the fraction of camera rays that hit; ``variance``:
    (H, W, 3), the variance of each pixel's mean; ``spp_map``: uint32 (H, W), samples per pixel;
    ``aov``: the ``aov=`` layers by name ((H, W, 3), or (H, W) for depth and spp); ``stats``: the
    ``--stats`` JSON as a dict; ``partial``: the exact sums (a :class:`Partial`) of a
    ``samples=(a, b)`` render or a merge, else None.
    """

    def __init__(self, r: Dict[str, Any]):
        self.image: np.ndarray = r["image"]
        self.alpha: np.ndarray = r["alpha"]
        self.variance: np.ndarray = r["variance"]
        self.spp_map: np.ndarray = r["spp_map"]
        self.aov: Dict[str, np.ndarray] = dict(r["aov"])
        self.stats: Dict[str, Any] = json.loads(r["stats"])
        self.partial: Optional[Partial] = r["partial"]

    def __repr__(self) -> str:
        h, w, _ = self.image.shape
        return f"<embrace.Render {w}×{h} at {self.stats.get('spp')} spp>"


def _flags(options: Dict[str, Any]) -> List[str]:
    """Keyword arguments as command-line flags: ``a_b=v`` is ``--a-b v``; True a bare flag;
    None and False nothing; a tuple or list a comma list (empty: nothing); ``samples=(a, b)``
    ``--samples a..b``."""
    argv: List[str] = []
    for key, value in options.items():
        if value is None or value is False:
            continue
        flag = "--" + key.replace("_", "-")
        if value is True:
            argv.append(flag)
        elif key == "samples" and isinstance(value, (tuple, list)):
            if len(value) != 2:
                raise InputError(f"samples={value!r}: need (A, B), two sample indices with A < B")
            argv += [flag, f"{int(value[0])}..{int(value[1])}"]
        elif isinstance(value, (tuple, list, np.ndarray)):
            if len(value) == 0:
                continue
            argv += [flag, ",".join(os.fspath(v) if isinstance(v, os.PathLike) else str(v) for v in value)]
        else:
            argv += [flag, os.fspath(value) if isinstance(value, os.PathLike) else str(value)]
    return argv


def _scene_path(scene: Union[Scene, PathLike]) -> str:
    return scene.path if isinstance(scene, Scene) else os.fspath(scene)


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
) -> Union[Render, Partial]:
    """Renders ``scene`` as ``embrace render SCENE --flags…`` does, into memory.

    ``spp`` defaults to 64 (the command line's); ``time`` renders for that many seconds instead.
    Any other ``embrace render`` flag is a keyword by its name with underscores
    (``env_scale=2``, ``max_depth=4``, ``eye=(0, 1, 3), target=(0, 0, 0)``, ``denoise=True``);
    flags that name files (``output``, ``png``, ``stats``, ``partial``…) also write them.
    ``samples=(a, b)`` renders sample indices a ≤ i < b and returns their :class:`Partial`
    (``.save(path)`` writes the command line's partial file; :func:`merge` adds parts up).
    ``quiet=False`` prints the command line's summary line on stderr.
    """
    options = dict(
        env=env,
        width=width,
        height=height,
        spp=spp,
        time=time,
        strategy=strategy,
        sampler=sampler,
        seed=seed,
        threads=threads,
        aov=tuple(aov),
        noise_threshold=noise_threshold,
        camera=camera,
        samples=samples,
        quiet=quiet,
        **options,
    )
    result = Render(_embrace.render([_scene_path(scene)] + _flags(options)))
    if samples is not None:
        assert result.partial is not None
        return result.partial
    return result


def load_partial(path: PathLike) -> Partial:
    """Reads a partial file (the command line's ``--partial`` or ``merge --partial`` output)."""
    return _embrace.load_partial(os.fspath(path))


def merge(parts: Iterable[Union[Partial, PathLike]], *, denoise: bool = False, quiet: bool = True) -> Render:
    """Adds up partial renders of one scene and settings as ``embrace merge`` does (the same
    checks, the same sums): :class:`Partial` objects or partial files, in any mix.
    The result's ``.partial`` is the merged sums (``.save`` writes ``merge --partial``'s file)."""
    parts = list(parts)
    with tempfile.TemporaryDirectory(prefix="embrace-merge-") as tmp:
        paths = []
        for i, p in enumerate(parts):
            if isinstance(p, Partial):
                path = os.path.join(tmp, f"part-{i}.partial")
                p.save(path)
                paths.append(path)
            else:
                paths.append(os.fspath(p))
        return Render(_embrace.merge(paths, denoise, quiet))


def _number(text: str) -> Any:
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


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
) -> List[Dict[str, Any]]:
    """Speed against accuracy, as ``embrace compare`` measures it: one dict per method × budget
    × seed with the columns of its ``results.csv`` (method, strategy, sampler, backend,
    budget_kind, budget, seed, spp, seconds, rays, rmse, rel_mse, bias, rel_bias), ready for
    ``pandas.DataFrame``. Other flags by name (``width=160``, ``reference_spp=1024``,
    ``env=...``). ``out`` also writes the command line's CSVs, charts and grid there (and caches
    the rendered reference); without it the reference is rendered into a scratch folder."""
    options = dict(
        methods=tuple(methods),
        spp=tuple(spp or ()),
        times=tuple(times or ()),
        reference=reference,
        seeds=seeds,
        quiet=quiet,
        **options,
    )
    with tempfile.TemporaryDirectory(prefix="embrace-compare-") as tmp:
        folder = os.fspath(out) if out is not None else tmp
        text = _embrace.compare([_scene_path(scene)] + _flags(dict(options, out=folder)), out is not None)
    return [{k: _number(v) for k, v in row.items()} for row in csv.DictReader(io.StringIO(text))]
