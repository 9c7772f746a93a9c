"""The one interface every library adapter implements.

Callers see one convention (README.md, Conventions): SI units, float64, the
root link's frame as world, 4×4 poses, 6×n Jacobians with rows [v; ω] about
the frame origin in world axes, joints ordered as the reference robot's
joint_names (matched by name inside each adapter, never by position).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


class AdapterUnavailable(RuntimeError):
    """The adapter cannot run here (library not installed, no GPU, ...).

    str(exc) is what the results tables print, e.g. "not run: no GPU".
    """


class NotSupported(NotImplementedError):
    """An operation the library does not offer; the tables say "not supported"."""


@dataclass(frozen=True)
class Capabilities:
    """What an adapter can do; a missing operation is a table cell, not an error."""

    fk: bool = True
    jacobian: bool = True
    batched: bool = False  # native batch over configurations (else a Python loop)
    gpu: bool = False
    autodiff: bool = False
    ik: bool = True
    ik_joint_limits: bool = False  # does its IK respect joint limits
    mass: bool = False  # total mass and centre of mass


@dataclass(frozen=True)
class IKSettings:
    """Stopping rule handed to every IK; a library that cannot honour a field
    records what it used instead in IKOutcome.settings_used."""

    position_tol: float = 1e-10  # metres
    rotation_tol: float = 1e-10  # radians
    max_iter: int = 100
    time_limit: float = 1.0  # seconds per solve
    # False for a leg of fewer than 6 joints: the target is the frame's position only,
    # the rotation is neither a task nor checked (rotation_tol is then unused)
    orientation: bool = True
    # a multi-start method's random restarts: numpy's default_rng((seed, target_index))
    seed: int = 0
    target_index: int = 0


@dataclass(frozen=True)
class IKOutcome:
    """Raw answer of a library's IK; the protocol judges it independently."""

    q: np.ndarray  # full configuration, reference joint order (NaN allowed)
    library_success: bool  # the library's own flag
    iterations: int
    message: str = ""
    settings_used: str = ""  # e.g. "tol 1e-3 m (library default)"


class Adapter(ABC):
    """A library loaded with one robot.

    Subclasses set name, library and capabilities, load the robot in
    __init__ (raising AdapterUnavailable when they cannot) and implement
    fk / jacobian (and ik, fk_batch, jacobian_batch, mass where capable).
    """

    name: str = ""  # row label, e.g. "pinocchio"
    library: str = ""  # distribution name, e.g. "pin"
    capabilities: Capabilities = Capabilities()
    ik_methods: tuple[str, ...] = ()  # e.g. ("clik",); the reference has several
    # methods whose ik_batch is a native batch solver (not the loop below): the IK
    # protocol hands those all targets of a frame in one call
    ik_batch_methods: tuple[str, ...] = ()
    # methods that restart from random starts after a failure (multi-start, not one-start): the tables say so
    multi_start_methods: tuple[str, ...] = ()
    # why ik_methods is empty for this robot (the IK tables' status), when it is
    ik_unsupported: str = "not supported: no IK"
    step_methods: tuple[str, ...] = ()  # methods of ik_step (one differential step per control tick)

    def __init__(self, spec):
        self.spec = spec
        self.joint_names: list[str] = []

    @classmethod
    def unavailable_reason(cls) -> str:
        """Why this adapter cannot run here ("" if it can), without loading a robot.

        Same text as the AdapterUnavailable that __init__ would raise, e.g.
        "not installed: pin" or "not run: no GPU".
        """
        return ""

    @property
    def version(self) -> str:
        from importlib.metadata import PackageNotFoundError, version

        try:
            return version(self.library)
        except PackageNotFoundError:
            return "not installed"

    @abstractmethod
    def fk(self, q: np.ndarray, frames: Sequence[str]) -> np.ndarray:
        """Poses (len(frames), 4, 4) of the frames at configuration q."""

    @abstractmethod
    def jacobian(self, q: np.ndarray, frame: str) -> np.ndarray:
        """6 × len(joint_names) Jacobian of frame (zero columns off its route)."""

    def fk_batch(self, Q: np.ndarray, frames: Sequence[str]) -> np.ndarray:
        """(N, len(frames), 4, 4); a Python loop unless the library batches."""
        return np.stack([self.fk(q, frames) for q in np.asarray(Q)])

    def jacobian_batch(self, Q: np.ndarray, frame: str) -> np.ndarray:
        """(N, 6, len(joint_names)); a Python loop unless the library batches."""
        return np.stack([self.jacobian(q, frame) for q in np.asarray(Q)])

    def ik(
        self, target: np.ndarray, frame: str, q0: np.ndarray, settings: IKSettings, method: str
    ) -> IKOutcome:
        """Solve for frame's pose = target (4×4, root frame) from q0 with one of ik_methods."""
        raise NotSupported(f"{self.name}: IK not supported")

    def ik_batch(
        self, targets: np.ndarray, frame: str, q0: np.ndarray, settings: IKSettings, method: str
    ) -> list[IKOutcome]:
        """One IKOutcome per target (N, 4, 4); q0 is one start (n,) or one per target (N, n).

        A Python loop over ik unless the library solves batches natively.
        """
        targets = np.asarray(targets, dtype=float)
        starts = np.broadcast_to(np.asarray(q0, dtype=float), (len(targets), len(self.joint_names)))
        return [self.ik(T, frame, q, settings, method) for T, q in zip(targets, starts)]

    def total_mass(self) -> float:
        raise NotSupported(f"{self.name}: total mass not supported")

    def center_of_mass(self, q: np.ndarray) -> np.ndarray:
        raise NotSupported(f"{self.name}: centre of mass not supported")

    def ik_step(self, target: np.ndarray, frame: str, q: np.ndarray, dt: float, method: str,
                orientation: bool = True) -> IKOutcome:
        """One differential IK step of duration dt from q toward target (4×4, root frame), with
        the library's velocity limits where it has them: the control-loop use of pink, mink and
        PlaCo (the tracking step). orientation False: position-only task."""
        raise NotSupported(f"{self.name}: no one-step IK API")
