"""Benchmark workloads: seeded, regenerated on demand, never hand-edited.

A workload is described by a `WorkloadSpec` (family, robot, size, seed) and
produced by `generate(spec)`; the same spec always gives the same arrays.
Every family is built with the reference robot's forward kinematics:

    random_configs          configurations uniform inside the joint limits
    reachable               IK targets = foot poses of random configurations
    near_singular_knee      the same, with the knee within `max_angle_deg` of straight
    near_singular_yaw_roll  hip-yaw and ankle-roll axes within `max_angle_deg` of parallel
    near_singular_roll_roll hip-roll and ankle-roll axes within `max_angle_deg` of parallel
    unreachable             foot targets farther from the hip than the leg can stretch

IK targets alternate between the left foot (even index) and the right foot
(odd index). Start configurations come from `start_configurations` under
the two start policies `nominal` (the robot's knees-bent posture) and
`random` (random configurations inside the limits, seeded apart from the
targets).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from reference_impl import Robot, load_robot
from robots import get_robot_spec

# Leg joints by role, in robots.registry's leg order hip_yaw ... ank_roll.
HIP_YAW, HIP_ROLL, HIP_PITCH, KNEE, ANK_PITCH, ANK_ROLL = range(6)
SIDES = ("left", "right")

CONFIG_FAMILIES = ("random_configs",)
TARGET_FAMILIES = (
    "reachable",
    "near_singular_knee",
    "near_singular_yaw_roll",
    "near_singular_roll_roll",
    "unreachable",
)
FAMILIES = CONFIG_FAMILIES + TARGET_FAMILIES
START_POLICIES = ("nominal", "random")

# Axis pairs of the two alignment families (leg roles, see HIP_YAW ...).
ALIGNED_AXES = {
    "near_singular_yaw_roll": (HIP_YAW, ANK_ROLL),
    "near_singular_roll_roll": (HIP_ROLL, ANK_ROLL),
}
# Unreachable targets lie at this multiple of the reach bound from the hip.
UNREACHABLE_FACTOR = (1.05, 1.5)


@dataclass(frozen=True)
class WorkloadSpec:
    """What to generate: pure data, hashable, printable."""

    family: str
    robot: str
    size: int
    seed: int
    max_angle_deg: float = 3.0  # near-singular families: bound on the defining angle

    def __post_init__(self):
        if self.family not in FAMILIES:
            raise ValueError(f"unknown workload family {self.family!r}; known: {', '.join(FAMILIES)}")
        if not isinstance(self.size, (int, np.integer)) or self.size < 1:
            raise ValueError(f"workload size must be a positive integer, got {self.size!r}")
        if not 0.0 < self.max_angle_deg < 90.0:
            raise ValueError(f"max_angle_deg must be in (0, 90), got {self.max_angle_deg}")

    @property
    def name(self) -> str:
        return f"{self.robot}/{self.family}[n={self.size}, seed={self.seed}]"


@dataclass(frozen=True, eq=False)
class Workload:
    """Generated arrays of one spec.

    q: (N, dof) configurations in the reference robot's joint order; for a
       target family, the configuration whose FK is the target (NaN rows for
       unreachable targets, which have none).
    frames, targets: the IK frame name and 4×4 target pose per row (target
       families only; empty otherwise).
    measure: the family's defining quantity per row, named by measure_name
       (knee angle or axis angle in degrees, distance / reach bound).
    """

    spec: WorkloadSpec
    joint_names: tuple[str, ...]
    q: np.ndarray
    frames: tuple[str, ...] = ()
    targets: np.ndarray | None = None
    measure: np.ndarray | None = None
    measure_name: str = ""

    def __len__(self) -> int:
        return len(self.q)

    @property
    def sides(self) -> tuple[str, ...]:
        return tuple(target_side(i) for i in range(len(self)))


# -- shared helpers ---------------------------------------------------------------------


@lru_cache(maxsize=None)
def reference_robot(robot: str) -> Robot:
    """The reference robot of a registered robot name (cached; used for FK only)."""
    return load_robot(get_robot_spec(robot).urdf)


def rng_for(seed: int, *keys: str) -> np.random.Generator:
    """An independent generator per (seed, keys): stable across runs and Python versions."""
    words = [zlib.crc32(key.encode()) for key in keys]
    return np.random.default_rng(np.random.SeedSequence([int(seed), *words]))


def target_side(i: int) -> str:
    """Targets alternate: even rows the left foot, odd rows the right foot."""
    return SIDES[i % 2]


def leg_indices(robot: Robot, robot_name: str, side: str) -> list[int]:
    """Positions in robot.joint_names of one leg's joints, hip_yaw ... ank_roll."""
    return [robot.joint_index(j) for j in get_robot_spec(robot_name).leg_joints[side]]


