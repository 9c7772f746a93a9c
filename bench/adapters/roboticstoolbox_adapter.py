"""The Robotics Toolbox for Python (`roboticstoolbox-python`) behind the suite's interface.

Library conventions handled here:
  * Model: URDF_read(path) of roboticstoolbox.models.URDF.URDFRobot, then
    Robot(elinks, name=...) — what Robot.URDF's deprecation message points to. The
    path is made absolute first: a relative one is resolved inside the Toolbox's
    own data package (rtbdata), not the working directory.
  * Frames: robot.ets(start=base, end=link), an elementary transform sequence
    from the base link to the frame, built once per frame; an unknown link is a
    ValueError from the Toolbox, re-raised naming the robot.
  * Joints: an ETS's joint variables are its joints in route order; their names
    come from the robot's links (link.jindex -> link's joint name), so q is
    matched by name. robot.ets() keeps robot-wide joint indices, which the C++
    IK misreads for any chain not starting at joint 0: each chain is a copy
    renumbered 0..n-1 (_renumbered).
  * FK: ets.fkine(q).A (4×4); Jacobian: ets.jacob0(q), rows [v; ω] in the base
    frame about the frame origin — the suite's convention as is.
  * Mass / COM: not offered on an ETS (capabilities.mass=False).
  * IK: the C++ solvers ets.ik_LM (method "sugihara" | "chan" | "wampler"),
    ets.ik_NR and ets.ik_GN, each with joint_limits=True (a search that ends
    outside the limits is rejected), ilimit = max_iter. "One start" methods use
    slimit=1 (one search from q0); lm_chan_restarts uses the library's default
    slimit=100 (later searches start from random configurations drawn by the
    C++ code, unseeded). Damping: each method's library default (k = 1 for all
    ik_LM methods, pinv=True with pinv_damping 0 for NR / GN), plus one labelled
    second setting, lm_sugihara_k1e-4 (Sugihara with k = 1e-4, inside the
    docstring's suggested 0.1 - 0.0001 for Sugihara; not the default).
  * Tolerance: its tol bounds E = ½ eᵀWe (e = [position error; rotation vector],
    W = diag(mask)), not ‖e‖. The profile asks ‖e_p‖ ≤ position_tol and
    ‖e_r‖ ≤ rotation_tol; E ≤ tol = ½ min(position_tol, rotation_tol)² is
    sufficient for both (each squared norm is at most 2E). Position-only
    settings: mask = (1, 1, 1, 0, 0, 0) and tol = ½ position_tol².
  * The C++ call runs to its own limits (no time limit inside it) and holds the
    GIL throughout, so the IK protocol's hang protection cannot abandon it; it
    is bounded by ilimit × slimit iterations. The solution object's counters read ilimit + 1
    and slimit + 1 when it gives up; the outcome reports them as returned.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .common import (as_configuration, as_pose, check_method, frame_list, import_reason, reference_joint_names,
                      require, scatter_columns, unknown_frame)
from .base import Adapter, Capabilities, IKOutcome, IKSettings, NotSupported

ONE_SEARCH, LIBRARY_SEARCHES = 1, 100  # slimit: one start / the library's default restarts
POSITION_MASK = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])

# method -> (ets solver, keyword arguments, slimit, label for settings_used)
IK_VARIANTS = {
    "lm_sugihara": ("ik_LM", {"method": "sugihara", "k": 1.0}, ONE_SEARCH, "k 1 (library default)"),
    "lm_sugihara_k1e-4": ("ik_LM", {"method": "sugihara", "k": 1e-4}, ONE_SEARCH,
                          "k 1e-4 (second setting, NOT the library default k 1)"),
    "lm_chan": ("ik_LM", {"method": "chan", "k": 1.0}, ONE_SEARCH, "k 1 (library default)"),
    "lm_wampler": ("ik_LM", {"method": "wampler", "k": 1.0}, ONE_SEARCH, "k 1 (library default)"),
    "nr": ("ik_NR", {"pinv": True, "pinv_damping": 0.0}, ONE_SEARCH, "pinv, pinv_damping 0 (library defaults)"),
    "gn": ("ik_GN", {"pinv": True, "pinv_damping": 0.0}, ONE_SEARCH, "pinv, pinv_damping 0 (library defaults)"),
    "lm_chan_restarts": ("ik_LM", {"method": "chan", "k": 1.0}, LIBRARY_SEARCHES,
                         "k 1 (library default), the library's random restarts (unseeded)"),
}


def library_tolerance(settings: IKSettings) -> float:
    """tol on E = ½ eᵀWe that guarantees the profile's tolerances (module docstring)."""
    if not settings.orientation:
        return 0.5 * settings.position_tol**2
    return 0.5 * min(settings.position_tol, settings.rotation_tol) ** 2


