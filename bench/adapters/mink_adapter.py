"""mink (`mink`, differential IK on MuJoCo) behind the suite's interface.

Library conventions handled here:
  * Model: MuJoCo compiles the URDF text directly, but by default merges bodies
    joined by fixed joints into their parent, so the sole frames vanish. A
    `<mujoco><compiler fusestatic="false" discardvisual="true"/></mujoco>`
    element injected into <robot> keeps every link as a body; <visual> and
    <collision> are removed first (geometry_free_urdf: MuJoCo would load their
    meshes). MuJoCo refuses a moving body whose inertia is below mjMINVAL (the
    textbook biped's point masses): boundinertia="1e-12" lifts only such
    inertias; masses, COM and kinematics are untouched. Where MuJoCo's compile error
    names its documented fix, the adapter compiles again with it, as MuJoCo users do
    (COMPILER_FIXES; said in settings_used and `compiler_fixes`): "use 'balanceinertia'
    to fix" → balanceinertia="true" (inertias only); "mass and inertia of moving bodies
    must be larger than mjMINVAL" (massless moving links, e.g. Romeo's fingers) →
    boundmass="1e-12" (kg; a total-mass change below 1e-10 kg).
  * World: MuJoCo's world body is the URDF root's parent. Poses are taken in
    the base link's frame, T = T_base⁻¹ T_body (the root is welded at the
    identity, so this is exact, not a correction).
  * Joints and frames by name: mj_name2id (joints: qpos / dof addresses;
    links: bodies). An unknown name returns -1: ValueError.
  * FK: mj_kinematics, then data.xpos / data.xmat of the body (the link frame;
    the inertial frame is separate in MuJoCo).
  * Jacobian: mj_jacBody (after mj_comPos, as mink.Configuration.update does)
    gives rows [v; ω] about the body origin in world axes — the suite's
    convention once rotated into the base frame. (mink's own
    Configuration.get_frame_jacobian returns the body-frame Jacobian.)
  * Mass / COM: sum of body_mass, and data.subtree_com of the base body
    (computed by mj_comPos), in the base frame.
  * IK: mink's documented loop: Configuration(model), FrameTask(body, "body",
    position_cost=1, orientation_cost=1) (orientation_cost 0 for position-only
    settings), limits=[ConfigurationLimit(model)] (gain 0.95, its default),
    v = solve_ik(conf, tasks, dt, "daqp", limits=...) with its default damping
    1e-12 (mink's docs quickstart), conf.integrate_inplace(v, dt). Its arm
    examples damp more (arm_ur5e: 1e-3): method "qp_daqp_damping1e-3" is that
    labelled second setting. The QP is in Δq and the
    configuration limit ignores dt, so dt = 1. The loop is ours: tolerances,
    max_iter, time limit (IKClock), and why it stopped (IKTrace).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence

import numpy as np

from .common import (JointMap, as_configuration, as_pose, check_method, frame_list, geometry_free_urdf,
                      import_reason, iterate_to_target, reference_joint_limits, reference_joint_names, require,
                      tolerance_text, unknown_frame)
from .base import Adapter, Capabilities, IKOutcome, IKSettings, NotSupported

COMPILER = {"fusestatic": "false", "discardvisual": "true", "boundinertia": "1e-12"}
# (text of MuJoCo's compile error, the compiler options its documentation gives for it)
COMPILER_FIXES = (
    ("use 'balanceinertia' to fix", {"balanceinertia": "true"}),
    ("must be larger than mjMINVAL", {"boundmass": "1e-12"}),  # boundinertia is in COMPILER already
)
QP_SOLVER = "daqp"
DT = 1.0
# method -> solve_ik damping: its default (mink's quickstart), and the labelled second setting of
# its arm examples (examples/arm_ur5e.py)
DAMPING = {"qp_daqp": 1e-12, "qp_daqp_damping1e-3": 1e-3}
DAMPING_LABEL = {"qp_daqp": "default", "qp_daqp_damping1e-3": "second setting, NOT the default: arm_ur5e example"}
POSITION_COST, ORIENTATION_COST = 1.0, 1.0


def mujoco_urdf_text(urdf_text: str, fixes: dict | None = None) -> str:
    """URDF text MuJoCo compiles with every link kept as a body (see module docstring),
    with the compiler options `fixes` added."""
    root = ET.fromstring(geometry_free_urdf(urdf_text))
    for old in root.findall("mujoco"):
        root.remove(old)
    ET.SubElement(ET.SubElement(root, "mujoco"), "compiler", COMPILER | (fixes or {}))
    return ET.tostring(root, encoding="unicode")


def compile_model(mujoco, urdf_text: str) -> tuple[object, dict]:
    """(MjModel, the COMPILER_FIXES options applied): compile, and while MuJoCo's error names a
    documented fix not applied yet, apply it and compile again. ValueError: MuJoCo's last error."""
    fixes: dict = {}
    while True:
        try:
            return mujoco.MjModel.from_xml_string(mujoco_urdf_text(urdf_text, fixes)), fixes
        except ValueError as exc:
            fix = next((options for text, options in COMPILER_FIXES
                        if text in str(exc) and not options.items() <= fixes.items()), None)
            if fix is None:
                raise
            fixes = fixes | fix


