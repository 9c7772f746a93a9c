"""Klampt (`klampt`) behind the suite's interface.

Library conventions handled here:
  * Model: WorldModel().loadRobot(spec.urdf) of the suite's mesh-free URDF. The loader
    prints lines ("WorldModel::LoadRobot: ...", "URDFParser: ...") from C++ straight to
    file descriptor 1: the load runs with fd 1 redirected to a temporary file (_quiet_fd1)
    so the progress output stays clean; the text is kept for the error when a load fails.
  * Floating base: Klampt puts five virtual links (base0 … base4: x, y, z translations
    and three rotations) in front of the URDF's root. They are kept at 0 (the root link's
    frame is then Klampt's world) and never move: every IK restricts the solver's active
    DOFs to the route's joints (IKSolver.setActiveDofs), so the base (and the other leg)
    stay fixed. Their limits are left as loaded (±inf).
  * Joints: the configuration is indexed by links, a joint by its child link. The URDF's
    joint -> child link map (read from the file) and robot.link(child).getIndex() give
    each reference joint's slot, by name (JointMap).
  * Frames: link names (robot.link(name).getIndex() is -1 for an unknown one ->
    ValueError); Klampt's virtual base links are not frames of the suite.
  * FK: link.getTransform() -> (R as 9 numbers, column-major, t): T = [[R, t], [0, 1]].
  * Jacobian: link.getJacobian([0, 0, 0]) is 6 × numLinks with rows [ω; v] (angular
    first, its docstring) in world axes, about the link origin: the rows are swapped
    to [v; ω] and the columns of the reference joints kept.
  * Mass and COM: Σ link.getMass().mass over all links and robot.getCom() (the root
    link is a real link of the model, so it counts). Klampt's URDF loader gives a link
    without <inertial> (the soles) a default mass of 1e-4 kg (inertia 1e-8); URDF reads
    such a link as massless, so the adapter sets those links' mass to 0
    (link.setMass) and lists them in massless_links.
  * IK: klampt.model.ik.objective(link, R=..., t=...) (position-only settings: the
    link origin as a point, objective(link, local=[0, 0, 0], world=[p])),
    ik.solver(objective) with setMaxIters(max_iter), setTolerance(tol), joint limits
    on (its default: the URDF's limits), setActiveDofs(route), the start q0 set as the
    robot's configuration. Its tolerance bounds each component of the residual (the
    position error and the rotation vector, an ∞-norm), not a Euclidean norm: tol =
    min(position_tol, rotation_tol)/√3 makes each 3-vector's norm ≤ the profile's
    tolerance. Methods:
      - "solve": one IKSolver.solve() from q0 (Newton–Raphson, local);
      - "solve_restarts": ik.solve_global(objective, iters, tol, activeDofs,
        numRestarts=100 (its default), startRandom=False), the documented random
        restart solve (labelled multi-start): solve from q0, then up to 100 times
        sampleInitial() + solve(). Klampt's random seed is set to 0 before each call
        (set_random_seed), so a target's answer does not depend on the order of the
        calls. solve_global reports no iteration count (iterations 0).
    No time limit exists in Klampt's IK: it is not enforced inside the call (bounded
    by max_iter × (restarts + 1) iterations); the protocol's judge charges the time.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Sequence

import numpy as np

from .common import (JointMap, as_configuration, as_pose, check_method, frame_list, import_reason,
                      reference_joint_names, require, tolerance_text, unknown_frame)
from .base import Adapter, Capabilities, IKOutcome, IKSettings, NotSupported

LIBRARY_RESTARTS = 100  # ik.solve_global's default numRestarts
RESTART_SEED = 0
MOVABLE_TYPES = ("revolute", "continuous", "prismatic")


@contextlib.contextmanager
def _quiet_fd1(sink: list[str]):
    """Send what C++ code writes to file descriptor 1 to a temporary file; its text is
    appended to sink."""
    sys.stdout.flush()
    saved = os.dup(1)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 1)
        try:
            yield
        finally:
            try:
                sys.stdout.flush()
            except ValueError:
                pass
            os.dup2(saved, 1)
            os.close(saved)
            tmp.seek(0)
            sink.append(tmp.read().decode(errors="replace"))


def urdf_links_without_inertial(path) -> list[str]:
    """Names of the URDF's links that have no <inertial> element (massless in URDF)."""
    return [link.get("name") for link in ET.parse(path).getroot().iter("link") if link.find("inertial") is None]


