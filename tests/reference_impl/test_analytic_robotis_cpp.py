"""Our FK and closed-form IK against the outputs of ROBOTIS's C++ kinematics
(op3_kinematics_dynamics, the code the lecture's listings come from).

The C++ model differs from ours in one number: its knee origin is (0.0001, 0, -0.11015),
ours (the upstream URDF's) (0, 0, -0.11015). Every frame below the knee is therefore
shifted by exactly R_thigh·(1e-4, 0, 0): 1e-4 m in position, nothing in rotation.
With that offset put into a copy of our model, both agree to rounding.
"""

import copy
import csv
from pathlib import Path

import numpy as np
import pytest

from reference_impl import load_robot
from closed_form import op3_batch
from reference_impl.analytic import LegGeometry
from reference_impl.fast.analytic_batch import leg_ik_batch_full as leg_ik_batch
from reference_impl.batch import rotation_angle_batch
from reference_impl.rotation import rpy_to_matrix
from robots import get_robot_spec

CPP = Path(__file__).resolve().parents[3] / "shared" / "reference" / "robotis_cpp"
pytestmark = pytest.mark.skipif(not CPP.is_dir(), reason="../shared/reference is absent")

OP3 = get_robot_spec("op3")
LEG = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ank_pitch", "ank_roll")
FRAMES = {"r_ank_roll": "r_ank_roll_link", "r_leg_end": "r_leg_end",
          "l_ank_roll": "l_ank_roll_link", "l_leg_end": "l_leg_end"}
CPP_KNEE = np.array([0.0001, 0.0, -0.11015])


def read(name):
    with open(CPP / name, newline="") as f:
        return list(csv.DictReader(f))


def column(rows, key):
    return np.array([float(row[key]) for row in rows])


@pytest.fixture(scope="module")
def ours():
    return load_robot(OP3.urdf)


@pytest.fixture(scope="module")
def cpp_model(ours):
    """Our model with the C++ knee origin."""
    robot = copy.deepcopy(ours)
    for side in "lr":
        robot.link(f"{side}_knee_link").b = CPP_KNEE.copy()
    return robot


def test_fk_matches_cpp(ours, cpp_model):
    """Our frames sit exactly the knee offset from the C++ FK's, and match it with the C++ knee origin put in."""
    rows = read("fk_cases.csv")
    Q = np.zeros((len(rows), ours.dof))
    for joint in OP3.joint_names:
        Q[:, ours.joint_index(joint)] = column(rows, joint)
    T_ours, T_cpp_model = ours.forward_kinematics_batch(Q), cpp_model.forward_kinematics_batch(Q)
    for frame, link in FRAMES.items():
        p = np.stack([column(rows, f"{frame}_p{c}") for c in "xyz"], 1)
        R = np.stack([column(rows, f"{frame}_R{i}{j}") for i in range(3) for j in range(3)], 1)
        R = R.reshape(-1, 3, 3)
        k = ours.link_index(link)
        shift = np.linalg.norm(T_ours[:, k, :3, 3] - p, axis=1)
        print(f"\n{frame}: |p_ours - p_cpp| in [{shift.min():.15g}, {shift.max():.15g}] m, "
              f"rotation ≤ {rotation_angle_batch(T_ours[:, k, :3, :3], R).max():.1e} rad")
        assert np.abs(shift - 1e-4).max() <= 1e-12  # the knee offset, exactly
        assert rotation_angle_batch(T_ours[:, k, :3, :3], R).max() <= 1e-12
        np.testing.assert_allclose(T_cpp_model[:, k, :3, 3], p, rtol=0, atol=1e-12)
        np.testing.assert_allclose(T_cpp_model[:, k, :3, :3], R, rtol=0, atol=1e-12)


@pytest.fixture(scope="module")
def ik_cases():
    """(side, target 4×4 in body_link, C++ angles, generating angles) per case."""
    cases = []
    for row in read("ik_cases.csv"):
        side = "right" if row["leg"] == "r" else "left"
        T = np.eye(4)
        T[:3, :3] = rpy_to_matrix([float(row[k]) for k in ("roll", "pitch", "yaw")])
        hip = np.array([0.0, -0.035 if side == "right" else 0.035, -0.0285])
        T[:3, 3] = hip + [float(row[k]) for k in "xyz"]
        cases.append((side, T, row["cpp_ok"] == "ok",
                      np.array([float(row[f"q_{j}"]) for j in LEG]),
                      np.array([float(row[f"fk_{j}"]) for j in LEG])))
    return cases


