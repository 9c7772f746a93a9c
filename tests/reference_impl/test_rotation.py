"""Rotations of the lecture (reference_impl.rotation): elementary rotations, Rodrigues, the log map."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from reference_impl.rotation import hat, rodrigues, rot_x, rot_y, rot_z, rotation_angle, rotation_log


@pytest.mark.parametrize("rot, axis", [(rot_x, [1, 0, 0]), (rot_y, [0, 1, 0]), (rot_z, [0, 0, 1])])
def test_elementary_rotations_are_rodrigues_about_the_axes(rot, axis):
    for q in (-2.5, -0.3, 0.0, 0.7, np.pi):
        np.testing.assert_allclose(rot(q), rodrigues(np.array(axis, dtype=float), q), atol=1e-15)


def test_hat_is_the_cross_product():
    a, x = np.array([0.3, -1.2, 2.0]), np.array([-0.7, 0.4, 1.1])
    np.testing.assert_allclose(hat(a) @ x, np.cross(a, x), atol=1e-15)


@settings(max_examples=200, deadline=None)
@given(
    axis=st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(
        lambda a: np.linalg.norm(a) > 1e-3
    ),
    angle=st.one_of(st.floats(-np.pi, np.pi), st.sampled_from([np.pi, -np.pi, 0.0, 1e-9])),
)
def test_log_map_inverts_rodrigues(axis, angle):
    """rotation_log inverts rodrigues within angle π, and rotation_angle gives the absolute angle, at ±π too."""
    a = np.asarray(axis) / np.linalg.norm(axis)
    R = rodrigues(a, angle)
    omega = rotation_log(R)
    assert np.linalg.norm(omega) <= np.pi + 1e-12
    np.testing.assert_allclose(rodrigues_vector(omega), R, atol=1e-9)
    assert rotation_angle(R, np.eye(3)) == pytest.approx(abs(angle), abs=1e-7)


def rodrigues_vector(omega):
    angle = np.linalg.norm(omega)
    return np.eye(3) if angle == 0 else rodrigues(omega / angle, angle)
