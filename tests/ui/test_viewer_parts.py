"""The viewer's pure parts: controls from Params, the stream budget, meshes, colours."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from app.behaviours import registry
from app.behaviours.aggregation import AggregationParams
from app.behaviours.random_walk import RandomWalkParams
from app.ui import meshes
from app.ui.colours import DEAD, LED_OFF, heatmap, linear, robot_colours
from app.ui.param_controls import coerce, controls
from app.ui.stream import MESH_BYTES_PER_ROBOT, plan


def test_every_param_gets_one_control_with_the_params_bounds():
    c = {k.name: k for k in controls(AggregationParams)}
    assert list(c) == list(AggregationParams.model_fields)
    assert c["p_leave"].kind == "number" and (c["p_leave"].low, c["p_leave"].high) == (0.0, 1.0)
    assert c["speed"].kind == "slider" and 0 < c["speed"].low < 0.01 and c["speed"].high == 1.0  # gt=0 stays open
    w = {k.name: k for k in controls(RandomWalkParams)}
    assert w["max_turn_steps"].integer and w["max_turn_steps"].step == 1
    assert coerce(w["max_turn_steps"], 19.6) == 20 and coerce(c["p_leave"], 1) == 1.0


@pytest.mark.parametrize("name", list(registry()))
def test_every_behaviours_controls_hold_their_default_and_it_validates(name):
    cls = registry()[name].Params
    for c in controls(cls):
        if c.low is not None:
            assert c.low <= c.default, c
        if c.high is not None:
            assert c.default <= c.high, c
    cls.model_validate({c.name: coerce(c, c.default) for c in controls(cls)})


@pytest.mark.parametrize("robots", [10, 100, 1000, 3000, 10000, 20000])
def test_stream_stays_within_the_byte_budget(robots):
    p = plan(robots, 30.0, 1_000_000)
    assert p.bytes_per_second(robots) <= 1_000_000 + 1e-6
    assert p.rate > 0


def test_small_swarms_get_the_mesh_at_full_rate_and_large_ones_a_point_cloud():
    assert plan(1000, 30.0, 1_000_000).mode == "mesh" and plan(1000, 30.0, 1_000_000).rate == 30.0
    assert plan(2000, 30.0, 1_000_000).mode == "mesh" and plan(2000, 30.0, 1_000_000).rate < 30.0
    big = plan(10000, 30.0, 1_000_000)
    assert big.mode == "points" and big.rate > 1_000_000 / (10000 * MESH_BYTES_PER_ROBOT)


@pytest.mark.parametrize("mesh", [meshes.robot(0.035, 0.04), meshes.disc(1.0, 0, 1), meshes.unit_box(),
                                  meshes.slabs(np.array([[0, 0, 1, 0], [1, 0, 1, 1]]), 0.01, 0.05)])
def test_meshes_are_closed_surfaces(mesh):
    v, f = mesh
    assert v.dtype == np.float32 and f.max() < len(v)
    edges = Counter(tuple(sorted(e)) for tri in f.tolist() for e in ((tri[0], tri[1]), (tri[1], tri[2]),
                                                                       (tri[2], tri[0])))
    assert set(edges.values()) == {2}


def test_prism_faces_point_outward():
    v, f = meshes.unit_box()
    centre = v.mean(axis=0)
    tri = v[f]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert np.all(np.einsum("ij,ij->i", normal, tri.mean(axis=1) - centre) > 0)


def test_heading_quaternion_turns_about_z():
    q = meshes.heading_quaternions(np.array([0.0, np.pi]))
    assert np.allclose(q[0], [1, 0, 0, 0]) and np.allclose(q[1], [0, 0, 0, 1], atol=1e-6)


def test_robot_colours_show_leds_grey_when_off_and_black_when_dead():
    led = np.array([[255, 0, 0], [0, 0, 0], [0, 200, 0]], dtype=np.uint8)
    out = robot_colours(led, np.array([True, True, False]))
    assert np.array_equal(out[0], [255, 0, 0])
    assert np.array_equal(out[1], linear(LED_OFF)) and np.array_equal(out[2], linear(DEAD))
    assert linear(np.array([128, 128, 128]))[0] < 128  # linear RGB is darker in numbers than sRGB


def test_heatmap_keeps_the_grids_rows_for_viser():
    grid = np.zeros((4, 5))
    grid[0, 2] = 1.0  # lowest y row: viser draws an image's first row at the plane's -y edge
    img = heatmap(grid)
    assert img.shape == (4, 5, 4) and img.dtype == np.uint8
    assert img[0, 2, :3].sum() > img[-1, 2, :3].sum() and img[0, 2, 3] > 0
