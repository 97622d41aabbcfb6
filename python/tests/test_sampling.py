"""embrace.sampling's draws against their densities: chi-square of histograms with fixed seeds.

Each statistic with d degrees of freedom has mean d and standard deviation sqrt(2d) under the
density; the tests fail past d + 6 sqrt(2d) (a false alarm well under 1e-6 for these d)."""

import math
import struct

import numpy as np

import embrace


def chi2_ok(observed, expected):
    keep = expected > 0
    assert observed[~keep].sum() == 0, "draws where the density is zero"
    stat = float(((observed[keep] - expected[keep]) ** 2 / expected[keep]).sum())
    d = int(keep.sum()) - 1
    assert stat < d + 6 * math.sqrt(2 * d), (stat, d)


def phong_pdf(wi, wo, n, pd, ps):
    """pd·cos θ/π + ps·(n+1)/(2π)·cos^n α, α from the mirror direction of wo about +z."""
    r = np.array([-wo[0], -wo[1], wo[2]])
    cos_a = np.clip(wi @ r, 0, None)
    return pd * np.clip(wi[..., 2], 0, None) / math.pi + ps * (n + 1) / (2 * math.pi) * cos_a**n


def test_phong_histogram_matches_its_pdf():
    rng = np.random.default_rng(7)
    wo = np.array([math.sin(0.6), 0.0, math.cos(0.6)])
    n, rho_d, rho_s = 12.0, 0.3, 0.6
    pd, ps = rho_d / (rho_d + rho_s), rho_s / (rho_d + rho_s)
    k = 200_000
    dirs, pdf = embrace.sampling.phong(wo, n, rho_d, rho_s, rng.random((k, 3), dtype=np.float32))
    assert dirs.shape == (k, 3) and pdf.shape == (k,)
    hit = pdf > 0
    np.testing.assert_allclose(np.linalg.norm(dirs[hit], axis=1), 1, atol=1e-5)
    np.testing.assert_allclose(pdf[hit], phong_pdf(dirs[hit].astype(np.float64), wo, n, pd, ps), rtol=2e-3)
    # Bins of equal solid angle: cos θ × φ, 16 × 24, and one for the draws below the surface.
    nc, nphi, sub = 16, 24, 8
    ct = np.clip(dirs[hit, 2], 0, 1 - 1e-9)
    phi = np.mod(np.arctan2(dirs[hit, 1], dirs[hit, 0]), 2 * math.pi)
    obs = np.histogram2d(ct, phi, bins=[nc, nphi], range=[[0, 1], [0, 2 * math.pi]])[0].ravel()
    # Each bin's probability by the midpoint rule on a sub×sub grid inside it.
    c = (np.arange(nc * sub) + 0.5) / (nc * sub)
    p = (np.arange(nphi * sub) + 0.5) / (nphi * sub) * 2 * math.pi
    C, P = np.meshgrid(c, p, indexing="ij")
    S = np.sqrt(1 - C**2)
    w = np.stack([S * np.cos(P), S * np.sin(P), C], axis=-1)
    dens = phong_pdf(w, wo, n, pd, ps) * (1 / (nc * sub)) * (2 * math.pi / (nphi * sub))
    prob = dens.reshape(nc, sub, nphi, sub).sum(axis=(1, 3)).ravel()
    observed = np.append(obs, (~hit).sum())
    expected = np.append(prob, max(1 - prob.sum(), 0)) * k
    chi2_ok(observed, expected)


def write_hdr(path, texels):
    """A Radiance RGBE file of float texels (H, W, 3), uncompressed scanlines."""
    h, w, _ = texels.shape
    out = bytearray(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n" + f"-Y {h} +X {w}\n".encode())
    for rgb in texels.reshape(-1, 3):
        m = float(max(rgb))
        e = math.frexp(m)[1]
        out += struct.pack("4B", *(int(c / 2.0**e * 256) for c in rgb), e + 128)
    path.write_bytes(bytes(out))


def test_env_histogram_matches_texel_luminance(tmp_path):
    # An 8×4 lat-long map, each texel a distinct grey: under `nearest` the draws fall in texel i
    # with probability L_i Ω_i / Σ L Ω, at pdf L_i / Σ L Ω, so the pdf names the texel.
    w, h = 8, 4
    grey = np.arange(1, w * h + 1, dtype=np.float64).reshape(h, w)
    path = tmp_path / "grey.hdr"
    write_hdr(path, np.repeat(grey[..., None], 3, axis=-1))
    k = 100_000
    u = np.random.default_rng(11).random((k, 2), dtype=np.float32)
    dirs, pdf = embrace.sampling.env(path, u, filter="nearest")
    assert (pdf > 0).all()
    np.testing.assert_allclose(np.linalg.norm(dirs, axis=1), 1, atol=1e-5)
    rows = np.arange(h)
    omega = 2 * math.pi / w * (np.cos(math.pi * rows / h) - np.cos(math.pi * (rows + 1) / h))
    integral = (grey * omega[:, None]).sum()
    texel = np.rint(pdf.astype(np.float64) * integral).astype(int) - 1
    np.testing.assert_allclose(pdf, (texel + 1) / integral, rtol=1e-4)
    # Each draw's cos θ (its y) lies in the band of its texel's row.
    row = texel // w
    y = dirs[:, 1]
    assert (y <= np.cos(math.pi * row / h) + 1e-5).all() and (y >= np.cos(math.pi * (row + 1) / h) - 1e-5).all()
    observed = np.bincount(texel, minlength=w * h)
    expected = (grey * omega[:, None]).ravel() / integral * k
    chi2_ok(observed, expected)
