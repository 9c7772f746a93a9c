"""Every malformed description gets a URDFError naming the file and element."""

import pytest

from reference_impl import URDFError, load_robot

LINKS_AB = '<link name="a"/><link name="b"/>'


def _joint(name="j", jtype="revolute", parent="a", child="b", extra=""):
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/>'
        f'<child link="{child}"/>{extra}</joint>'
    )


def _write(tmp_path, body, name="robot.urdf", wrap=True):
    path = tmp_path / name
    path.write_text(f'<robot name="t">{body}</robot>' if wrap else body)
    return path


CASES = {
    "malformed XML": ("<robot><link name='a'></robot>", False, "malformed XML"),
    "not a robot": ("<model/>", False, "expected <robot>"),
    "no links": ("", True, "has no <link>"),
    "missing parent link": (LINKS_AB + _joint(parent="x"), True, "parent link 'x' does not exist"),
    "missing child link": (LINKS_AB + _joint(child="y"), True, "child link 'y' does not exist"),
    "duplicate link": ('<link name="a"/><link name="a"/>', True, "link 'a': duplicate link name"),
    "duplicate joint": (
        LINKS_AB + '<link name="c"/>' + _joint() + _joint(child="c"),
        True,
        "joint 'j': duplicate joint name",
    ),
    "two roots": (LINKS_AB + '<link name="c"/>' + _joint(), True, "more than one root link: a, c"),
    "cycle without root": (
        LINKS_AB + _joint("j1", parent="a", child="b") + _joint("j2", parent="b", child="a"),
        True,
        "no root link",
    ),
    "cycle beside a root": (
        LINKS_AB
        + '<link name="c"/>'
        + _joint("j1", parent="b", child="c")
        + _joint("j2", parent="c", child="b"),
        True,
        "form a cycle",
    ),
    "two parents": (
        LINKS_AB + '<link name="c"/>' + _joint("j1", child="c") + _joint("j2", parent="b", child="c"),
        True,
        "link 'c' is already the child of joint 'j1'",
    ),
    "floating joint": (LINKS_AB + _joint(jtype="floating"), True, "type 'floating' is not supported"),
    "planar joint": (LINKS_AB + _joint(jtype="planar"), True, "type 'planar' is not supported"),
    "unknown joint type": (LINKS_AB + _joint(jtype="ball"), True, "unknown joint type 'ball'"),
    "zero axis": (LINKS_AB + _joint(extra='<axis xyz="0 0 0"/>'), True, "joint 'j': axis is zero"),
    "non-numeric origin": (
        LINKS_AB + _joint(extra='<origin xyz="0 a 0"/>'),
        True,
        "joint 'j': <origin xyz=\"0 a 0\"> is not numeric",
    ),
    "short axis": (LINKS_AB + _joint(extra='<axis xyz="0 1"/>'), True, "needs 3 numbers"),
    "non-numeric limit": (
        LINKS_AB + _joint(extra='<limit lower="-1" upper="up"/>'),
        True,
        "joint 'j': <limit upper=\"up\"> is not numeric",
    ),
    "inverted limit": (
        LINKS_AB + _joint(extra='<limit lower="1" upper="-1"/>'),
        True,
        "lower limit 1.0 is above upper limit -1.0",
    ),
    "non-numeric mass": (
        '<link name="a"><inertial><mass value="heavy"/></inertial></link>',
        True,
        "link 'a': <mass value=\"heavy\"> is not numeric",
    ),
    "negative mass": (
        '<link name="a"><inertial><mass value="-1"/></inertial></link>',
        True,
        "link 'a': negative mass",
    ),
    "nan inertia": (
        '<link name="a"><inertial><mass value="1"/><inertia ixx="nan"/></inertial></link>',
        True,
        "is not finite",
    ),
    "joint without child": (
        LINKS_AB + '<joint name="j" type="fixed"><parent link="a"/></joint>',
        True,
        "joint 'j': has no <child link=...>",
    ),
    "nameless link": ("<link/>", True, "a <link> element has no name"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_description_names_file_and_element(tmp_path, case):
    """Each malformed description raises URDFError naming the file and the faulty element."""
    body, wrap, expected = CASES[case]
    path = _write(tmp_path, body, wrap=wrap)
    with pytest.raises(URDFError) as info:
        load_robot(path)
    message = str(info.value)
    assert str(path) in message
    assert expected in message


def test_urdf_error_is_a_value_error():
    """URDFError is a ValueError."""
    assert issubclass(URDFError, ValueError)


def test_missing_file(tmp_path):
    """A missing file raises URDFError saying there is no such robot description file."""
    with pytest.raises(URDFError, match="no such robot description file"):
        load_robot(tmp_path / "absent.urdf")


def test_bad_xacro_is_reported_with_its_file(tmp_path):
    """A xacro that fails to expand (missing include) is a URDFError naming its file."""
    path = tmp_path / "bad.xacro"
    path.write_text(
        '<robot xmlns:xacro="http://ros.org/wiki/xacro" name="t">'
        '<xacro:include filename="missing.xacro"/><link name="a"/></robot>'
    )
    with pytest.raises(URDFError, match="bad.xacro: xacro expansion failed"):
        load_robot(path)


def test_undefined_xacro_property(tmp_path):
    """An undefined xacro property is a URDFError naming the file and the property."""
    path = tmp_path / "undefined.xacro"
    path.write_text(
        '<robot xmlns:xacro="http://ros.org/wiki/xacro" name="t"><link name="${nope}"/></robot>'
    )
    with pytest.raises(URDFError, match="undefined.xacro: xacro expansion failed.*nope"):
        load_robot(path)
