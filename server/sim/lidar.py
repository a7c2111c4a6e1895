"""A simulated Velodyne VLP-16 producing the driver's PointCloud2 layout.

One revolution = all azimuths at once (motion during the 0.1 s sweep is ignored; the ``time``
field still carries each point's offset within the sweep, in seconds, as the driver does).

Ray casting is fully vectorised: every azimuth is cast in 2D against every nearby wall
segment and circle at once, the few nearest hits per azimuth are kept, and each of the 16
rings then takes the first hit whose vertical extent ``[0, height]`` contains the beam at that
range — or the ground plane, if a downward beam reaches it first. Beams hitting nothing
(sky, beyond range) are dropped, so the cloud is dense (no NaNs).

Points are in the ``velodyne`` frame (x forward, y left, z up, origin at the sensor).
"""

from __future__ import annotations

import numpy as np

from server.sim.config import LidarSpec
from server.sim.geometry import Obstacles, cast_rays

# Return intensity per material (scene.MAT_*): ground, concrete, drywall, bench, tree,
# person, table, gate (metal frame).
INTENSITY_BY_MATERIAL = np.array([12.0, 45.0, 60.0, 80.0, 30.0, 22.0, 70.0, 95.0])

POINT_DTYPE = np.dtype(
    {
        "names": ["x", "y", "z", "intensity", "ring", "time"],
        "formats": ["<f4", "<f4", "<f4", "<f4", "<u2", "<f4"],
        "offsets": [0, 4, 8, 12, 16, 18],
        "itemsize": 22,
    }
)

_K_NEAREST = 6  # candidate hits per azimuth; more never change a VLP-16 return here


class Vlp16:
    def __init__(self, spec: LidarSpec, sensor_height_m: float, rng: np.random.Generator):
        self.spec = spec
        self.h = sensor_height_m
        self.rng = rng
        n_az = int(round(360.0 / spec.h_res_deg))
        # The head spins clockwise seen from above; azimuth 0 = +x, firing order clockwise.
        self.az_rad = -np.deg2rad(np.arange(n_az) * spec.h_res_deg)
        self.time_s = (np.arange(n_az) / n_az / spec.rate_hz).astype(np.float32)
        e = np.deg2rad(np.asarray(spec.elevations_deg))
        self.tan_e = np.tan(e)
        self.cos_e = np.cos(e)
        with np.errstate(divide="ignore"):
            self.ground_xy_m = np.where(self.tan_e < 0, self.h / -self.tan_e, np.inf)  # (R,)

    def scan(
        self,
        sensor_xy: np.ndarray,
        sensor_yaw_rad: float,
        obstacles: Obstacles,
    ) -> np.ndarray:
        """One revolution as a structured array of ``POINT_DTYPE`` (sensor frame)."""
        spec = self.spec
        ang = self.az_rad + sensor_yaw_rad
        dirs = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        t, height, material = cast_rays(sensor_xy, dirs, obstacles)
        seen = np.flatnonzero(np.isfinite(t).any(axis=0))  # objects hit by at least one ray
        t, height, material = t[:, seen], height[seen], material[seen]
        n_az, n_ring = len(ang), len(self.tan_e)
        if t.shape[1] > _K_NEAREST:
            cand = np.argpartition(t, _K_NEAREST - 1, axis=1)[:, :_K_NEAREST]
        else:
            cand = np.broadcast_to(np.arange(t.shape[1]), (n_az, t.shape[1]))
        t_c = np.take_along_axis(t, cand, axis=1)  # (A, K)
        order = np.argsort(t_c, axis=1)
        cand = np.take_along_axis(cand, order, axis=1)
        t_c = np.take_along_axis(t_c, order, axis=1)
        z = self.h + t_c[:, :, None] * self.tan_e[None, None, :]  # beam height at each hit
        valid = np.isfinite(t_c)[:, :, None] & (z >= 0.0) & (z <= height[cand][:, :, None])
        if t_c.shape[1]:
            first = np.argmax(valid, axis=1)  # (A, R)
            hit = valid.any(axis=1)
            r_obj = np.where(hit, np.take_along_axis(t_c, first, axis=1), np.inf)
            mat_obj = material[np.take_along_axis(cand, first, axis=1)]
        else:
            r_obj = np.full((n_az, n_ring), np.inf)
            mat_obj = np.zeros((n_az, n_ring), dtype=int)
        ground = self.ground_xy_m[None, :] < r_obj
        r_xy = np.where(ground, self.ground_xy_m[None, :], r_obj)
        mat = np.where(ground, 0, mat_obj)
        r3 = r_xy / self.cos_e[None, :]
        ok = np.isfinite(r3) & (r3 >= spec.range_min_m) & (r3 <= spec.range_max_m)
        ia, ir = np.nonzero(ok)  # azimuth-major, ring ascending: the driver's order
        r3 = r3[ia, ir] + self.rng.normal(0.0, spec.range_noise_m, len(ia))
        r3 = np.clip(r3, spec.range_min_m, spec.range_max_m)
        rxy = r3 * self.cos_e[ir]
        out = np.empty(len(ia), dtype=POINT_DTYPE)
        out["x"] = rxy * np.cos(self.az_rad[ia])
        out["y"] = rxy * np.sin(self.az_rad[ia])
        out["z"] = r3 * np.sin(np.arctan(self.tan_e[ir]))
        base = INTENSITY_BY_MATERIAL[mat[ia, ir]]
        fall = 1.0 / (1.0 + r3 / 60.0)
        noise = self.rng.normal(1.0, 0.08, len(ia))
        out["intensity"] = np.clip(base * fall * noise, 1.0, 255.0)
        out["ring"] = ir.astype(np.uint16)
        out["time"] = self.time_s[ia]
        return out


def cull_obstacles(
    sensor_xy: np.ndarray,
    obstacles: Obstacles,
    range_m: float = 100.0,
    circle_range_m: float = 45.0,
) -> Obstacles:
    """Obstacles that can matter to a sensor at ``sensor_xy``.

    Thin round things (trees, people) further than ``circle_range_m`` span less than one
    2° azimuth step and are dropped to keep the cast cheap.
    """
    segs, circles = obstacles.segs, obstacles.circles
    near = _segment_distances(sensor_xy, segs) < range_m if len(segs) else np.zeros(0, bool)
    c_near = (
        np.hypot(*(circles[:, :2] - sensor_xy).T) < circle_range_m
        if len(circles)
        else np.zeros(0, bool)
    )
    return Obstacles(
        segs[near],
        obstacles.seg_height_m[near],
        obstacles.seg_material[near],
        circles[c_near],
        obstacles.circle_height_m[c_near],
        obstacles.circle_material[c_near],
    )


def _segment_distances(xy: np.ndarray, segs: np.ndarray) -> np.ndarray:
    a = segs[:, :2]
    ab = segs[:, 2:] - a
    u = np.clip(((xy - a) * ab).sum(axis=1) / np.maximum((ab * ab).sum(axis=1), 1e-12), 0, 1)
    return np.hypot(*(a + u[:, None] * ab - xy).T)