def urdf_joint_children(path) -> dict[str, str]:
    """{movable joint name: its child link name} read from the URDF file."""
    root = ET.parse(path).getroot()
    return {j.get("name"): j.find("child").get("link") for j in root.iter("joint")
            if j.get("type") in MOVABLE_TYPES and j.find("child") is not None}


class KlamptAdapter(Adapter):
    name = "klampt"
    library = "klampt"
    capabilities = Capabilities(batched=False, mass=True, ik_joint_limits=True)
    ik_methods = ("solve", "solve_restarts")

    @classmethod
    def unavailable_reason(cls) -> str:
        return import_reason("klampt", "klampt")

    def __init__(self, spec):
        super().__init__(spec)
        self.klampt = require("klampt", "klampt")
        self.ik_module = require("klampt.model.ik", "klampt")
        self.joint_names = reference_joint_names(spec)
        self.world = self.klampt.WorldModel()
        printed: list[str] = []
        with _quiet_fd1(printed):
            loaded = self.world.loadRobot(str(spec.urdf))
        self.loader_output = "".join(printed)
        if not loaded or self.world.numRobots() < 1:
            lines = " | ".join(self.loader_output.strip().splitlines()[-3:])
            raise ValueError(f"{self.name}: cannot load {spec.urdf}: {lines}")
        robot = self.robot = self.world.robot(0)
        self.n_links = robot.numLinks()
        self.massless_links = urdf_links_without_inertial(spec.urdf)
        for name in self.massless_links:  # the loader's default 1e-4 kg -> URDF's massless link
            massless = robot.link(name).getMass()
            massless.setMass(0.0)
            massless.setInertia([0.0] * 9)
            robot.link(name).setMass(massless)
        children = urdf_joint_children(spec.urdf)
        self.q_map = JointMap(self.joint_names, {j: robot.link(c).getIndex() for j, c in children.items()
                                                 if robot.link(c).getIndex() >= 0}, self.name)
        self._link_of = {i: int(slot) for i, slot in enumerate(self.q_map.slots)}
        self._frames = {robot.link(i).getName() for i in range(self.n_links)} - self._virtual_links()
        self._routes: dict[str, list[int]] = {}

    def _virtual_links(self) -> set[str]:
        """Klampt's floating-base links in front of the URDF root (base0 … base4)."""
        robot, names = self.robot, set()
        index = self.robot.link(self.spec.base_link).getIndex()
        if index < 0:
            raise ValueError(f"{self.name}: base link {self.spec.base_link!r} not in {self.spec.urdf}")
        parent = robot.link(index).getParent()
        while parent >= 0:
            names.add(robot.link(parent).getName())
            parent = robot.link(parent).getParent()
        return names

    # -- helpers ------------------------------------------------------------------------
    def link(self, frame):
        if not isinstance(frame, str) or frame not in self._frames:
            raise unknown_frame(self.name, frame, self.spec.name)
        return self.robot.link(frame)

    def _set(self, q) -> None:
        q = as_configuration(q, len(self.joint_names))
        self.robot.setConfig(self.q_map.scatter(q, self.n_links).tolist())

    def route(self, frame: str) -> list[int]:
        """Reference indices of the joints between the base and frame (root to frame)."""
        if frame not in self._routes:
            slots = {int(s): i for i, s in enumerate(self.q_map.slots)}
            chain, index = [], self.link(frame).getIndex()
            while index >= 0:
                if index in slots:
                    chain.append(slots[index])
                index = self.robot.link(index).getParent()
            self._routes[frame] = sorted(chain)
        return self._routes[frame]

    # -- kinematics ---------------------------------------------------------------------
    def fk(self, q, frames: Sequence[str]) -> np.ndarray:
        links = [self.link(f) for f in frame_list(frames)]
        self._set(q)
        poses = np.tile(np.eye(4), (len(links), 1, 1))
        for pose, link in zip(poses, links):
            R, t = link.getTransform()
            pose[:3, :3] = np.reshape(R, (3, 3)).T  # column-major
            pose[:3, 3] = t
        return poses

    def jacobian(self, q, frame: str) -> np.ndarray:
        link = self.link(frame)
        self._set(q)
        J = np.asarray(link.getJacobian([0.0, 0.0, 0.0]), dtype=float)  # rows [ω; v]
        return self.q_map.columns(np.vstack([J[3:], J[:3]]))

    def total_mass(self) -> float:
        return float(sum(self.robot.link(i).getMass().mass for i in range(self.n_links)))

    def center_of_mass(self, q) -> np.ndarray:
        self._set(q)
        return np.array(self.robot.getCom(), dtype=float)

    # -- IK ----------------------------------------------------------------------------
    def ik(self, target, frame: str, q0, settings: IKSettings, method: str = "solve") -> IKOutcome:
        check_method(self, method)
        link = self.link(frame)
        target = as_pose(target)
        q0 = as_configuration(q0, len(self.joint_names))
        route = self.route(frame)
        if not route:
            raise NotSupported(f"{self.name}: frame {frame!r} has no joints to solve for")
        ik = self.ik_module
        if settings.orientation:
            objective = ik.objective(link, R=target[:3, :3].T.reshape(-1).tolist(), t=target[:3, 3].tolist())
            tol = min(settings.position_tol, settings.rotation_tol) / np.sqrt(3.0)
        else:
            objective = ik.objective(link, local=[0.0, 0.0, 0.0], world=target[:3, 3].tolist())
            tol = settings.position_tol / np.sqrt(3.0)
        active = [self._link_of[i] for i in route]
        self._set(q0)
        if method == "solve":
            solver = ik.solver(objective)
            solver.setMaxIters(int(settings.max_iter))
            solver.setTolerance(float(tol))
            solver.setActiveDofs(active)
            success = bool(solver.solve())
            iterations = int(solver.lastSolveIters())
            residual = float(np.max(np.abs(solver.getResidual())))
            message = (f"{'solved' if success else 'not solved'} in {iterations} iterations, "
                       f"residual ∞-norm {residual:.3g} (tol {tol:.3g})")
            how = "IKSolver.solve() once"
        else:
            self.klampt.set_random_seed(RESTART_SEED)
            success = bool(ik.solve_global(objective, iters=int(settings.max_iter), tol=float(tol),
                                           activeDofs=active, numRestarts=LIBRARY_RESTARTS, startRandom=False))
            iterations = 0
            message = f"solve_global: {'solved' if success else 'not solved'} (no iteration count reported)"
            how = (f"ik.solve_global numRestarts {LIBRARY_RESTARTS} (library default, multi-start), "
                   f"startRandom False, set_random_seed({RESTART_SEED}) per call")
        solution = self.q_map.gather(np.array(self.robot.getConfig(), dtype=float))
        q = q0.copy()
        q[route] = solution[route]
        task = "R, t objective" if settings.orientation else "point objective (link origin)"
        return IKOutcome(
            q=q, library_success=success, iterations=iterations, message=message,
            settings_used=(f"{how}, {task}, {tolerance_text(settings)} -> setTolerance {tol:.3g} (∞-norm, tol/√3), "
                           f"setMaxIters {settings.max_iter}, joint limits on (default), active DOFs = the route's "
                           f"{len(route)} joints (floating base fixed), no time limit in the library"),
        )
