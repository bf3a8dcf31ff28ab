"""Ray-cast spheres and capsules into a z-buffered, shaded image (numpy, one bounding box per primitive).

Every pixel's ray leaves the camera centre through the pixel centre; for each primitive the rays of its
projected bounding box are intersected with it analytically, and a pixel takes the nearest hit (depth is the
distance along the ray, comparable between primitives). Shading is Lambert plus Blinn-Phong specular under one
directional light and an ambient term. Pinhole cameras only (distortion is ignored).

Shadows are optional and cast afterwards (:meth:`Raster.cast_shadows`): every pixel of the figure sends a ray
towards the light, and a pixel whose ray meets any primitive drawn this frame keeps only the ambient term.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BACKGROUND_ID = -1


@dataclass(frozen=True)
class Material:
    """albedo_rgb : (3,) 0..1; specular: highlight strength 0..1; shininess: Phong exponent."""

    albedo_rgb: tuple
    specular: float = 0.3
    shininess: float = 30.0


@dataclass(frozen=True)
class Light:
    """direction_cam : (3,) unit vector towards the light in the camera frame; ambient and diffuse weights."""

    direction_cam: tuple = (-0.3, -0.6, -0.75)
    ambient: float = 0.35
    diffuse: float = 0.7


def hex_rgb(hex_colour):
    """'#rrggbb' -> (r, g, b) floats 0..1."""
    return tuple(int(hex_colour[i:i + 2], 16) / 255.0 for i in (1, 3, 5))


class Raster:
    """Frame buffers of one camera: colour (H, W, 3) float32 RGB 0..1, depth (H, W) and primitive id (H, W).

    K : ndarray, shape (3, 3), pinhole intrinsics; rays are computed once per Raster.
    """

    def __init__(self, K, width, height):
        self.K = np.asarray(K, dtype=float)
        self.width, self.height = int(width), int(height)
        u, v = np.meshgrid(np.arange(self.width, dtype=float), np.arange(self.height, dtype=float))
        d = np.stack([(u - self.K[0, 2]) / self.K[0, 0], (v - self.K[1, 2]) / self.K[1, 1], np.ones_like(u)], axis=2)
        self.rays = (d / np.linalg.norm(d, axis=2, keepdims=True)).astype(np.float64)
        self.clear(None)

    def clear(self, background_rgb):
        """Start a frame over ``background_rgb`` (H, W, 3) float 0..1, or black when None."""
        shape = (self.height, self.width)
        self.colour = np.zeros(shape + (3,), np.float32) if background_rgb is None else \
            np.array(background_rgb, dtype=np.float32, copy=True)
        self.depth = np.full(shape, np.inf)
        self.ids = np.full(shape, BACKGROUND_ID, dtype=np.int32)
        self.albedo = np.zeros(shape + (3,), np.float32)
        self.primitives = []  # what was drawn, in the camera frame: ("sphere", c, r) or ("capsule", a, b, r)

    def _box(self, corners_cam):
        """Pixel box (x0, y0, x1, y1) of points (P, 3) in front of the camera, clipped; None if empty."""
        z = corners_cam[:, 2]
        if np.any(z <= 1e-3):
            return 0, 0, self.width, self.height  # straddles the camera plane: take the whole image
        u = self.K[0, 0] * corners_cam[:, 0] / z + self.K[0, 2]
        v = self.K[1, 1] * corners_cam[:, 1] / z + self.K[1, 2]
        x0, x1 = max(int(np.floor(u.min())) - 1, 0), min(int(np.ceil(u.max())) + 2, self.width)
        y0, y1 = max(int(np.floor(v.min())) - 1, 0), min(int(np.ceil(v.max())) + 2, self.height)
        if x1 <= x0 or y1 <= y0:
            return None
        return x0, y0, x1, y1

    @staticmethod
    def _cube(centres, radius):
        offs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float) * radius
        return (np.asarray(centres, float).reshape(-1, 1, 3) + offs).reshape(-1, 3)

    def _write(self, box, t, hit, normal, material, light, pid):
        x0, y0, x1, y1 = box
        depth = self.depth[y0:y1, x0:x1]
        win = hit & (t < depth)
        if not win.any():
            return
        rays = self.rays[y0:y1, x0:x1][win]
        n = normal[win]
        L = np.asarray(light.direction_cam, float)
        L = L / np.linalg.norm(L)
        lam = np.clip(n @ L, 0.0, None)
        half = L - rays
        half /= np.linalg.norm(half, axis=1, keepdims=True)
        spec = material.specular * np.clip(np.sum(n * half, axis=1), 0.0, None) ** material.shininess
        rgb = np.asarray(material.albedo_rgb, float) * (light.ambient + light.diffuse * lam)[:, None] + spec[:, None]
        self.colour[y0:y1, x0:x1][win] = np.clip(rgb, 0.0, 1.0)
        self.albedo[y0:y1, x0:x1][win] = material.albedo_rgb
        depth[win] = t[win]
        self.ids[y0:y1, x0:x1][win] = pid

    def sphere(self, centre_cam, radius, material, light, pid):
        """Draw a sphere. centre_cam : (3,) metres in the camera frame. Returns the number of image pixels the
        sphere covers when nothing hides it (for visibility fractions)."""
        c = np.asarray(centre_cam, float)
        self.primitives.append(("sphere", c, float(radius)))
        box = self._box(self._cube(c, radius))
        if box is None:
            return 0
        x0, y0, x1, y1 = box
        D = self.rays[y0:y1, x0:x1]
        b = D @ c
        disc = b * b - (c @ c - radius * radius)
        hit = disc > 0.0
        t = b - np.sqrt(np.where(hit, disc, 0.0))
        hit &= t > 0.0
        normal = (t[..., None] * D - c) / radius
        self._write(box, t, hit, normal, material, light, pid)
        return int(hit.sum())

    def capsule(self, a_cam, b_cam, radius, material, light, pid):
        """Draw a capsule (a cylinder of ``radius`` between a and b, with hemispherical ends)."""
        a = np.asarray(a_cam, float)
        b = np.asarray(b_cam, float)
        self.primitives.append(("capsule", a, b, float(radius)))
        box = self._box(np.concatenate([self._cube(a, radius), self._cube(b, radius)]))
        if box is None:
            return
        x0, y0, x1, y1 = box
        D = self.rays[y0:y1, x0:x1]
        ba = b - a
        oa = -a
        baba = ba @ ba
        bard = D @ ba
        baoa = ba @ oa
        rdoa = D @ oa
        oaoa = oa @ oa
        qa = baba - bard * bard
        qb = baba * rdoa - baoa * bard
        qc = baba * oaoa - baoa * baoa - radius * radius * baba
        h = qb * qb - qa * qc
        body = (h >= 0.0) & (qa > 1e-12)
        t_body = np.where(body, (-qb - np.sqrt(np.where(body, h, 0.0))) / np.where(qa > 1e-12, qa, 1.0), np.inf)
        y = baoa + t_body * bard
        body &= (y > 0.0) & (y < baba) & (t_body > 0.0)
        t = np.where(body, t_body, np.inf)
        for end in (a, b):  # the two end spheres; the nearer hit of body and caps wins
            cb = D @ end
            disc = cb * cb - (end @ end - radius * radius)
            ok = disc > 0.0
            tc = cb - np.sqrt(np.where(ok, disc, 0.0))
            ok &= tc > 0.0
            t = np.where(ok & (tc < t), tc, t)
        hit = np.isfinite(t)
        p = np.where(hit[..., None], t[..., None], 0.0) * D
        s = np.clip(((p - a) @ ba) / baba, 0.0, 1.0)
        normal = (p - (a + s[..., None] * ba)) / radius
        self._write(box, t, hit, normal, material, light, pid)

    def cast_shadows(self, light: Light, *, ids=None):
        """Darken the pixels (of primitives with id in ``ids``, default every non-background pixel) from which
        the light is blocked by a primitive drawn this frame: they keep only the ambient term."""
        mask = self.ids != BACKGROUND_ID if ids is None else np.isin(self.ids, list(ids))
        ys, xs = np.nonzero(mask)
        if not len(ys):
            return 0
        L = np.asarray(light.direction_cam, float)
        L = L / np.linalg.norm(L)
        P = self.rays[ys, xs] * self.depth[ys, xs, None]
        O = P + 1e-5 * L  # just off the surface, so a primitive does not shadow the point it was drawn at
        blocked = np.zeros(len(ys), dtype=bool)
        for prim in self.primitives:
            todo = ~blocked
            if not todo.any():
                break
            if prim[0] == "sphere":
                hit = _ray_hits_sphere(O[todo], L, prim[1], prim[2])
            else:
                hit = _ray_hits_capsule(O[todo], L, prim[1], prim[2], prim[3])
            blocked[np.flatnonzero(todo)[hit]] = True
        yb, xb = ys[blocked], xs[blocked]
        self.colour[yb, xb] = self.albedo[yb, xb] * np.float32(light.ambient)
        return int(blocked.sum())


def _ray_hits_sphere(O, d, c, r):
    """Rays O (K, 3) + s d (s > 0, d unit) meeting the sphere: (K,) bool."""
    oc = O - c
    b = oc @ d
    disc = b * b - (np.einsum("ki,ki->k", oc, oc) - r * r)
    return (disc > 0.0) & (-b + np.sqrt(np.maximum(disc, 0.0)) > 1e-6)


def _ray_hits_capsule(O, d, a, b, r):
    """Rays O (K, 3) + s d (s > 0) meeting the capsule a-b of radius r: (K,) bool."""
    hit = _ray_hits_sphere(O, d, a, r) | _ray_hits_sphere(O, d, b, r)
    ba = b - a
    oa = O - a
    baba = ba @ ba
    bard = ba @ d
    baoa = oa @ ba
    rdoa = oa @ d
    oaoa = np.einsum("ki,ki->k", oa, oa)
    qa = baba - bard * bard
    qb = baba * rdoa - baoa * bard
    qc = baba * oaoa - baoa * baoa - r * r * baba
    h = qb * qb - qa * qc
    ok = (h >= 0.0) & (qa > 1e-12)
    root = np.sqrt(np.where(ok, h, 0.0))
    safe = np.where(qa > 1e-12, qa, 1.0)
    for t in ((-qb - root) / safe, (-qb + root) / safe):
        y = baoa + t * bard
        hit |= ok & (t > 1e-6) & (y > 0.0) & (y < baba)
    return hit