def by_side(cases, side):
    picked = [c for c in cases if c[0] == side]
    return (np.array([c[1] for c in picked]), np.array([c[2] for c in picked]),
            np.array([c[3] for c in picked]), np.array([c[4] for c in picked]))


def sole_errors(robot, side, q_leg, T):
    Q = np.zeros((len(q_leg), robot.dof))
    Q[:, [robot.joint_index(j) for j in OP3.leg_joints[side]]] = q_leg
    fk = robot.forward_kinematics_batch(Q)[:, robot.link_index(OP3.feet[side])]
    position = np.linalg.norm(fk[:, :3, 3] - T[:, :3, 3], axis=1)
    return position, rotation_angle_batch(fk[:, :3, :3], T[:, :3, :3])


@pytest.mark.parametrize("side", ["left", "right"])
def test_closed_form_against_cpp(ours, cpp_model, ik_cases, side):
    """Where the C++ says ok and the target is reachable:
    * our closed form reaches the target on our model (≤ 1e-10);
    * on the C++ geometry it gives back the angles that made the target (≤ 1e-12 rad),
      which the C++ closed form itself misses by 0.5e-3 to 6e-3 rad;
    * on our model its angles differ from those by the knee offset's 1e-4/0.11 rad;
    * the C++ answer misses the target by exactly 1e-4 m on its own model (rotation
      exact): its closed form puts the sole right under the ankle point, leaving out
      the sole's 0.0001 m x offset (ank_roll x −0.0241 + leg_end x 0.024); with the
      sole moved there its answer is exact.
    """
    T, cpp_ok, q_cpp, q_made = by_side(ik_cases, side)
    assert cpp_ok.all()  # the C++ says ok everywhere, NaN included
    ok = np.isfinite(q_cpp).all(1)
    out = op3_batch(side, T)
    assert (out.success == ok).all()  # we fail exactly the unreachable ones
    geo_cpp = LegGeometry.from_robot(cpp_model, OP3.feet[side], OP3.leg_joints[side])
    exact = leg_ik_batch(geo_cpp, T[ok])
    assert exact.success.all()
    ours_vs_made = np.abs(out.q[ok] - q_made[ok]).max(1)
    exact_vs_made = np.abs(exact.q - q_made[ok]).max(1)
    cpp_vs_made = np.abs(q_cpp[ok] - q_made[ok]).max(1)
    ours_vs_cpp = np.abs(out.q[ok] - q_cpp[ok]).max(1)
    cpp_position, cpp_rotation = sole_errors(cpp_model, side, q_cpp[ok], T[ok])
    print(f"\n{side}: {ok.sum()} reachable cases; max |Δq| ours-on-C++-model vs generating "
          f"{exact_vs_made.max():.1e}, ours vs generating {ours_vs_made.max():.2e}, C++ vs "
          f"generating {cpp_vs_made.min():.1e}..{cpp_vs_made.max():.1e}, ours vs C++ "
          f"{ours_vs_cpp.max():.1e} rad; C++ answer on its model misses by "
          f"{cpp_position.min():.6e}..{cpp_position.max():.6e} m, {cpp_rotation.max():.0e} rad")
    assert out.position_error[ok].max() <= 1e-10 and out.rotation_error[ok].max() <= 1e-10
    assert exact_vs_made.max() <= 1e-12
    assert ours_vs_made.max() <= 1e-3
    assert cpp_vs_made.min() > 1e-4
    assert np.abs(cpp_position - 1e-4).max() <= 1e-12 and cpp_rotation.max() <= 1e-12
    sole_under_ankle = copy.deepcopy(cpp_model)
    sole_under_ankle.link(OP3.feet[side]).b = np.array([0.0241, 0.0, -0.0305])
    assert sole_errors(sole_under_ankle, side, q_cpp[ok], T[ok])[0].max() <= 1e-12


def test_unreachable_cases_fail_where_cpp_returns_nan(ik_cases):
    """Every 25th case is out of reach: the C++ returns ok with NaN, we return failure."""
    for side in ("left", "right"):
        T, _, q_cpp, _ = by_side(ik_cases, side)
        nan = ~np.isfinite(q_cpp).all(1)
        assert nan.sum() == 4
        out = op3_batch(side, T[nan])
        assert not out.success.any() and not out.reachable.any()
        assert np.isfinite(out.q).all()
