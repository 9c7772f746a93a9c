"""URDF (and XACRO) loader that builds the lecture's link tree.

Every link holds the joint nearer the trunk; links are connected by
parent / sibling / child indices with -1 for none (the connecting rule).
Any error in the description raises URDFError naming the file and element.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .errors import URDFError
from .link import MOVABLE_JOINT_TYPES, LinkData
from .rotation import rpy_to_matrix

SUPPORTED_JOINT_TYPES = MOVABLE_JOINT_TYPES + ("fixed",)
UNSUPPORTED_JOINT_TYPES = ("floating", "planar")


def read_description(path: str | Path) -> str:
    """The URDF text of a .urdf file, or of a .xacro file expanded by xacro."""
    path = Path(path)
    if not path.is_file():
        raise URDFError(f"{path}: no such robot description file")
    if path.suffix == ".xacro":
        try:
            import xacro
        except ImportError as exc:  # pragma: no cover - xacro is a dependency
            raise URDFError(f"{path}: the 'xacro' package is needed for .xacro files") from exc
        try:
            return xacro.process_file(str(path)).toxml()
        except BaseException as exc:  # xacro raises assorted errors, even SystemExit
            if isinstance(exc, KeyboardInterrupt):
                raise
            raise URDFError(f"{path}: xacro expansion failed: {exc}") from None
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise URDFError(f"{path}: cannot read file: {exc}") from None


def parse_robot_xml(text: str, source: str) -> ET.Element:
    """The <robot> element of URDF text; URDFError naming source for malformed XML or another root."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise URDFError(f"{source}: malformed XML: {exc}") from None
    if root.tag != "robot":
        raise URDFError(f"{source}: root element is <{root.tag}>, expected <robot>")
    return root


