"""embrace's own samplers, for plotting the distributions a lecture draws.

``phong`` draws from the Phong BRDF's sampler (the mixture of a cosine lobe with probability pd and
a cos^n lobe about the mirror direction) in its local frame, normal +z; ``env`` draws from an
environment map's luminance importance sampling in world space. Both return ``(directions, pdf)``:
float32 arrays of shape (k, 3) and (k,), the pdf per steradian; a zero-weight draw (a lobe
direction below the surface) is direction (0, 0, 0) with pdf 0.
"""

from __future__ import annotations

import os
from typing import Optional, Sequence, Tuple, Union

import numpy as np

from . import _embrace

Rgb = Union[float, Sequence[float]]


def _rgb(c: Rgb) -> list:
    a = np.broadcast_to(np.asarray(c, dtype=np.float32), (3,))
    return [float(x) for x in a]


def _uniforms(u, k: int) -> np.ndarray:
    u = np.ascontiguousarray(u, dtype=np.float32)
    if u.ndim != 2 or u.shape[1] != k:
        raise ValueError(f"u: need shape (n, {k}), not {u.shape}")
    return u


def phong(wo: Sequence[float], n: float, rho_d: Rgb, rho_s: Rgb, u) -> Tuple[np.ndarray, np.ndarray]:
    """Directions drawn by the Phong sampler for outgoing direction ``wo`` (local frame, unit,
    wo.z > 0), exponent ``n``, reflectances ``rho_d`` and ``rho_s`` (a float or RGB), from
    uniforms ``u`` (k, 3): u[:, 0] picks the lobe (diffuse when below pd = max ρd / (max ρd +
    max ρs)), u[:, 1:] place the direction. Returns (directions (k, 3), pdf (k,))."""
    wo = [float(x) for x in np.asarray(wo, dtype=np.float32).reshape(3)]
    return _embrace.phong(wo, float(n), _rgb(rho_d), _rgb(rho_s), _uniforms(u, 3))


def env(
    map_path: Union[str, "os.PathLike[str]"],
    u,
    *,
    mapping: Optional[str] = None,
    filter: Optional[str] = None,
) -> Tuple[np.ndarray, np.ndarray]:
    """Directions drawn by the importance sampling of the map ``map_path`` (.hdr or .exr, read as
    ``--env FILE --env-mapping MAPPING --env-filter FILTER``; their defaults latlong, bilinear)
    from uniforms ``u`` (k, 2). Returns (directions (k, 3), pdf (k,)); a bad map raises
    InputError."""
    return _embrace.env(os.fspath(map_path), _uniforms(u, 2), mapping, filter)
