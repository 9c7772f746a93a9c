"""Robots by name or path: every robot goes through robots.discover.

    from robots import resolve_robot, get_robot_spec
    spec = resolve_robot("op3")                      # a registered robot (robots/<name>/robot.toml)
    spec = resolve_robot("path/to/my_robot.urdf")    # a user's file (.urdf or .xacro)
    spec = resolve_robot("talos")                    # a robot of the example-robot-data package
    get_robot_spec(spec.name) is spec                # any robot resolved before, by name

A registered robot is a folder of robots/ with a robot.toml (its description
file and the facts discovery should not guess). Regenerate the committed URDFs
from their xacro sources with
    python -c "import robots; robots.regenerate_urdfs()"
"""
from __future__ import annotations

import math
import tomllib
import xml.dom.minidom
from functools import lru_cache
from pathlib import Path

from .discover import DiscoveryError, discover
from .spec import RobotSpec

ROBOTS_DIR = Path(__file__).resolve().parent
EXAMPLE_ROBOT_DATA = ROBOTS_DIR / "example_robot_data.toml"
DEFAULT_ROBOTS = ROBOTS_DIR / "default_robots.toml"
DESCRIPTION_SUFFIXES = (".urdf", ".xacro")

_RESOLVED: dict[str, RobotSpec] = {}  # every spec resolved in this process, by name


def robot_names() -> tuple[str, ...]:
    """Names of the registered robots (folders of robots/ with a robot.toml), sorted."""
    return tuple(sorted(p.parent.name for p in ROBOTS_DIR.glob("*/robot.toml")))


def default_robots() -> tuple[str, ...]:
    """The robots a run measures when none is asked for (robots/default_robots.toml)."""
    with DEFAULT_ROBOTS.open("rb") as f:
        return tuple(tomllib.load(f)["robots"])


@lru_cache(maxsize=None)
def _example_robot_data_table() -> dict[str, str]:
    """robots/example_robot_data.toml: name -> path in the package's robots/ folder."""
    with EXAMPLE_ROBOT_DATA.open("rb") as f:
        return dict(tomllib.load(f)["robots"])


def example_robot_data_names() -> tuple[str, ...]:
    """Names accepted for robots of the example-robot-data package (listed in its table)."""
    return tuple(sorted(_example_robot_data_table()))


def example_robot_data_dir() -> Path | None:
    """The robots/ folder of the installed example-robot-data package, or None."""
    from importlib.metadata import PackageNotFoundError, distribution

    try:
        dist = distribution("example-robot-data")
    except PackageNotFoundError:
        return None
    marker = next((f for f in dist.files or () if "share/example-robot-data/robots/" in str(f)), None)
    if marker is None:
        return None
    path = Path(str(dist.locate_file(marker)))
    while path.name != "robots":
        path = path.parent
    return path


def _example_robot_data_file(name: str) -> Path | None:
    """The URDF of example-robot-data robot `name`, or None when it is not one."""
    table = _example_robot_data_table()
    root = example_robot_data_dir()
    if root is None:
        if name in table:
            raise ValueError(f"robot {name!r} comes from the example-robot-data package, which is not installed "
                             "(pip install example-robot-data)")
        return None
    if name in table:
        return root / table[name]
    for folder in (root / f"{name}_description", root / f"{name}_data"):
        files = sorted(folder.rglob("*.urdf")) if folder.is_dir() else []
        if len(files) == 1:
            return files[0]
        if files:
            raise ValueError(f"example-robot-data package {folder.name} has {len(files)} URDFs; pass one as a "
                             f"path: {', '.join(str(f) for f in files)}")
    return None


def _registered(name: str, base=None, feet=None) -> RobotSpec:
    folder = ROBOTS_DIR / name
    with (folder / "robot.toml").open("rb") as f:
        entry = tomllib.load(f)
    bend = entry.get("nominal_bend")
    if "nominal_bend_deg" in entry:
        bend = math.radians(entry["nominal_bend_deg"])
    xacro = folder / entry["xacro"] if entry.get("xacro") else None
    return discover(folder / entry["urdf"], name=name, description=entry.get("description", ""), base=base,
                    feet=feet, nominal_bend=bend, nominal_posture=entry.get("nominal_posture"), xacro=xacro)