class _Parser:
    """Turns URDF text into an ordered list of LinkData (tree order)."""

    def __init__(self, text: str, source: str):
        self.source = source
        self.root = parse_robot_xml(text, source)
        self.robot_name = self.root.get("name", "")

    # -- attribute helpers ------------------------------------------------------------
    def _fail(self, where: str, what: str) -> URDFError:
        return URDFError(f"{self.source}: {where}: {what}")

    def _vector(self, elem, attr: str, where: str, default: tuple) -> np.ndarray:
        if elem is None or elem.get(attr) is None:
            return np.array(default, dtype=float)
        text = elem.get(attr)
        try:
            values = [float(v) for v in text.split()]
        except ValueError:
            raise self._fail(where, f"<{elem.tag} {attr}=\"{text}\"> is not numeric") from None
        if len(values) != len(default):
            raise self._fail(
                where, f"<{elem.tag} {attr}=\"{text}\"> needs {len(default)} numbers"
            )
        if not all(math.isfinite(v) for v in values):
            raise self._fail(where, f"<{elem.tag} {attr}=\"{text}\"> is not finite")
        return np.array(values, dtype=float)

    def _scalar(self, elem, attr: str, where: str, default: float) -> float:
        return float(self._vector(elem, attr, where, (default,))[0])

    def _name(self, elem, kind: str) -> str:
        name = elem.get("name")
        if not name:
            raise URDFError(f"{self.source}: a <{kind}> element has no name")
        return name

    # -- elements ---------------------------------------------------------------------
    def _link(self, elem) -> LinkData:
        name = self._name(elem, "link")
        where = f"link '{name}'"
        link = LinkData(name=name)
        inertial = elem.find("inertial")
        if inertial is not None:
            origin = inertial.find("origin")
            link.c = self._vector(origin, "xyz", where, (0.0, 0.0, 0.0))
            R = rpy_to_matrix(self._vector(origin, "rpy", where, (0.0, 0.0, 0.0)))
            link.mass = self._scalar(inertial.find("mass"), "value", where, 0.0)
            if link.mass < 0:
                raise self._fail(where, f"negative mass {link.mass}")
            inertia = inertial.find("inertia")
            keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
            ixx, ixy, ixz, iyy, iyz, izz = (self._scalar(inertia, k, where, 0.0) for k in keys)
            I_c = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
            link.inertia = R @ I_c @ R.T
        return link

    def _joint(self, elem, links: dict[str, LinkData]) -> tuple[str, str]:
        name = self._name(elem, "joint")
        where = f"joint '{name}'"
        jtype = elem.get("type")
        if jtype in UNSUPPORTED_JOINT_TYPES:
            raise self._fail(where, f"type '{jtype}' is not supported")
        if jtype not in SUPPORTED_JOINT_TYPES:
            raise self._fail(where, f"unknown joint type '{jtype}'")
        ends = []
        for tag in ("parent", "child"):
            sub = elem.find(tag)
            link_name = sub.get("link") if sub is not None else None
            if not link_name:
                raise self._fail(where, f"has no <{tag} link=...>")
            if link_name not in links:
                raise self._fail(where, f"{tag} link '{link_name}' does not exist")
            ends.append(link_name)
        parent, child = ends
        link = links[child]
        if link.joint_name is not None:
            raise self._fail(
                where, f"link '{child}' is already the child of joint '{link.joint_name}'"
            )
        origin = elem.find("origin")
        link.joint_name = name
        link.joint_type = jtype
        link.b = self._vector(origin, "xyz", where, (0.0, 0.0, 0.0))
        link.R_origin = rpy_to_matrix(self._vector(origin, "rpy", where, (0.0, 0.0, 0.0)))
        if jtype != "fixed":
            axis = self._vector(elem.find("axis"), "xyz", where, (1.0, 0.0, 0.0))
            norm = np.linalg.norm(axis)
            if norm < 1e-12:
                raise self._fail(where, "axis is zero")
            link.a = axis / norm
        if jtype in ("revolute", "prismatic"):
            limit = elem.find("limit")
            if limit is not None:  # URDF requires it; without one the joint is unbounded
                link.q_min = self._scalar(limit, "lower", where, 0.0)
                link.q_max = self._scalar(limit, "upper", where, 0.0)
                if link.q_min > link.q_max:
                    raise self._fail(
                        where, f"lower limit {link.q_min} is above upper limit {link.q_max}"
                    )
        return parent, child

    def links(self) -> list[LinkData]:
        by_name: dict[str, LinkData] = {}
        for elem in self.root.findall("link"):
            link = self._link(elem)
            if link.name in by_name:
                raise self._fail(f"link '{link.name}'", "duplicate link name")
            by_name[link.name] = link
        if not by_name:
            raise URDFError(f"{self.source}: the robot has no <link>")

        children: dict[str, list[str]] = {name: [] for name in by_name}
        joint_names: set[str] = set()
        for elem in self.root.findall("joint"):
            name = self._name(elem, "joint")
            if name in joint_names:
                raise self._fail(f"joint '{name}'", "duplicate joint name")
            joint_names.add(name)
            parent, child = self._joint(elem, by_name)
            children[parent].append(child)

        roots = [name for name, link in by_name.items() if link.joint_name is None]
        if not roots:
            raise URDFError(f"{self.source}: no root link: the joints form a cycle")
        if len(roots) > 1:
            raise URDFError(f"{self.source}: more than one root link: {', '.join(roots)}")
        return _order_tree(roots[0], by_name, children, self.source)


def _order_tree(root: str, by_name, children, source: str) -> list[LinkData]:
    """Depth-first order from the root, then the parent/sibling/child indices."""
    order: list[str] = []
    stack = [root]
    while stack:
        name = stack.pop()
        order.append(name)
        stack.extend(reversed(children[name]))
    unreached = sorted(set(by_name) - set(order))
    if unreached:
        raise URDFError(
            f"{source}: links {', '.join(unreached)} form a cycle (not reachable from root "
            f"'{root}')"
        )
    index = {name: i for i, name in enumerate(order)}
    links = [by_name[name] for name in order]
    for name in order:
        kids = [index[k] for k in children[name]]
        if kids:
            links[index[name]].child = kids[0]
        for i, k in enumerate(kids):
            links[k].parent = index[name]
            links[k].sibling = kids[i + 1] if i + 1 < len(kids) else -1
    return links


def parse_urdf(text: str, source: str = "<string>") -> tuple[str, list[LinkData]]:
    """Robot name and links in tree order (index 0 is the root) from URDF text."""
    parser = _Parser(text, source)
    return parser.robot_name, parser.links()
