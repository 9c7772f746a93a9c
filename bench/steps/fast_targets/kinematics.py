"""Measures of the kinematics targets: FK and Jacobian equality, batched and single-call speed, memory bounds."""

from __future__ import annotations


import numpy as np

from ...measure.paired import interleaved
from .case import Measured, RobotCase, Unavailable
from .targets import TARGETS_FILE, Target


def _recursive_fk(robot, q):
    robot.forward_kinematics(q)
    return np.array([link.p for link in robot.links]), np.array([link.R for link in robot.links])


def fk_deviation(case: RobotCase, target: Target) -> Measured:
    """max |p_fast − p_ref|, |R_fast − R_ref| over every link, against Robot.forward_kinematics."""
    path, Q = case.fast(target.path), case.Q[: case.sizes.check_configs]
    p, R = path.fk_batch(Q)
    deviation = 0.0
    for n, q in enumerate(Q):
        p_ref, R_ref = _recursive_fk(case.robot, q)
        deviation = max(deviation, np.abs(p[n] - p_ref).max(), np.abs(R[n] - R_ref).max())
    return Measured(float(deviation), note=f"{len(Q)} configurations", setting=str(len(Q)), workload="random_configs")


def jacobian_deviation(case: RobotCase, target: Target) -> Measured:
    """max |J_fast − J_ref| of both soles against Robot.jacobian (route columns)."""
    path, Q = case.fast(target.path), case.Q[: case.sizes.check_configs]
    deviation = 0.0
    for sole in case.soles:
        J = path.jacobian_batch(Q, sole)[:, :, path.route_columns(sole)]
        for n, q in enumerate(Q):
            case.robot.forward_kinematics(q)
            deviation = max(deviation, np.abs(J[n] - case.robot.jacobian(sole)).max())
    return Measured(float(deviation), note=f"{len(Q)} configurations", setting=str(len(Q)), workload="random_configs")


def _pinocchio(case: RobotCase):
    pin = case.adapter("pinocchio")
    return (pin, *pin.native_inputs(case.Q))


def _pinocchio_fk(case: RobotCase, frames: str):
    """(callable, note): the user's loop of Pinocchio FK over the configurations."""
    pin, pinocchio, model, data, Qp = _pinocchio(case)
    if frames == "every_link":
        def run():
            for q in Qp:
                pinocchio.framesForwardKinematics(model, data, q)
        return run, "Python loop of pin.framesForwardKinematics (every frame)"
    ids = [pin.frame_id(f) for f in case.soles]

    def run_soles():
        for q in Qp:
            pinocchio.forwardKinematics(model, data, q)
            for i in ids:
                pinocchio.updateFramePlacement(model, data, i)
    return run_soles, "Python loop of pin.forwardKinematics + pin.updateFramePlacement of the two soles"


def _pytorch_fk(case: RobotCase, frames: str):
    torch, chain, th = case.adapter("pytorch_kinematics_cpu").native_inputs(case.Q)
    indices = None if frames == "every_link" else chain.get_frame_indices(*case.soles)

    def run():
        with torch.no_grad():
            chain.forward_kinematics(th, frame_indices=indices)
    return run, ("chain.forward_kinematics(th" + (")" if indices is None else ", frame_indices=the soles)")
                 + ", float64 batch tensor, torch on 1 thread")


PEER_FK = {"pinocchio": _pinocchio_fk, "pytorch_kinematics_cpu": _pytorch_fk}


def _peer_of(table: dict, target: Target):
    if target.peer not in table:
        raise ValueError(f"{TARGETS_FILE}: target {target.id!r}: measure {target.measure!r} has no peer "
                         f"{target.peer!r}; it knows {sorted(table)}")
    return table[target.peer]


def fk_batch(case: RobotCase, target: Target) -> Measured:
    """Seconds per configuration of the batched FK (options.frames: every_link | soles)
    against the peer's, the two alternating."""
    frames = target.options.get("frames", "every_link")
    peer_fk = _peer_of(PEER_FK, target)
    path, Q, N = case.fast(target.path), case.Q, case.sizes.configs
    if frames == "soles":
        if not path.numba:
            raise Unavailable(f"not supported: {target.path} has no FK of selected links")
        out = path.fk_batch(Q, links=case.soles)
        fast = lambda: path.fk_batch(Q, out=out, links=case.soles)  # noqa: E731
    elif frames == "every_link":
        out = path.fk_batch(Q)
        fast = lambda: path.fk_batch(Q, out=out if path.numba else None)  # noqa: E731
    else:
        raise ValueError(f"{TARGETS_FILE}: target {target.id!r}: frames {frames!r} is not every_link or soles")
    peer, peer_note = peer_fk(case, frames)
    t = interleaved({"fast": fast, "peer": peer}, case.sizes.repeats)
    note = "outputs into preallocated arrays, one thread; the two alternating"
    if frames == "every_link":
        note += "; " + memory_note(case, target.path)
    else:
        note += "; frames " + ", ".join(case.soles)
    return Measured(t["fast"] / N, t["peer"] / N, note, peer_note, setting=str(N), workload="random_configs")


