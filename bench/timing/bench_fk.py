"""Single-call forward kinematics: both sole frames at one random configuration."""

from bench.timing.conftest import case_info, configurations, feet, get_adapter


def test_fk(timed, robot, library):
    adapter = get_adapter(robot, library)
    q, frames = configurations(robot, 1)[0], feet(robot)
    timed(lambda: adapter.fk(q, frames), **case_info(adapter, robot, "fk"))
