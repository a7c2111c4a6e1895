"""ProxemicLayer values against a literal transcription of proxemic_layer.cpp (planners.md §2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from server.perception.people import Person
from server.planners.costmap import CostmapConfig, build_costmap, footprint_for
from server.planners.social_layers import ProxemicConfig, get_radius, proxemic_layer
from tests.utils.scenarios import make_scenario


def _reference(people, origin, shape, res, A=77.0, covar=0.25, cutoff=10.0, fac=5.0):  # noqa: ANN001, ANN202
    """ProxemicLayer::updateCosts cell by cell (pure Python, as in the C++)."""

    def gauss(x, y, x0, y0, varx, vary, skew):  # noqa: ANN001, ANN202
        h = math.hypot(x - x0, y - y0)
        a = math.atan2(y - y0, x - x0)
        mx, my = math.cos(a - skew) * h, math.sin(a - skew) * h
        return A * math.exp(-(mx * mx / (2 * varx) + my * my / (2 * vary)))

    def radius(var):  # noqa: ANN001, ANN202
        return math.sqrt(-2 * var * math.log(cutoff / A))

    grid = np.zeros(shape, dtype=np.uint8)
    for p in people:
        angle = math.atan2(p.vy_mps, p.vx_mps)
        factor = 1.0 + math.hypot(p.vx_mps, p.vy_mps) * fac
        base, point = radius(covar), radius(covar * factor)
        width = max(1, int((base + point) / res))
        cx, cy = p.x_m, p.y_m
        oy = cy - base if math.sin(angle) > 0 else cy + (point - base) * math.sin(angle) - base
        ox = cx - base if math.cos(angle) >= 0 else cx + (point - base) * math.cos(angle) - base
        dx, dy = int((ox - origin[0]) / res), int((oy - origin[1]) / res)
        for i in range(width):
            for j in range(width):
                if not (0 <= i + dx < shape[1] and 0 <= j + dy < shape[0]):
                    continue
                x, y = ox + res / 2 + i * res, oy + res / 2 + j * res
                diff = math.remainder(math.atan2(y - cy, x - cx) - angle, 2 * math.pi)
                if abs(diff) < math.pi / 2:
                    a = gauss(x, y, cx, cy, covar * factor, covar, angle)
                else:
                    a = gauss(x, y, cx, cy, covar, covar, 0.0)
                if a < cutoff:
                    continue
                grid[j + dy, i + dx] = max(int(a), grid[j + dy, i + dx])
    return grid


PEOPLE = [
    Person(1.0, 0.5, 0.0, 0.0, 0.25),
    Person(3.0, -1.0, 1.0, 0.3, 0.25),
    Person(-0.6, 1.4, -0.8, -0.9, 0.25),  # cos < 0 and sin < 0: the box shifts left and down
    Person(4.8, 2.2, 0.0, 1.5, 0.25),  # clipped by the grid edge
]


@pytest.mark.parametrize("k", range(len(PEOPLE)))
def test_layer_matches_reference_per_person(k: int) -> None:
    origin, shape, res = (-2.0, -2.5), (50, 70), 0.1
    got = proxemic_layer([PEOPLE[k]], origin, shape, res)
    want = _reference([PEOPLE[k]], origin, shape, res)
    assert got.dtype == np.uint8 and got.any()
    np.testing.assert_array_equal(got, want)


def test_layer_max_combines_people_and_matches_reference() -> None:
    origin, shape, res = (-2.05, -2.5), (50, 70), 0.1
    np.testing.assert_array_equal(
        proxemic_layer(PEOPLE, origin, shape, res), _reference(PEOPLE, origin, shape, res)
    )


def test_derived_radii_and_peak() -> None:
    assert get_radius(10, 77, 0.25) == pytest.approx(1.010, abs=1e-3)
    assert get_radius(10, 77, 0.25 * 6.0) == pytest.approx(2.47, abs=0.01)  # 1.0 m/s
    res = 0.02
    origin, shape = (-4.0, -4.0), (400, 400)
    still = proxemic_layer([Person(0.0, 0.0, 0.0, 0.0, 0.25)], origin, shape, res)
    assert still.max() in (76, 77)
    row = still[200]  # y ~ +0.01: along x through the person
    xs = origin[0] + (np.arange(400) + 0.5) * res
    assert np.abs(xs[row > 0]).max() == pytest.approx(1.01, abs=0.03)
    walking = proxemic_layer([Person(0.0, 0.0, 1.0, 0.0, 0.25)], origin, shape, res)
    ahead, behind = xs[walking[200] > 0].max(), xs[walking[200] > 0].min()
    assert ahead == pytest.approx(2.47, abs=0.03) and behind == pytest.approx(-1.01, abs=0.03)


def test_cutoff_at_or_above_amplitude_writes_nothing() -> None:
    cfg = ProxemicConfig(cutoff=80.0)
    assert not proxemic_layer(PEOPLE, (-2.0, -2.5), (50, 70), 0.1, cfg).any()


def test_layer_is_max_combined_and_never_inflated() -> None:
    sc = make_scenario((6.0, 0.0), walls=[((3.0, -2.0), (3.0, -1.0))])
    cfg = CostmapConfig()
    plain = build_costmap(sc, cfg, footprint_for("jackal"))
    layer = np.zeros_like(plain.cost)
    cells = plain.world_to_cell(np.array([[4.5, 1.5]]))[0]
    layer[cells[1] - 5 : cells[1] + 5, cells[0] - 5 : cells[0] + 5] = 77
    social = build_costmap(sc, cfg, footprint_for("jackal"), extra_layers=[layer])
    np.testing.assert_array_equal(social.cost, np.maximum(plain.cost, layer))
