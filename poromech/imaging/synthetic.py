"""Synthetic speckle photographs of discs whose motion and strain are known: the forward model
that the image pipeline inverts, for its closed-loop verification.

Each disc carries its own speckle pattern, fixed to its material: a band-limited random field
(white noise smoothed to the speckle size) on a raster four times finer than the pixels, sampled
by cubic splines. A disc with reference centre X, radius R, and affine map x = X + u + F (X' - X)
covers the pixels whose pull-back F^-1 (x - X - u) lies within R; its grey level there is that
of its pattern at the pulled-back point; where two discs overlap (a DEM contact), each sub-pixel
goes to the disc it lies deeper in, relative to the radius, so the contact shows as flattened. Pixels are integrated over a sub-pixel lattice, then the
optics blur (Gaussian, ``blur_px``) and the sensor adds Gaussian noise (``noise``, a fraction of
the grey range) before quantisation. Pore space is dark, grains are painted brighter, as in
seed 002's photographs (white paint speckles on black rubber).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .images import world_to_pixel, world_to_pixel_tensor

TEXTURE_OVERSAMPLING = 4
BACKGROUND, GRAIN_DARK, GRAIN_BRIGHT = 0.05, 0.2, 0.95


@dataclass(frozen=True)
class Camera:
    """What the photographs look like: image size and scale, speckle, optics and sensor."""

    rows: int
    columns: int
    pixel: float  # [m]
    speckle_px: float = 4.0  # speckle size (the pattern's correlation length x 2) [pixels]
    blur_px: float = 0.6  # optics: Gaussian standard deviation [pixels]
    noise: float = 0.01  # sensor: Gaussian standard deviation, a fraction of the grey range [-]
    subpixels: int = 3  # sub-pixel lattice per pixel side for the pixel integration


class SpeckledDiscs:
    """Discs (reference centres [m] and radii [m]) each with its own fixed speckle pattern."""

    def __init__(self, centres: np.ndarray, radii: np.ndarray, camera: Camera, seed: int = 0):
        self.centres = np.asarray(centres, dtype=float)
        self.radii = np.asarray(radii, dtype=float)
        self.camera = camera
        rng = np.random.default_rng(seed)
        self.patterns = []
        for r in self.radii:
            side = int(np.ceil(2 * (r / camera.pixel + 3) * TEXTURE_OVERSAMPLING))
            field = ndimage.gaussian_filter(rng.standard_normal((side, side)), 0.5 * camera.speckle_px * TEXTURE_OVERSAMPLING / 2)
            field /= max(field.std(), 1e-300)
            grey = GRAIN_DARK + (GRAIN_BRIGHT - GRAIN_DARK) * 0.5 * (1.0 + np.tanh(1.5 * field))
            self.patterns.append(ndimage.spline_filter(grey, order=3))
        self.noise_rng = np.random.default_rng(seed + 1)

    def render(self, displacements: np.ndarray | None = None, deformation_gradients: np.ndarray | None = None) -> np.ndarray:
        """One photograph with each disc moved by u (N, 2) [m] and deformed by F (N, 2, 2) (world
        frame, about its centre); grey levels in [0, 1] before quantisation."""
        cam = self.camera
        n = len(self.radii)
        u = np.zeros((n, 2)) if displacements is None else np.asarray(displacements, dtype=float)
        f = np.tile(np.eye(2), (n, 1, 1)) if deformation_gradients is None else np.asarray(deformation_gradients, dtype=float)
        s = cam.subpixels
        fine = np.full((cam.rows * s, cam.columns * s), BACKGROUND)
        depth = np.full(fine.shape, np.inf)  # |pulled-back point| / R of the disc that owns a sub-pixel
        moved_px = world_to_pixel(self.centres + u, cam.rows, cam.pixel)
        for g in range(n):
            f_inv = np.linalg.inv(world_to_pixel_tensor(f[g]))
            radius_px = self.radii[g] / cam.pixel
            reach = radius_px * np.linalg.norm(f[g], 2) + 1
            lo = np.floor((moved_px[g] - reach) * s).astype(int).clip(0)
            hi = np.minimum(np.ceil((moved_px[g] + reach) * s).astype(int), fine.shape)
            if np.any(hi <= lo):
                continue
            rr, cc = np.mgrid[lo[0]:hi[0], lo[1]:hi[1]]
            points = np.stack([(rr + 0.5) / s - 0.5, (cc + 0.5) / s - 0.5]) - moved_px[g][:, None, None]
            local = np.einsum("ij,jab->iab", f_inv, points)  # pulled back, relative to the centre [px]
            relative = np.sqrt(local[0] ** 2 + local[1] ** 2) / radius_px
            window_depth = depth[lo[0]:hi[0], lo[1]:hi[1]]
            inside = (relative <= 1.0) & (relative < window_depth)  # overlaps split as a flattened contact
            if not inside.any():
                continue
            half = (self.patterns[g].shape[0] - 1) / 2.0
            coords = local[:, inside] * TEXTURE_OVERSAMPLING + half
            values = ndimage.map_coordinates(self.patterns[g], coords, order=3, prefilter=False, mode="nearest")
            fine[lo[0]:hi[0], lo[1]:hi[1]][inside] = values
            window_depth[inside] = relative[inside]
        image = fine.reshape(cam.rows, s, cam.columns, s).mean(axis=(1, 3))
        if cam.blur_px > 0:
            image = ndimage.gaussian_filter(image, cam.blur_px)
        if cam.noise > 0:
            image = image + self.noise_rng.normal(0.0, cam.noise, image.shape)
        return np.clip(image, 0.0, 1.0)

    def labels(self) -> np.ndarray:
        """The true label image of the reference state (disc g -> label g + 1, pixel centres)."""
        cam = self.camera
        rr, cc = np.mgrid[0:cam.rows, 0:cam.columns].astype(float)
        labels = np.zeros((cam.rows, cam.columns), dtype=np.int32)
        depth = np.full(labels.shape, np.inf)
        centre_px = world_to_pixel(self.centres, cam.rows, cam.pixel)
        for g, r in enumerate(self.radii):
            relative = np.sqrt((rr - centre_px[g, 0]) ** 2 + (cc - centre_px[g, 1]) ** 2) / (r / cam.pixel)
            owned = (relative <= 1.0) & (relative < depth)
            labels[owned], depth[owned] = g + 1, relative[owned]
        return labels


def rotation(angle: np.ndarray) -> np.ndarray:
    """(N, 2, 2) anticlockwise rotations by ``angle`` [rad]."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def deformation_gradients(strain: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """F = (I + eps) R(angle): the stretch in the world frame after the rotation, so that the
    polar decomposition F = V R gives back eps = V - I exactly. ``strain`` (N, 3): exx, eyy, exy."""
    v = np.stack([np.stack([1 + strain[:, 0], strain[:, 2]], -1), np.stack([strain[:, 2], 1 + strain[:, 1]], -1)], -2)
    return v @ rotation(angle)