class RoboticsToolboxAdapter(Adapter):
    name = "roboticstoolbox"
    library = "roboticstoolbox-python"
    capabilities = Capabilities(batched=False, mass=False, ik_joint_limits=True)
    ik_methods = tuple(IK_VARIANTS)

    @classmethod
    def unavailable_reason(cls) -> str:
        return import_reason("roboticstoolbox", "roboticstoolbox-python")

    def __init__(self, spec):
        super().__init__(spec)
        rtb = self.rtb = require("roboticstoolbox", "roboticstoolbox-python")
        urdf_reader = require("roboticstoolbox.models.URDF.URDFRobot", "roboticstoolbox-python")
        self.joint_names = reference_joint_names(spec)
        path = Path(spec.urdf).resolve()
        try:
            elinks, robot_name, _ = urdf_reader.URDF_read(path)
        except urdf_reader.URDFError as exc:  # e.g. a package:// mesh its xacro pass cannot find
            raise ValueError(f"{self.name}: cannot read {path}: {exc}") from None
        self.robot = rtb.Robot(elinks, name=robot_name)
        _release_at_exit(rtb)
        self._joint_of = {link.jindex: link._joint_name for link in self.robot.links if link.isjoint}
        unknown = sorted(set(self._joint_of.values()) - set(self.joint_names))
        if unknown:
            raise ValueError(f"{self.name}: joints {unknown} are not in the reference model")
        self._chains: dict[str, tuple] = {}

    def chain(self, frame) -> tuple:
        """(ets, route joint names, their reference indices) from the base link to frame."""
        if not isinstance(frame, str):
            raise unknown_frame(self.name, frame, self.spec.name)
        if frame not in self._chains:
            try:
                robot_ets = self.robot.ets(start=self.spec.base_link, end=frame)
            except ValueError:
                raise unknown_frame(self.name, frame, self.spec.name) from None
            route = [self._joint_of[e.jindex] for e in robot_ets if e.isjoint]
            ets = self._renumbered(robot_ets)
            self._chains[frame] = (ets, route, np.array([self.joint_names.index(j) for j in route], dtype=int))
        return self._chains[frame]

    def _renumbered(self, ets):
        """A copy of ets whose joint variables are numbered 0..n-1 in route order.

        robot.ets() keeps the robot-wide indices (a second leg's joints are 6..11);
        fkine / jacob0 take the chain's own n angles either way, but the C++ ik_LM /
        ik_NR / ik_GN index q0 by those numbers and return garbage (NaN residuals).
        """
        elements = [copy.deepcopy(e) for e in ets]
        for i, e in enumerate(e for e in elements if e.isjoint):
            e.jindex = i
        return self.rtb.ETS(elements)

    # -- kinematics ---------------------------------------------------------------------
    def fk(self, q, frames: Sequence[str]) -> np.ndarray:
        q = as_configuration(q, len(self.joint_names))
        poses = []
        for frame in frame_list(frames):
            ets, _, index = self.chain(frame)
            joints = q[index] if index.size else []  # fkine rejects an empty array, takes []
            poses.append(np.array(ets.fkine(joints).A, dtype=float))
        return np.stack(poses)

    def jacobian(self, q, frame: str) -> np.ndarray:
        q = as_configuration(q, len(self.joint_names))
        ets, route, index = self.chain(frame)
        if not route:  # the base link, or a frame fixed to it
            return np.zeros((6, len(self.joint_names)))
        return scatter_columns(ets.jacob0(q[index]), route, self.joint_names)

    # -- IK: the C++ solvers ------------------------------------------------------------
    def ik(self, target, frame: str, q0, settings: IKSettings, method: str = "lm_chan") -> IKOutcome:
        check_method(self, method)
        ets, route, index = self.chain(frame)
        target = as_pose(target)
        q0 = as_configuration(q0, len(self.joint_names))
        if not route:
            raise NotSupported(f"{self.name}: frame {frame!r} has no joints to solve for")
        solver, options, searches, label = IK_VARIANTS[method]
        tol = library_tolerance(settings)
        mask = None if settings.orientation else POSITION_MASK
        solution = getattr(ets, solver)(target, q0=q0[index], ilimit=settings.max_iter, slimit=searches, tol=tol,
                                        mask=mask, joint_limits=True, **options)
        q = q0.copy()
        q[index] = np.asarray(solution.q, dtype=float)
        task = "pose" if settings.orientation else "position-only (mask 1 1 1 0 0 0)"
        return IKOutcome(
            q=q,
            library_success=bool(solution.success),
            iterations=int(solution.iterations),
            message=(f"{'converged' if solution.success else 'gave up'}: residual E {solution.residual:.3g} "
                     f"(tol {tol:.3g}), searches {solution.searches}"),
            settings_used=(
                f"ets.{solver} {options.get('method', '')} {label}, {task}, tol {tol:.3g} on E = ½eᵀWe "
                f"(from {settings.position_tol:g} m / {settings.rotation_tol:g} rad), ilimit {settings.max_iter}, "
                f"slimit {searches}, joint_limits=True, no time limit inside the C++ call"
            ).replace("  ", " "),
        )


_RELEASE_REGISTERED = []


def _release_at_exit(rtb) -> None:
    """Release the toolbox's robots before the interpreter exits: BaseRobot's methods get_path,
    _getlink, _get_limit_links and ets are functools.lru_cache'd on the class, so they keep every
    Robot (and its nanobind ET objects) alive to the end, and nanobind then prints "leaked
    instance/function ..." after the suite's last line. Clearing those caches at exit (atexit runs
    before the modules are torn down) lets the objects go first."""
    if _RELEASE_REGISTERED:
        return
    import atexit
    import gc

    def release():
        for cls in type(rtb.Robot).mro(rtb.Robot):
            for value in vars(cls).values():
                if callable(getattr(value, "cache_clear", None)):  # a functools.lru_cache
                    value.cache_clear()
        gc.collect()

    atexit.register(release)
    _RELEASE_REGISTERED.append(release)
