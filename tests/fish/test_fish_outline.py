"""fish.outline: the drawn body is the simulated body (joints by the model's kinematics), straight
when the joints are, and mirrored with the gait."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nacpg_cosim.fish import model
from nacpg_cosim.fish.bodies import STATE_SIZE, build_layout
from nacpg_cosim.fish.outline import HEAD_POINTS, BodyGeometry, body_outline
from nacpg_cosim.fish.parameters import FishParameters, get_scalar, with_scalar
from nacpg_cosim.fish.simulation import simulate, sinusoidal_gait

angle = st.floats(-math.radians(60), math.radians(60))
pose = st.tuples(st.floats(-50, 50), st.floats(-50, 50), st.floats(-2 * math.pi, 2 * math.pi),
                 st.lists(angle, min_size=4, max_size=4))
geometry_changes = st.dictionaries(
    st.sampled_from(["head.length", "head.width", "link_1.length", "link_2.length", "link_3.length",
                     "link_4.length", "link_2.width", "fin.area", "fin.span"]),
    st.floats(0.5, 2.0), max_size=4)


def scaled(changes: dict[str, float]) -> FishParameters:
    """The default fish with some lengths and widths scaled, joint 1 at the middle of the head."""
    params = FishParameters()
    for name, factor in changes.items():
        if name != "head.length":
            params = with_scalar(params, name, factor * get_scalar(params, name))
    length = changes.get("head.length", 1.0) * params.head_length
    return dataclasses.replace(params, head_length=length, head_joint_offset=0.5 * length)


@settings(max_examples=60, deadline=None)
@given(pose, geometry_changes)
def test_joints_are_the_models_kinematics(sample, changes):
    params = scaled(changes)
    x, y, psi, theta = sample
    state = np.zeros(STATE_SIZE)
    state[:3], state[6:10] = (x, y, psi), theta
    layout = build_layout(params)
    bodies = model._bodies(layout, state, np.zeros(4))  # the dynamics' own recursion
    outline = body_outline(params, x, y, psi, theta)
    expected = np.array([body.origin for body in bodies] + [bodies[-1].point(params.fin_chord)[0]])
    np.testing.assert_allclose(outline.origins[0], expected, rtol=0, atol=1e-12)
    tip = model.trailing_edge(layout, np.array([x]), np.array([y]), np.array([psi]), np.array([theta]))
    np.testing.assert_allclose(outline.trailing_edge[0], np.ravel(tip), rtol=0, atol=1e-12)
    heading = np.array([math.cos(psi), math.sin(psi)])
    np.testing.assert_allclose(outline.nose[0], [x, y] + (params.head_length - params.head_joint_offset)
                               * heading, rtol=0, atol=1e-12)
    # each link's rectangle spans its joint to the next, at its own width
    links = outline.links[0]
    for k in range(4):
        np.testing.assert_allclose((links[k, 0] + links[k, 3]) / 2, expected[k + 1], atol=1e-12)
        np.testing.assert_allclose((links[k, 1] + links[k, 2]) / 2, expected[k + 2], atol=1e-12)
        assert np.hypot(*(links[k, 0] - links[k, 3])) == pytest.approx(params.link_width[k], rel=1e-12)


def test_fmu_scalars_give_the_same_geometry():
    params = scaled({"link_3.width": 1.7, "fin.span": 0.6})
    geometry = BodyGeometry.from_scalars(lambda name: get_scalar(params, name))
    assert geometry == BodyGeometry.from_parameters(params)
    assert geometry.body_length == pytest.approx(params.body_length, rel=1e-15)
    np.testing.assert_array_equal(geometry.joint_distance, build_layout(params).joint_distance)


def test_a_straight_zero_amplitude_fish_draws_a_straight_body():
    """It glides along its heading: every joint on the axis, every plate symmetric about it."""
    params = FishParameters(initial_psi=0.4, initial_x=1.0, initial_y=-2.0, initial_surge_speed=0.3)
    swim = simulate(sinusoidal_gait([0.0] * 4, [0.3] * 3, frequency=1.0), 1.0, params)
    outline = body_outline(params, swim["x"], swim["y"], swim["psi"], swim.theta)
    assert np.hypot(swim["x"][-1] - 1.0, swim["y"][-1] + 2.0) > 0.2  # it glided
    heading = np.array([math.cos(0.4), math.sin(0.4)])
    normal = np.array([-heading[1], heading[0]])
    every_point = np.concatenate([outline.origins, outline.nose[:, None]], axis=1)
    assert np.abs((every_point - [1.0, -2.0]) @ normal).max() < 1e-12  # all on the axis
    # the nose-to-tail length is the fish's, and the polygons are symmetric about the axis
    assert np.hypot(*(outline.nose - outline.trailing_edge).T) == pytest.approx(params.body_length, rel=1e-12)
    for polygon in outline.polygons():
        across = np.sort((polygon - [1.0, -2.0]) @ normal, axis=1)
        np.testing.assert_allclose(across, -across[:, ::-1], atol=1e-12)
    assert np.ptp((outline.head[-1] - [1.0, -2.0]) @ normal) == pytest.approx(params.head_width, rel=1e-12)


@settings(max_examples=40, deadline=None)
@given(pose)
def test_a_mirrored_pose_draws_the_mirrored_outline(sample):
    x, y, psi, theta = sample
    params = FishParameters()
    outline = body_outline(params, x, y, psi, theta)
    mirrored = body_outline(params, x, -y, -psi, [-t for t in theta])
    flip = np.array([1.0, -1.0])
    np.testing.assert_allclose(mirrored.origins, outline.origins * flip, rtol=0, atol=1e-12)
    np.testing.assert_allclose(mirrored.nose, outline.nose * flip, rtol=0, atol=1e-12)
    # mirroring reverses the winding: corner k of the mirror is corner -k (head) or 3 - k (plates)
    np.testing.assert_allclose(mirrored.head[:, -np.arange(HEAD_POINTS)], outline.head * flip, atol=1e-12)
    np.testing.assert_allclose(mirrored.links[:, :, ::-1], outline.links * flip, atol=1e-12)
    np.testing.assert_allclose(mirrored.fin[:, ::-1], outline.fin * flip, atol=1e-12)


def test_samples_are_vectorised_and_bad_shapes_refused():
    params = FishParameters()
    rng = np.random.default_rng(3)
    x, y, psi, theta = rng.normal(size=5), rng.normal(size=5), rng.normal(size=5), rng.normal(size=(5, 4))
    together = body_outline(params, x, y, psi, theta)
    assert together.links.shape == (5, 4, 4, 2) and together.head.shape == (5, HEAD_POINTS, 2)
    one = body_outline(params, x[2], y[2], psi[2], theta[2])
    np.testing.assert_array_equal(one.origins[0], together.origins[2])
    with pytest.raises(ValueError, match=r"theta has shape \(5, 3\): expected \(5, 4\)"):
        body_outline(params, x, y, psi, theta[:, :3])