def resolve_robot(robot: str | Path, base: str | None = None, feet: tuple[str, str] | None = None) -> RobotSpec:
    """The RobotSpec of a registered name, a .urdf/.xacro path or an example-robot-data name.

    base and feet override discovery (see robots.discover). ValueError (a
    DiscoveryError for an ambiguous robot) names the problem and what settles it.
    """
    text = str(robot)
    if text in robot_names():
        spec = _registered(text, base, feet)
    elif Path(text).suffix in DESCRIPTION_SUFFIXES or Path(text).is_file():  # a folder of that name is no robot file
        path = Path(text)
        if not path.is_file():
            raise ValueError(f"robot file {text!r} does not exist")
        spec = discover(path, base=base, feet=feet)
        if spec.name in robot_names():
            raise ValueError(f"robot file {text!r}: its name {spec.name!r} is a registered robot's; rename the file")
    elif (path := _example_robot_data_file(text)) is not None:
        spec = discover(path, name=text, description=f"example-robot-data {text} ({path.name})", base=base,
                        feet=feet)
    else:
        raise ValueError(f"unknown robot {text!r}: not a registered robot ({', '.join(robot_names())}), "
                         f"not an example-robot-data robot ({', '.join(example_robot_data_names())}) "
                         "and not a .urdf/.xacro file")
    known = _RESOLVED.get(spec.name)
    if known is not None and known.source != spec.source:
        raise ValueError(f"two robots are named {spec.name!r}: {known.source} and {spec.source}; rename one file")
    _RESOLVED[spec.name] = spec
    return spec


def register(spec: RobotSpec) -> RobotSpec:
    """Make a spec built elsewhere (e.g. from a results file's metadata) known by its name."""
    _RESOLVED[spec.name] = spec
    return spec


def get_robot_spec(name: str) -> RobotSpec:
    """The spec of a robot resolved before in this process, or of a registered or
    example-robot-data robot by name; ValueError naming the known robots otherwise."""
    if isinstance(name, RobotSpec):
        return name
    if name in _RESOLVED:
        return _RESOLVED[name]
    if not isinstance(name, str) or Path(name).suffix in DESCRIPTION_SUFFIXES:
        raise ValueError(f"unknown robot {name!r}; known robots: {', '.join(robot_names())}")
    return resolve_robot(name)


def expand_xacro(path: str | Path) -> str:
    """Expand a xacro file to URDF text (includes resolve relative to the file).

    xacro's own banner (which names the absolute input path) is replaced by a
    short header naming the source relative to robots/.
    """
    import xacro  # imported here: only needed to (re)generate URDFs

    path = Path(path).resolve()
    doc = xacro.process_file(str(path))
    banner = list(doc.childNodes[:4])  # xacro prepends four comment lines
    if all(n.nodeType == n.COMMENT_NODE for n in banner) and "autogenerated by xacro" in banner[1].data:
        for node in banner:
            doc.removeChild(node)
    try:
        source = "robots/" + path.relative_to(ROBOTS_DIR).as_posix()
    except ValueError:
        source = path.name
    header = xml.dom.minidom.Comment(
        f" GENERATED from {source} by robots.registry.expand_xacro: do not edit by hand. "
        'Regenerate: python -c "import robots; robots.regenerate_urdfs()" ')
    doc.insertBefore(header, doc.firstChild)
    return doc.toprettyxml(indent="  ")


def regenerate_urdfs() -> list[Path]:
    """Rewrite every registered URDF that has a xacro source; returns the paths written."""
    written = []
    for name in robot_names():
        spec = get_robot_spec(name)
        if spec.xacro is not None:
            spec.source.write_text(expand_xacro(spec.xacro), encoding="utf-8")
            written.append(spec.source)
    return written


__all__ = ["DiscoveryError", "ROBOTS_DIR", "RobotSpec", "default_robots", "example_robot_data_names", "expand_xacro",
           "get_robot_spec", "register", "regenerate_urdfs", "resolve_robot", "robot_names"]