def jacobian_batch(case: RobotCase, target: Target) -> Measured:
    """Seconds per configuration of the batched left-sole Jacobian against Pinocchio's loop."""
    _peer_of({"pinocchio": None}, target)
    path, Q, N, frame = case.fast(target.path), case.Q, case.sizes.configs, case.left
    out = path.jacobian_batch(Q, frame)
    fast = lambda: path.jacobian_batch(Q, frame, out=out if path.numba else None)  # noqa: E731
    pin, pinocchio, model, data, Qp = _pinocchio(case)
    fid, lwa = pin.frame_id(frame), pinocchio.LOCAL_WORLD_ALIGNED

    def peer():
        for q in Qp:
            pinocchio.computeFrameJacobian(model, data, q, fid, lwa)

    t = interleaved({"fast": fast, "peer": peer}, case.sizes.repeats)
    bound = jacobian_write_note(case, target.path, frame)
    return Measured(t["fast"] / N, t["peer"] / N, f"frame {frame}; outputs into a preallocated array; alternating; "
                    + bound,
                    f"Python loop of pin.computeFrameJacobian(..., LOCAL_WORLD_ALIGNED), frame {frame}",
                    setting=str(N), workload="random_configs")


def single_call(case: RobotCase, target: Target) -> Measured:
    """Seconds per call of kernels_numba.SingleCall (options.call) from a Python loop, against
    Pinocchio's call of the same kind in the same loop."""
    _peer_of({"pinocchio": None}, target)
    call = target.options["call"]
    path = case.fast(target.path)
    if not path.numba:
        raise Unavailable(f"not supported: {target.path} has no single-call kernels")
    one = path.adapter.single_call(case.left)
    pin, pinocchio, model, data, Qp = _pinocchio(case)
    Q, N = case.Q, case.sizes.configs
    if call.startswith("fk"):
        peer_call, peer_note = (lambda q: pinocchio.framesForwardKinematics(model, data, q),
                                "pin.framesForwardKinematics(model, data, q)")
    else:
        fid, lwa = pin.frame_id(case.left), pinocchio.LOCAL_WORLD_ALIGNED
        peer_call, peer_note = (lambda q: pinocchio.computeFrameJacobian(model, data, q, fid, lwa),
                                "pin.computeFrameJacobian(model, data, q, id, LOCAL_WORLD_ALIGNED), a new array")
    mine = getattr(one, call)

    def loop(f, rows):
        def run():
            for q in rows:
                f(q)
        return run

    t = interleaved({"fast": loop(mine, Q), "peer": loop(peer_call, Qp)}, case.sizes.repeats)
    return Measured(t["fast"] / N, t["peer"] / N, f"a Python for-loop over {N} configurations; alternating",
                    peer_note + ", the same loop", setting="1", workload="random_configs")


# -- memory ---------------------------------------------------------------------------------------------
def write_bandwidth(case: RobotCase) -> float:
    """Bytes per second numpy writes into a buffer the size of the every-link FK output (one
    row per robot; the buffer is touched once before timing)."""
    def measure():
        buffer = np.empty((case.sizes.configs, len(case.robot.links), 12))
        t = interleaved({"fill": lambda: buffer.fill(1.0)}, case.sizes.repeats)["fill"]
        bandwidth = buffer.nbytes / t
        case.rows.info("numpy", case.name, "memory_write", "write_bandwidth_bytes_per_s", bandwidth, "",
                       setting=str(case.sizes.configs),
                       note=f"ndarray.fill of {buffer.nbytes / 1e6:.3g} MB (N × links × 12 doubles), median of "
                            f"{case.sizes.repeats} rounds")
        return bandwidth
    return case.once("bandwidth", measure)


def memory_note(case: RobotCase, path: str) -> str:
    """Bytes the every-link FK of path writes per configuration and what the write bandwidth
    makes of them (rows written once per robot and path)."""
    links = len(case.robot.links)
    per_config = links * 12 * 8  # p (3) and R (9) doubles per link
    bandwidth = write_bandwidth(case)

    def rows():
        case.rows.info(path, case.name, "fk_batch", "bytes_written_per_config", per_config, "count",
                       method="frames=every_link", setting=str(case.sizes.configs),
                       note=f"{links} links × 12 doubles × 8 bytes")
        case.rows.info(path, case.name, "fk_batch", "write_time_per_config_at_bandwidth", per_config / bandwidth,
                       "s", method="frames=every_link", setting=str(case.sizes.configs),
                       note="bytes written per configuration / the measured write bandwidth: the time the "
                            "output alone costs")
    case.once(("memory rows", path), rows)
    return (f"writes {per_config} bytes per configuration ({links} links), "
            f"{per_config / bandwidth * 1e9:.3g} ns at the measured write bandwidth")


def jacobian_write_note(case: RobotCase, path: str, frame: str) -> str:
    """The batched Jacobian's output bound: it writes 6 × dof doubles per configuration (the
    off-route columns too, zeros the caller may keep), of which 6 × route are computed; rows
    `jacobian_bytes_written_per_config` and `jacobian_write_time_per_config_at_bandwidth`."""
    dof, route = len(case.robot.joint_names), len(case.robot.route_joints(frame))
    per_config = 6 * dof * 8
    bandwidth = write_bandwidth(case)

    def rows():
        keys = dict(method=f"frame={frame}", setting=str(case.sizes.configs))
        case.rows.info(path, case.name, "jacobian_batch", "jacobian_bytes_written_per_config", per_config, "count",
                       note=f"6 × {dof} doubles × 8 bytes ({route} of the {dof} columns computed)", **keys)
        case.rows.info(path, case.name, "jacobian_batch", "jacobian_write_time_per_config_at_bandwidth",
                       per_config / bandwidth, "s", note="bytes written per configuration / the measured write "
                       "bandwidth: the time the output alone costs", **keys)
    case.once(("jacobian memory rows", path, frame), rows)
    return (f"writes {per_config} bytes per configuration ({route} of {dof} columns non-zero), "
            f"{per_config / bandwidth * 1e9:.3g} ns at the measured write bandwidth")
