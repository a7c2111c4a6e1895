"""Tiny front-camera JPEGs rendered from a 2D ray cast (a schematic picture, not a photo).

Each image column casts one ray; the nearest wall, tree or person is drawn as a vertical band
whose top and bottom follow from its height and distance (pinhole model), coloured by
material and darkened with distance. People are a distinct red. Every frame carries the word
"SYNTHETIC" so nobody mistakes it for real footage.
"""

from __future__ import annotations

from io import BytesIO

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from server.sim.config import CameraSpec
from server.sim.geometry import Obstacles, cast_rays

# RGB per material (scene.MAT_*).
COLOUR_BY_MATERIAL = np.array(
    [
        [110, 110, 105],  # ground
        [185, 170, 150],  # concrete
        [225, 225, 215],  # drywall
        [125, 85, 50],  # bench
        [60, 120, 50],  # tree
        [215, 40, 40],  # person
        [150, 110, 70],  # table
        [90, 100, 125],  # gate
    ],
    dtype=float,
)
SKY = np.array([170.0, 200.0, 235.0])
FLOOR = np.array([120.0, 125.0, 115.0])


class Camera:
    def __init__(self, spec: CameraSpec) -> None:
        self.spec = spec
        half = np.deg2rad(spec.hfov_deg) / 2
        # Column 0 is the left edge of the picture: the most positive (leftward) angle.
        self.col_rad = np.linspace(half, -half, spec.width_px)
        self.focal_px = (spec.width_px / 2) / np.tan(half)
        self.rows = np.arange(spec.height_px)[:, None]
        self.font = ImageFont.load_default()

    def render_jpeg(
        self,
        cam_xy: np.ndarray,
        cam_yaw_rad: float,
        obstacles: Obstacles,
    ) -> bytes:
        spec = self.spec
        ang = self.col_rad + cam_yaw_rad
        dirs = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        t, height, material = cast_rays(cam_xy, dirs, obstacles)
        h, w = spec.height_px, spec.width_px
        horizon = h / 2
        img = np.empty((h, w, 3))
        img[:] = np.where(self.rows < horizon, 1.0, 0.0)[..., None] * SKY
        img += np.where(self.rows >= horizon, 1.0, 0.0)[..., None] * FLOOR
        if t.shape[1]:
            k = np.argmin(t, axis=1)
            d = t[np.arange(w), k]
            hit = np.isfinite(d) & (d < 60.0)
            d_perp = np.maximum(d * np.cos(self.col_rad), 0.2)
            top = horizon - self.focal_px * (height[k] - spec.height_m) / d_perp
            bottom = horizon + self.focal_px * spec.height_m / d_perp
            band = hit[None, :] & (self.rows >= top[None, :]) & (self.rows <= bottom[None, :])
            shade = (1.0 / (1.0 + d / 20.0))[None, :, None]
            colour = COLOUR_BY_MATERIAL[material[k]][None, :, :] * (0.35 + 0.65 * shade)
            img = np.where(band[..., None], colour, img)
        pil = Image.fromarray(np.clip(img, 0, 255).astype(np.uint8), "RGB")
        ImageDraw.Draw(pil).text((2, 1), "SYNTHETIC", fill=(255, 230, 0), font=self.font)
        buf = BytesIO()
        pil.save(buf, format="JPEG", quality=spec.jpeg_quality)
        return buf.getvalue()
