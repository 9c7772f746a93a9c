"""A clean, mesh-free copy of a robot description that every library can load.

Descriptions found in the wild carry meshes behind package:// paths that do not
resolve here, simulator tags, a floating root joint or a dummy root link,
continuous joints and mimic joints. `clean_description` keeps the kinematic
tree and the inertias and changes only what a library could trip over; each
change is returned as a note, so the run can say what it did:

- <visual>, <collision> and every top-level element but <link>/<joint> are dropped;
- a floating (or planar) root joint is removed with its parent link: the base is
  then the first real body;
- a dummy root (no mass, one fixed child) is removed, repeatedly;
- with `base`, everything above that link is removed (only fixed or floating
  joints may lie between it and the root);
- continuous joints become revolute joints limited to [-pi, pi];
- mimic joints are frozen: a fixed joint at the angle (or offset) they have when
  their leader is at 0, that is `offset`.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from reference_impl.errors import URDFError
from reference_impl.rotation import rodrigues, rpy_to_matrix
from reference_impl.urdf import parse_robot_xml

KEPT_ELEMENTS = ("link", "joint")
ROOT_JOINT_TYPES = ("floating", "planar")


class CleanDescription:
    """The cleaned XML tree and what was changed (notes, frozen mimic joints)."""

    def __init__(self, text: str, source: str, base: str | None = None):
        self.source = source
        self.root = parse_robot_xml(text, source)
        self.notes: list[str] = []
        self.mimic_frozen: list[str] = []
        self._drop_geometry_and_extras()
        self._remove_root_joint()
        self._remove_dummy_roots()
        if base is not None:
            self._cut_above(base)
        self._continuous_to_revolute()
        self._freeze_mimic_joints()

    # -- tree helpers -------------------------------------------------------------------
    def _joints(self):
        return self.root.findall("joint")

    def _links(self) -> dict[str, ET.Element]:
        return {link.get("name"): link for link in self.root.findall("link")}

    def _parent_joint(self, link: str):
        return next((j for j in self._joints() if j.find("child") is not None
                     and j.find("child").get("link") == link), None)

    def _child_joints(self, link: str):
        return [j for j in self._joints() if j.find("parent") is not None and j.find("parent").get("link") == link]

    def root_link(self) -> str:
        roots = [name for name in self._links() if self._parent_joint(name) is None]
        if len(roots) != 1:
            raise URDFError(f"{self.source}: expected one root link, found {', '.join(roots) or 'none'}")
        return roots[0]

    def _remove_link(self, name: str) -> None:
        self.root.remove(self._links()[name])

    # -- the changes ----------------------------------------------------------------------
    def _drop_geometry_and_extras(self) -> None:
        meshes = 0
        for link in self.root.findall("link"):
            for tag in ("visual", "collision"):
                for elem in link.findall(tag):
                    meshes += len(elem.findall(".//mesh"))
                    link.remove(elem)
        extras = [e for e in self.root if e.tag not in KEPT_ELEMENTS]
        for elem in extras:
            self.root.remove(elem)
        if meshes:
            self.notes.append(f"dropped visual/collision geometry ({meshes} mesh references)")
        if extras:
            tags = sorted({e.tag for e in extras})
            self.notes.append(f"dropped {len(extras)} non-kinematic elements ({', '.join(tags)})")

    def _remove_root_joint(self) -> None:
        for joint in self._joints():
            if joint.get("type") not in ROOT_JOINT_TYPES:
                continue
            parent, child = joint.find("parent").get("link"), joint.find("child").get("link")
            if self._parent_joint(parent) is not None or len(self._child_joints(parent)) != 1:
                raise URDFError(f"{self.source}: joint '{joint.get('name')}': a {joint.get('type')} joint "
                                "is supported only as the root joint (between the root link and the base)")
            self.root.remove(joint)
            self._remove_link(parent)
            self.notes.append(f"removed {joint.get('type')} root joint '{joint.get('name')}' and link "
                              f"'{parent}': the base is '{child}'")

    def _remove_dummy_roots(self) -> None:
        while True:
            root = self.root_link()
            link = self._links()[root]
            mass = link.find("inertial/mass")
            massless = mass is None or float(mass.get("value", "0")) == 0.0
            children = self._child_joints(root)
            if not (massless and len(children) == 1 and children[0].get("type") == "fixed"):
                return
            child = children[0].find("child").get("link")
            self._reroot(children[0])
            self.notes.append(f"removed massless root link '{root}' (one fixed joint): the base is '{child}'")

    def _reroot(self, joint) -> None:
        """Remove the root and the fixed joint under it; the joint's child becomes the root.

        The old root's frame differs from the child's by the joint origin: the child's
        frame becomes world, so nothing below it changes.
        """
        parent = joint.find("parent").get("link")
        self.root.remove(joint)
        self._remove_link(parent)

    def _cut_above(self, base: str) -> None:
        links = self._links()
        if base not in links:
            raise URDFError(f"{self.source}: --base {base!r} is not a link; links: {', '.join(sorted(links))}")
        chain, name = [], base
        while (joint := self._parent_joint(name)) is not None:
            if joint.get("type") != "fixed":
                raise URDFError(f"{self.source}: --base {base!r} lies below the movable joint "
                                f"'{joint.get('name')}': re-rooting a tree at a moving link is not supported")
            chain.append(joint)
            name = joint.find("parent").get("link")
        if not chain:
            return
        keep = self._subtree(base)
        dropped = sorted(set(self._links()) - keep)
        for joint in self._joints():
            if joint.find("child").get("link") not in keep or joint.find("child").get("link") == base:
                self.root.remove(joint)
        for link in dropped:
            self._remove_link(link)
        self.notes.append(f"base '{base}' given: removed the {len(dropped)} links not below it ({', '.join(dropped)})")

    def _subtree(self, top: str) -> set[str]:
        found, stack = set(), [top]
        while stack:
            name = stack.pop()
            found.add(name)
            stack += [j.find("child").get("link") for j in self._child_joints(name)]
        return found

    def _continuous_to_revolute(self) -> None:
        names = []
        for joint in self._joints():
            if joint.get("type") == "continuous":
                joint.set("type", "revolute")
                limit = joint.find("limit")
                if limit is None:
                    limit = ET.SubElement(joint, "limit", effort="0", velocity="0")
                limit.set("lower", repr(-math.pi))
                limit.set("upper", repr(math.pi))
                names.append(joint.get("name"))
        if names:
            self.notes.append(f"continuous joints as revolute in [-pi, pi]: {', '.join(names)}")

    def _freeze_mimic_joints(self) -> None:
        for joint in self._joints():
            mimic = joint.find("mimic")
            if mimic is None:
                continue
            name = joint.get("name")
            value = float(mimic.get("offset", "0"))
            origin = joint.find("origin")
            if origin is None:
                origin = ET.SubElement(joint, "origin")
            axis_elem = joint.find("axis")
            axis = np.array([float(v) for v in (axis_elem.get("xyz") if axis_elem is not None else "1 0 0").split()])
            axis = axis / np.linalg.norm(axis)
            xyz = np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])
            R = rpy_to_matrix(np.array([float(v) for v in origin.get("rpy", "0 0 0").split()]))
            if joint.get("type") == "prismatic":
                xyz = xyz + R @ axis * value
            else:
                R = R @ rodrigues(axis, value)
            origin.set("xyz", " ".join(repr(float(v)) for v in xyz))
            origin.set("rpy", " ".join(repr(float(v)) for v in matrix_to_rpy(R)))
            for tag in ("mimic", "axis", "limit", "dynamics", "safety_controller", "calibration"):
                for elem in joint.findall(tag):
                    joint.remove(elem)
            joint.set("type", "fixed")
            self.mimic_frozen.append(name)
        if self.mimic_frozen:
            self.notes.append(f"{len(self.mimic_frozen)} mimic joint(s) frozen as fixed at their offset (leader at 0): "
                              + ", ".join(self.mimic_frozen))

    def text(self) -> str:
        ET.indent(self.root, space="  ")
        return ET.tostring(self.root, encoding="unicode") + "\n"


def matrix_to_rpy(R: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw (R = Rz(y) Ry(p) Rx(r)) of a rotation matrix."""
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if math.cos(pitch) > 1e-12:
        return np.array([math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])])
    return np.array([math.atan2(-R[1, 2], R[1, 1]), pitch, 0.0])  # gimbal lock: roll absorbs yaw