def finite_limits(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Joint limits, with unbounded joints sampled in [-π, π]."""
    lower, upper = robot.joint_limits
    return np.where(np.isfinite(lower), lower, -np.pi), np.where(np.isfinite(upper), upper, np.pi)


def random_configurations(robot: Robot, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, dof) configurations uniform inside the joint limits."""
    lower, upper = finite_limits(robot)
    return rng.uniform(lower, upper, size=(n, robot.dof))


def nominal_configuration(robot: Robot, robot_name: str) -> np.ndarray:
    """The robot's nominal (knees-bent) posture as a vector; joints not named are 0."""
    q = np.zeros(robot.dof)
    for joint, angle in get_robot_spec(robot_name).nominal_posture.items():
        q[robot.joint_index(joint)] = angle
    return q


def frame_pose(robot: Robot, q: np.ndarray, frame: str) -> np.ndarray:
    """4×4 pose of frame at q by the reference FK."""
    robot.forward_kinematics(q)
    return robot.transform(frame)


def world_axis(robot: Robot, joint: str) -> np.ndarray:
    """World direction of a joint axis at the robot's current state (FK done)."""
    link = robot.link(_joint_link(robot, joint))
    return link.R @ link.a


def joint_origin(robot: Robot, joint: str) -> np.ndarray:
    """World position of a joint's origin at the robot's current state (FK done)."""
    return robot.link(_joint_link(robot, joint)).p.copy()


def _joint_link(robot: Robot, joint: str) -> str:
    """Name of the link whose (parent-side) joint is `joint`."""
    robot.joint_index(joint)  # validates the name
    return _links_by_joint(robot)[joint]


@lru_cache(maxsize=None)
def _links_by_joint(robot: Robot) -> dict[str, str]:
    return {link.joint_name: link.name for link in robot.links if link.joint_name}


def line_angle(a: np.ndarray, b: np.ndarray) -> float:
    """Angle in [0, π/2] between the lines along a and b (sign-free)."""
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    return float(np.arctan2(np.linalg.norm(np.cross(a, b)), abs(a @ b)))


def axis_alignment_angle(robot: Robot, robot_name: str, q: np.ndarray, side: str, roles) -> float:
    """Angle (rad) between the world axes of two leg joints (roles, e.g. HIP_YAW, ANK_ROLL)."""
    legs = get_robot_spec(robot_name).leg_joints[side]
    robot.forward_kinematics(q)
    return line_angle(world_axis(robot, legs[roles[0]]), world_axis(robot, legs[roles[1]]))


def knee_bend_angle(robot: Robot, robot_name: str, q: np.ndarray, side: str) -> float:
    """Geometric knee bend (rad): angle between thigh (hip-pitch → knee joint origins)
    and shank (knee → ankle-pitch), 0 when the leg is straight; independent of axis signs."""
    legs = get_robot_spec(robot_name).leg_joints[side]
    robot.forward_kinematics(q)
    hip, knee, ankle = (joint_origin(robot, legs[r]) for r in (HIP_PITCH, KNEE, ANK_PITCH))
    thigh, shank = knee - hip, ankle - knee
    return float(np.arctan2(np.linalg.norm(np.cross(thigh, shank)), thigh @ shank))


def reach_bound(robot: Robot, robot_name: str, side: str) -> tuple[np.ndarray, float]:
    """(hip point, bound): the hip-yaw joint origin, which no leg joint moves, and
    the sum of the link offsets from it to the foot frame, which by the triangle
    inequality bounds the hip-to-foot distance in every configuration."""
    spec = get_robot_spec(robot_name)
    hip_joint = spec.leg_joints[side][HIP_YAW]
    route = robot.route(spec.feet[side])
    hip_link = robot.link_index(_joint_link(robot, hip_joint))
    robot.forward_kinematics(np.zeros(robot.dof))
    hip = robot.links[hip_link].p.copy()
    after = route[route.index(hip_link) + 1 :]
    return hip, float(sum(np.linalg.norm(robot.links[j].b) for j in after))


def random_rotations(n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3, 3) rotations uniform on SO(3) (normalised Gaussian quaternions)."""
    quat = rng.normal(size=(n, 4))
    w, x, y, z = (quat / np.linalg.norm(quat, axis=1, keepdims=True)).T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )


# -- families ---------------------------------------------------------------------------


def _targets_of(robot: Robot, robot_name: str, Q: np.ndarray) -> tuple[tuple[str, ...], np.ndarray]:
    feet = get_robot_spec(robot_name).feet
    frames = tuple(feet[target_side(i)] for i in range(len(Q)))
    return frames, np.stack([frame_pose(robot, q, f) for q, f in zip(Q, frames)])


def _near_straight_knee(robot, name, rng, spec) -> tuple[np.ndarray, np.ndarray]:
    """Random configurations with the target leg's knee angle uniform in ±max_angle
    around straight (q_knee = 0 is the straight leg in the registered robots)."""
    lower, upper = finite_limits(robot)
    Q = random_configurations(robot, spec.size, rng)
    bound = np.radians(spec.max_angle_deg)
    measure = np.empty(spec.size)
    for i, q in enumerate(Q):
        k = leg_indices(robot, name, target_side(i))[KNEE]
        q[k] = np.clip(rng.uniform(-bound, bound), lower[k], upper[k])
        measure[i] = np.degrees(knee_bend_angle(robot, name, q, target_side(i)))
    return Q, measure


def align_axes(robot, name, q, side, roles, lower, upper, max_iter=20) -> np.ndarray | None:
    """Gauss-Newton on r = a_i × a_j over the joints between the two axes.

    Turning joint k (between i and j) rotates a_j about a_k, so
    ∂r/∂q_k = a_i × (a_k × a_j): one FK per iteration. Returns an aligned
    configuration inside the limits, or None when this start does not converge.
    """
    legs = get_robot_spec(name).leg_joints[side]
    idx = leg_indices(robot, name, side)
    between = range(roles[0] + 1, roles[1])
    q = q.copy()
    for _ in range(max_iter):
        robot.forward_kinematics(q)
        a_i, a_j = world_axis(robot, legs[roles[0]]), world_axis(robot, legs[roles[1]])
        r = np.cross(a_i, a_j)
        if np.linalg.norm(r) < 1e-13:
            return q
        J = np.stack([np.cross(a_i, np.cross(world_axis(robot, legs[k]), a_j)) for k in between], 1)
        step = np.linalg.lstsq(J, -r, rcond=None)[0]
        cols = [idx[k] for k in between]
        q[cols] = np.clip(q[cols] + step, lower[cols], upper[cols])
    return None


def _near_aligned_axes(robot, name, rng, spec) -> tuple[np.ndarray, np.ndarray]:
    """Random configurations driven to exact alignment of the family's axis pair, then
    perturbed: the between-joints move by δ with Σ|δ_k| ≤ max_angle. Turning one joint
    by δ turns the far axis by δ, so the alignment angle stays ≤ max_angle (checked)."""
    roles = ALIGNED_AXES[spec.family]
    lower, upper = finite_limits(robot)
    bound = np.radians(spec.max_angle_deg)
    Q, measure = np.empty((spec.size, robot.dof)), np.empty(spec.size)
    for i in range(spec.size):
        side = target_side(i)
        idx = leg_indices(robot, name, side)
        cols = [idx[k] for k in range(roles[0] + 1, roles[1])]
        for _attempt in range(100):
            q = align_axes(robot, name, random_configurations(robot, 1, rng)[0], side, roles, lower, upper)
            if q is None:
                continue
            direction = rng.normal(size=len(cols))
            delta = direction / np.abs(direction).sum() * bound * rng.uniform()
            q[cols] = np.clip(q[cols] + delta, lower[cols], upper[cols])
            angle = axis_alignment_angle(robot, name, q, side, roles)
            if angle <= bound:
                Q[i], measure[i] = q, np.degrees(angle)
                break
        else:  # pragma: no cover - would mean the family is impossible within the limits
            raise RuntimeError(f"{spec.name}: could not align the axes within the joint limits")
    return Q, measure


def _unreachable(robot, name, rng, spec) -> Workload:
    """Targets at UNREACHABLE_FACTOR × reach bound from the hip in a random direction,
    with random orientation: out of reach in every configuration."""
    frames, targets, measure = [], np.tile(np.eye(4), (spec.size, 1, 1)), np.empty(spec.size)
    targets[:, :3, :3] = random_rotations(spec.size, rng)
    feet = get_robot_spec(name).feet
    reach = {side: reach_bound(robot, name, side) for side in SIDES}
    for i in range(spec.size):
        side = target_side(i)
        hip, bound = reach[side]
        direction = rng.normal(size=3)
        factor = rng.uniform(*UNREACHABLE_FACTOR)
        targets[i, :3, 3] = hip + direction / np.linalg.norm(direction) * factor * bound
        frames.append(feet[side])
        measure[i] = factor
    return Workload(
        spec,
        tuple(robot.joint_names),
        np.full((spec.size, robot.dof), np.nan),
        tuple(frames),
        targets,
        measure,
        "distance_over_reach_bound",
    )


def generate(spec: WorkloadSpec) -> Workload:
    """The arrays of a workload spec (deterministic in the spec)."""
    robot = reference_robot(spec.robot)
    rng = rng_for(spec.seed, "workload", spec.robot, spec.family)
    names = tuple(robot.joint_names)
    if spec.family == "random_configs":
        return Workload(spec, names, random_configurations(robot, spec.size, rng))
    if spec.family == "unreachable":
        return _unreachable(robot, spec.robot, rng, spec)
    if spec.family == "reachable":
        Q, measure, measure_name = random_configurations(robot, spec.size, rng), None, ""
    elif spec.family == "near_singular_knee":
        Q, measure = _near_straight_knee(robot, spec.robot, rng, spec)
        measure_name = "knee_bend_deg"
    else:
        Q, measure = _near_aligned_axes(robot, spec.robot, rng, spec)
        measure_name = "axis_angle_deg"
    frames, targets = _targets_of(robot, spec.robot, Q)
    return Workload(spec, names, Q, frames, targets, measure, measure_name)


def start_configurations(robot_name: str, policy: str, n: int, seed: int) -> np.ndarray:
    """(n, dof) IK start configurations: the nominal posture repeated, or random ones
    inside the limits drawn from a generator independent of every target family."""
    robot = reference_robot(robot_name)
    if policy == "nominal":
        return np.tile(nominal_configuration(robot, robot_name), (n, 1))
    if policy == "random":
        return random_configurations(robot, n, rng_for(seed, "start", robot_name))
    raise ValueError(f"unknown start policy {policy!r}; known: {', '.join(START_POLICIES)}")
