"""Tests of robots/: the registry, the URDF files, and the OP3 facts against upstream."""
from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from robots import expand_xacro, get_robot_spec, robot_names
from robots.spec import ROLES

SPECS = [get_robot_spec(n) for n in robot_names()]
SPEC_IDS = [s.name for s in SPECS]
OP3 = get_robot_spec("op3")
UPSTREAM_URDF = Path(__file__).resolve().parents[3] / "shared" / "reference" / "robotis_op3.urdf"


# --- a small URDF reader (xml.etree only) ----------------------------------------------

def _vec(elt, attr, default):
    if elt is None or elt.get(attr) is None:
        return tuple(default)
    return tuple(float(v) for v in elt.get(attr).split())


def parse_urdf(source: str | Path) -> dict:
    """{'links': {name: inertial or None}, 'joints': {name: {...}}} with floats parsed."""
    text = Path(source).read_text() if isinstance(source, Path) else source
    root = ET.fromstring(text)
    links = {}
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            links[link.get("name")] = None
            continue
        origin, inertia = inertial.find("origin"), inertial.find("inertia")
        links[link.get("name")] = {
            "xyz": _vec(origin, "xyz", (0, 0, 0)),
            "rpy": _vec(origin, "rpy", (0, 0, 0)),
            "mass": float(inertial.find("mass").get("value")),
            "inertia": tuple(float(inertia.get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")),
        }
    joints = {}
    for joint in root.findall("joint"):
        limit = joint.find("limit")
        joints[joint.get("name")] = {
            "type": joint.get("type"),
            "parent": joint.find("parent").get("link"),
            "child": joint.find("child").get("link"),
            "xyz": _vec(joint.find("origin"), "xyz", (0, 0, 0)),
            "rpy": _vec(joint.find("origin"), "rpy", (0, 0, 0)),
            "axis": _vec(joint.find("axis"), "xyz", (1, 0, 0)),
            "limit": None if limit is None else {
                k: float(limit.get(k)) for k in ("lower", "upper", "effort", "velocity")},
        }
    return {"links": links, "joints": joints}


def assert_same(a, b, where=""):
    """Recursive equality with floats compared to 1e-15."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), where
        for k in a:
            assert_same(a[k], b[k], f"{where}/{k}")
    elif isinstance(a, tuple):
        assert len(a) == len(b), where
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-15, err_msg=where)
    elif isinstance(a, float):
        assert a == pytest.approx(b, rel=0, abs=1e-15), where
    else:
        assert a == b, where


# --- registry ------------------------------------------------------------------------------

def test_robot_names():
    """The registry lists op3 and the textbook biped, in sorted order."""
    names = robot_names()
    assert {"op3", "textbook_biped"} <= set(names) and list(names) == sorted(names)


def test_unknown_robot_lists_known_names():
    """Asking for an unknown robot raises a ValueError that lists every known name."""
    with pytest.raises(ValueError) as err:
        get_robot_spec("atlas")
    for name in robot_names():
        assert name in str(err.value)


def test_spec_is_read_only():
    """A RobotSpec is frozen and its nominal posture cannot be modified."""
    with pytest.raises(dataclasses.FrozenInstanceError):
        OP3.name = "other"
    with pytest.raises(TypeError):
        OP3.nominal_posture["l_knee"] = 0.0


def test_op3_spec_fields():
    """The OP3 spec names its base, files, feet and leg joints by role, right leg's joints first."""
    assert OP3.name == "op3" and OP3.base_link == "body_link"
    assert OP3.urdf.name == "op3_legs.urdf" and OP3.xacro.name == "op3_legs.urdf.xacro"
    assert dict(OP3.feet) == {"left": "l_leg_end", "right": "r_leg_end"}
    assert OP3.leg_joints["left"] == tuple(f"l_{j}" for j in ROLES)
    assert dict(OP3.leg_roles["left"]) == {role: f"l_{role}" for role in ROLES}
    assert OP3.joint_names == OP3.leg_joints["right"] + OP3.leg_joints["left"]


# --- files, frames, joints -----------------------------------------------------------------

@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
def test_files_exist_and_name_the_urdf_frames(spec):
    """Each URDF's only root is the base, and each leg is a revolute chain ending in a fixed, massless foot."""
    assert spec.urdf.is_file()
    assert spec.xacro is None or spec.xacro.is_file()
    urdf = parse_urdf(spec.urdf)
    children = {j["child"] for j in urdf["joints"].values()}
    assert [l for l in urdf["links"] if l not in children] == [spec.base_link]
    for side in ("left", "right"):
        # the leg is one chain base -> hip_yaw -> ... -> ank_roll -> (fixed) -> foot
        link = spec.base_link
        for name in spec.leg_joints[side]:
            joint = urdf["joints"][name]
            assert joint["type"] == "revolute" and joint["parent"] == link
            link = joint["child"]
        foot = [j for j in urdf["joints"].values() if j["parent"] == link]
        assert len(foot) == 1 and foot[0]["type"] == "fixed"
        assert foot[0]["child"] == spec.feet[side] and urdf["links"][spec.feet[side]] is None


@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
def test_urdf_has_no_meshes_or_simulator_tags(spec):
    """Committed URDFs carry no visual, collision, mesh, gazebo or transmission elements."""
    root = ET.parse(spec.urdf).getroot()
    for tag in ("visual", "collision", "mesh", "gazebo", "transmission"):
        assert root.find(f".//{tag}") is None, tag


@pytest.mark.parametrize("spec", [s for s in SPECS if s.xacro], ids=[s.name for s in SPECS if s.xacro])
def test_committed_urdf_matches_its_xacro(spec, tmp_path, monkeypatch):
    """Expanding each xacro from any working directory gives exactly the committed, GENERATED URDF."""
    monkeypatch.chdir(tmp_path)  # includes must resolve relative to the xacro, not the cwd
    text = expand_xacro(spec.xacro)
    assert "GENERATED" in text and str(spec.xacro.parent) not in text
    assert_same(parse_urdf(text), parse_urdf(spec.urdf))


@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
def test_nominal_posture_within_limits(spec):
    """Each robot's nominal posture sets every joint, strictly inside its limits."""
    joints = parse_urdf(spec.urdf)["joints"]
    assert set(spec.nominal_posture) == set(spec.joint_names)
    for name, q in spec.nominal_posture.items():
        lim = joints[name]["limit"]
        assert lim["lower"] < q < lim["upper"], name


def test_op3_limits_are_the_cpp_limits():
    """OP3's joint limits are those of ROBOTIS's C++ kinematics, the knees' asymmetric ranges included."""
    pi = math.pi
    expected = {"hip_yaw": (-0.45 * pi, 0.45 * pi), "hip_roll": (-0.3 * pi, 0.3 * pi),
                "hip_pitch": (-0.4 * pi, 0.4 * pi), "ank_pitch": (-0.45 * pi, 0.45 * pi),
                "ank_roll": (-0.45 * pi, 0.45 * pi)}
    joints = parse_urdf(OP3.urdf)["joints"]
    for side in "lr":
        for suffix, (lo, hi) in expected.items():
            lim = joints[f"{side}_{suffix}"]["limit"]
            assert (lim["lower"], lim["upper"]) == (pytest.approx(lo, abs=1e-15), pytest.approx(hi, abs=1e-15))
    assert joints["l_knee"]["limit"]["lower"] == pytest.approx(-0.1 * pi, abs=1e-15)
    assert joints["l_knee"]["limit"]["upper"] == pytest.approx(0.7 * pi, abs=1e-15)
    assert joints["r_knee"]["limit"]["lower"] == pytest.approx(-0.7 * pi, abs=1e-15)
    assert joints["r_knee"]["limit"]["upper"] == pytest.approx(0.1 * pi, abs=1e-15)


def test_op3_leg_end_frames():
    """OP3's leg_end frames hang off the ankle roll links at the sole offset, without rotation."""
    joints = parse_urdf(OP3.urdf)["joints"]
    for side in "lr":
        joint = joints[f"{side}_leg_end_joint"]
        assert joint["parent"] == f"{side}_ank_roll_link" and joint["child"] == f"{side}_leg_end"
        assert joint["xyz"] == (0.024, 0.0, -0.0305) and joint["rpy"] == (0, 0, 0)


def test_textbook_biped_is_kajitas():
    """The textbook biped has Kajita's joint axes, link offsets and total mass."""
    spec = get_robot_spec("textbook_biped")
    urdf = parse_urdf(spec.urdf)
    axes = {"hip_yaw": (0, 0, 1), "hip_roll": (1, 0, 0), "hip_pitch": (0, 1, 0),
            "knee": (0, 1, 0), "ank_pitch": (0, 1, 0), "ank_roll": (1, 0, 0)}
    for side, y in (("r", -0.1), ("l", 0.1)):
        offsets = {"hip_yaw": (0, y, 0), "hip_roll": (0, 0, 0), "hip_pitch": (0, 0, 0),
                   "knee": (0, 0, -0.3), "ank_pitch": (0, 0, -0.3), "ank_roll": (0, 0, 0)}
        for suffix in ROLES:
            joint = urdf["joints"][f"{side}_{suffix}"]
            assert joint["axis"] == axes[suffix] and joint["xyz"] == offsets[suffix]
        assert urdf["joints"][f"{side}_foot_joint"]["xyz"] == (0, 0, 0)
    assert sum(l["mass"] for l in urdf["links"].values() if l) == 50.0  # SetupBipedRobot.m


# --- the peer libraries load the files ----------------------------------------------------

@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
def test_pinocchio_loads_and_nominal_soles_are_flat(spec):
    """Pinocchio loads each URDF with its twelve joints and finds both soles flat at the nominal posture."""
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromUrdf(str(spec.urdf))
    data = model.createData()
    assert model.nq == 12 and set(model.names[1:]) == set(spec.joint_names)
    q = pin.neutral(model)
    for name, value in spec.nominal_posture.items():
        q[model.idx_qs[model.getJointId(name)]] = value
    pin.framesForwardKinematics(model, data, q)
    for side, foot in spec.feet.items():
        assert model.existFrame(foot)
        rotation = data.oMf[model.getFrameId(foot)].rotation
        np.testing.assert_allclose(rotation, np.eye(3), rtol=0, atol=1e-12, err_msg=side)


@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
def test_placo_loads(spec):
    """PlaCo loads each URDF with its joints and foot frames."""
    placo = pytest.importorskip("placo")
    robot = placo.RobotWrapper(str(spec.urdf))  # a file path; a folder means folder/robot.urdf
    assert set(robot.joint_names()) == set(spec.joint_names)
    for foot in spec.feet.values():
        assert robot.model.existFrame(foot)


@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
def test_pytorch_kinematics_loads(spec):
    """pytorch-kinematics loads each URDF, finds the fixed foot frames and builds each leg's chain in order."""
    pk = pytest.importorskip("pytorch_kinematics")
    chain = pk.build_chain_from_urdf(spec.urdf.read_bytes())
    assert set(chain.get_joint_parameter_names()) == set(spec.joint_names)
    assert set(spec.feet.values()) <= set(chain.get_frame_names(exclude_fixed=False))  # default hides fixed
    for side, foot in spec.feet.items():
        leg = pk.SerialChain(chain, foot, spec.base_link)
        assert tuple(leg.get_joint_parameter_names()) == spec.leg_joints[side]


# --- OP3 facts against the upstream URDF --------------------------------------------------

@pytest.fixture(scope="module")
def upstream():
    if not UPSTREAM_URDF.is_file():
        pytest.skip(f"upstream reference absent: {UPSTREAM_URDF}")
    return parse_urdf(UPSTREAM_URDF)


def test_op3_legs_equal_upstream(upstream):
    """OP3's leg joints, links and inertials equal the upstream URDF's, with no other links."""
    ours = parse_urdf(OP3.urdf)
    for name in OP3.joint_names:
        mine, theirs = ours["joints"][name], upstream["joints"][name]
        for key in ("type", "parent", "child", "xyz", "rpy", "axis"):
            assert_same(mine[key], theirs[key], f"{name}/{key}")
        for key in ("effort", "velocity"):
            assert mine["limit"][key] == theirs["limit"][key], name
        assert_same(ours["links"][mine["child"]], upstream["links"][theirs["child"]], mine["child"])
    assert_same(ours["links"]["body_link"], upstream["links"]["body_link"], "body_link")
    leg_links = [ours["joints"][j]["child"] for j in OP3.joint_names]
    assert set(ours["links"]) == {"body_link", "l_leg_end", "r_leg_end", *leg_links}


def test_op3_sole_poses_match_the_cpp_fk():
    """Axis signs and leg_end frames agree with ROBOTIS's C++ FK, up to its 0.0001 m knee offset."""
    pin = pytest.importorskip("pinocchio")
    cases = UPSTREAM_URDF.parent / "robotis_cpp" / "fk_cases.csv"
    if not cases.is_file():
        pytest.skip(f"C++ reference absent: {cases}")
    import csv

    model = pin.buildModelFromUrdf(str(OP3.urdf))
    data = model.createData()
    for row in csv.DictReader(cases.open()):
        q = pin.neutral(model)
        for name in OP3.joint_names:
            q[model.idx_qs[model.getJointId(name)]] = float(row[name])
        pin.framesForwardKinematics(model, data, q)
        for foot in OP3.feet.values():
            pose = data.oMf[model.getFrameId(foot)]
            p = [float(row[f"{foot}_p{c}"]) for c in "xyz"]
            R = np.array([float(row[f"{foot}_R{i}{j}"]) for i in range(3) for j in range(3)]).reshape(3, 3)
            assert np.linalg.norm(pose.translation - p) < 1.0e-4 + 1e-12, (row["case"], foot)
            np.testing.assert_allclose(pose.rotation, R, rtol=0, atol=1e-12)
