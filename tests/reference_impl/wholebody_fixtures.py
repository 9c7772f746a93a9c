"""Shared helpers of the whole-body reference tests: the OP3 on a floating base, and a
Pinocchio free-flyer model of the same URDF in the reference's joint order."""

from __future__ import annotations

import numpy as np

from reference_impl import load_robot
from reference_impl.floating_base import FloatingBase
from reference_impl.rotation import rpy_to_matrix
from robots import get_robot_spec


def op3_body():
    spec = get_robot_spec("op3")
    return spec, FloatingBase(load_robot(spec.urdf))


def random_state(robot, seed: int):
    """(q, p_B, R_B): joints inside their limits, a base anywhere with any orientation."""
    rng = np.random.default_rng(seed)
    lower, upper = robot.joint_limits
    q = rng.uniform(np.maximum(lower, -2.0), np.minimum(upper, 2.0))
    return q, rng.normal(size=3), rpy_to_matrix(rng.uniform(-np.pi, np.pi, 3))


def pinocchio_free_flyer(spec, robot):
    """(pin, model, data, to_q(q, p, R), v_columns) of the free-flyer model; v_columns maps
    reference joint j to its column in Pinocchio's v."""
    import pytest

    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromUrdf(str(spec.urdf), pin.JointModelFreeFlyer())
    ids = [model.getJointId(name) for name in robot.joint_names]
    q_idx = [model.joints[i].idx_q for i in ids]
    v_idx = [model.joints[i].idx_v for i in ids]

    def to_q(q, p, R):
        qp = pin.neutral(model)
        qp[:3], qp[3:7] = p, pin.Quaternion(R).coeffs()
        qp[q_idx] = q
        return qp

    return pin, model, model.createData(), to_q, v_idx