def body_pose(data, body: int) -> np.ndarray:
    """World pose (4×4) of a MuJoCo body from data.xpos / data.xmat (kinematics already run)."""
    T = np.eye(4)
    T[:3, :3] = data.xmat[body].reshape(3, 3)
    T[:3, 3] = data.xpos[body]
    return T


class MinkAdapter(Adapter):
    name = "mink"
    library = "mink"
    capabilities = Capabilities(batched=False, mass=True, ik_joint_limits=True)
    ik_methods = tuple(DAMPING)
    step_methods = ("qp_daqp",)

    @classmethod
    def unavailable_reason(cls) -> str:
        return import_reason("mujoco", "mujoco") or import_reason("mink", "mink") or import_reason("daqp", "daqp")

    def __init__(self, spec):
        super().__init__(spec)
        mujoco = self.mujoco = require("mujoco", "mujoco")
        self.mink = require("mink", "mink")
        require("daqp", "daqp")
        self.joint_names = reference_joint_names(spec)
        self.joint_limits = reference_joint_limits(spec)
        try:
            self.model, self.compiler_fixes = compile_model(mujoco, spec.urdf.read_text())
        except ValueError as exc:
            raise ValueError(f"mink: MuJoCo cannot compile {spec.urdf}: {' '.join(str(exc).split())}") from None
        self.data = mujoco.MjData(self.model)
        names = [self.model.joint(j).name for j in range(self.model.njnt)]
        self.q_map = JointMap(self.joint_names, {n: int(self.model.jnt_qposadr[j]) for j, n in enumerate(names)},
                              self.name)
        self.v_map = JointMap(self.joint_names, {n: int(self.model.jnt_dofadr[j]) for j, n in enumerate(names)},
                              self.name)
        self.base = self.body_id(spec.base_link)
        self.limits = [self.mink.ConfigurationLimit(self.model)]

    def body_id(self, frame) -> int:
        body = self.mujoco.mj_name2id(self.model, self.mujoco.mjtObj.mjOBJ_BODY, frame) if isinstance(frame, str) else -1
        if body < 0:
            raise unknown_frame(self.name, frame, self.spec.name)
        return body

    def _qpos(self, q) -> np.ndarray:
        return self.q_map.scatter(as_configuration(q, len(self.joint_names)), self.model.nq,
                                  fill=self.model.qpos0)

    def _place(self, q) -> None:
        """Kinematics and COM quantities at q (mj_kinematics + mj_comPos)."""
        self.data.qpos[:] = self._qpos(q)
        self.mujoco.mj_kinematics(self.model, self.data)
        self.mujoco.mj_comPos(self.model, self.data)

    def _in_base(self, T_world: np.ndarray) -> np.ndarray:
        return np.linalg.solve(body_pose(self.data, self.base), T_world)

    # -- kinematics ---------------------------------------------------------------------
    def fk(self, q, frames: Sequence[str]) -> np.ndarray:
        bodies = [self.body_id(f) for f in frame_list(frames)]
        self._place(q)
        return np.stack([self._in_base(body_pose(self.data, b)) for b in bodies])

    def jacobian(self, q, frame: str) -> np.ndarray:
        body = self.body_id(frame)
        self._place(q)
        jacp, jacr = np.zeros((3, self.model.nv)), np.zeros((3, self.model.nv))
        self.mujoco.mj_jacBody(self.model, self.data, jacp, jacr, body)
        R_base = self.data.xmat[self.base].reshape(3, 3)
        return self.v_map.columns(np.vstack([R_base.T @ jacp, R_base.T @ jacr]))

    def total_mass(self) -> float:
        return float(self.model.body_mass.sum())

    def center_of_mass(self, q) -> np.ndarray:
        self._place(q)
        T_base = body_pose(self.data, self.base)
        return T_base[:3, :3].T @ (self.data.subtree_com[self.base] - T_base[:3, 3])

    # -- IK: FrameTask + ConfigurationLimit, solve_ik / integrate -----------------------------
    def ik(self, target, frame: str, q0, settings: IKSettings, method: str = "qp_daqp") -> IKOutcome:
        check_method(self, method)
        body = self.body_id(frame)
        target = as_pose(target)
        mink = self.mink
        orientation_cost = ORIENTATION_COST if settings.orientation else 0.0
        task = mink.FrameTask(frame, "body", position_cost=POSITION_COST, orientation_cost=orientation_cost)
        conf = mink.Configuration(self.model, self._qpos(q0))
        T_base = body_pose(conf.data, self.base)
        task.set_target(mink.SE3.from_matrix(T_base @ target))

        def step():
            v = mink.solve_ik(conf, [task], DT, QP_SOLVER, damping=DAMPING[method], limits=self.limits)
            conf.integrate_inplace(v, DT)

        return iterate_to_target(
            target, settings, lambda: np.linalg.solve(T_base, body_pose(conf.data, body)), step,
            lambda: self.q_map.gather(np.array(conf.q)), self.joint_names, self.joint_limits, mink.MinkError,
            settings_used=(
                f"{tolerance_text(settings)}, max_iter {settings.max_iter}, "
                f"time limit {settings.time_limit:g} s, FrameTask(body, position_cost {POSITION_COST:g}, "
                f"orientation_cost {orientation_cost:g}), ConfigurationLimit (gain 0.95, default), "
                f"solver {QP_SOLVER}, dt {DT:g}, damping {DAMPING[method]:g} ({DAMPING_LABEL[method]}), "
                f"no velocity limit, MuJoCo compiler {self.compiler_text()}"
            ))

    def ik_step(self, target, frame: str, q, dt: float, method: str = "qp_daqp", orientation: bool = True) -> IKOutcome:
        """One solve_ik with the tick's dt, ConfigurationLimit and VelocityLimit (the URDF's
        <limit velocity>, which MuJoCo does not read: passed by joint name; 0 = none), integrated."""
        if method not in self.step_methods:
            raise NotSupported(f"{self.name}: one-step method {method!r} not offered; use one of {self.step_methods}")
        self.body_id(frame)  # ValueError naming an unknown frame
        mink = self.mink
        if not hasattr(self, "_velocity_limit"):
            root = ET.fromstring(self.spec.urdf.read_text())
            speeds = {j.get("name"): float(j.find("limit").get("velocity", 0)) for j in root.iter("joint")
                      if j.find("limit") is not None and j.get("name") in self.joint_names}
            self._velocity_limit = mink.VelocityLimit(self.model, {n: v for n, v in speeds.items() if v > 0})
        orientation_cost = ORIENTATION_COST if orientation else 0.0
        task = mink.FrameTask(frame, "body", position_cost=POSITION_COST, orientation_cost=orientation_cost)
        conf = mink.Configuration(self.model, self._qpos(q))
        T_base = body_pose(conf.data, self.base)
        task.set_target(mink.SE3.from_matrix(T_base @ as_pose(target)))
        v = mink.solve_ik(conf, [task], dt, QP_SOLVER, damping=DAMPING[method],
                          limits=self.limits + [self._velocity_limit])
        conf.integrate_inplace(v, dt)
        return IKOutcome(q=self.q_map.gather(np.array(conf.q)), library_success=True, iterations=1,
                         settings_used=f"one solve_ik, dt {dt:g} s, FrameTask(body, position_cost {POSITION_COST:g}, "
                                       f"orientation_cost {orientation_cost:g}), ConfigurationLimit (gain 0.95), "
                                       f"VelocityLimit (URDF), solver {QP_SOLVER}, damping {DAMPING[method]:g}")

    def compiler_text(self) -> str:
        """The MuJoCo compiler options of this model, the documented fixes its errors asked for named."""
        text = "fusestatic=false, boundinertia=1e-12"
        if self.compiler_fixes:
            text += " + fixes its compile errors named: " + ", ".join(f"{k}={v}" for k, v in
                                                                      self.compiler_fixes.items())
        return text
