"""The lecture's experiments (bench/lecture): the slide's numbers and the claims of its figures.

Fast: reference implementation only (peers are exercised by the lecture step itself),
short sweeps, outputs under tmp_path. No timing assertions.
"""

from __future__ import annotations

import numpy as np
import pytest

from bench.lecture import jacobian_speeds as speeds
from bench.lecture import newton_vs_lm, report_section, run_lecture
from bench.lecture import singular_postures as singular
from bench.lecture._common import make_leg
from bench.lecture.slides import lecture_figures
from bench.workloads import line_residual
from robots import get_robot_spec, resolve_robot

LECTURE_ROBOTS = ("textbook_biped", "op3")


def _row(rows, approach):
    return next(r for r in rows if r["approach"] == approach)


def test_textbook_foot_lift_speeds_match_the_slide():
    rows = speeds.linear_algebra_rows(make_leg("textbook_biped"), "bent")
    solve = _row(rows, "solve")
    computed = [solve[c] for c in speeds.SAGITTAL_COLUMNS]
    assert np.round(computed, 2).tolist() == lecture_figures(get_robot_spec("textbook_biped"))["foot_lift_speeds"]
    # the other joints do not move, and the inverse agrees with solve
    assert solve["dq_hip_yaw"] == pytest.approx(0.0, abs=1e-12)
    assert solve["dq_ank_roll"] == pytest.approx(0.0, abs=1e-12)
    assert [_row(rows, "inv")[c] for c in speeds.SAGITTAL_COLUMNS] == pytest.approx(computed, abs=1e-12)


@pytest.mark.parametrize("robot", ["textbook_biped", "op3"])
def test_lifting_without_turning_keeps_the_pitch_sum_zero(robot):
    """ω = 0 with three parallel pitch axes: hip + knee + ankle pitch speeds about +y cancel."""
    solve = _row(speeds.linear_algebra_rows(make_leg(robot), "bent"), "solve")
    values = [solve[c] for c in speeds.SAGITTAL_COLUMNS]
    assert np.isfinite(values).all() and sum(values) == pytest.approx(0.0, abs=1e-12)
    assert solve["velocity_residual"] < 1e-12


@pytest.mark.parametrize("robot", ["textbook_biped", "op3"])
def test_straight_leg_is_recorded_never_raised(robot):
    leg = make_leg(robot)
    rows = speeds.linear_algebra_rows(leg, "straight")
    rows += speeds.ik_step_rows(leg, "straight", [("reference", _reference(robot), "")])
    for row in rows:
        assert row["status"].startswith(("ok", "raised"))
        assert row["finite"] or row["status"].startswith("raised") or "warning" in row["status"].lower()
    for approach in ("inv", "solve"):  # numpy refuses, or returns huge numbers: either is recorded
        row = _row(rows, approach)
        assert row["status"].startswith("raised LinAlgError") or row["max_abs_dq"] > 1e6
    # no joint motion lifts a straight leg: the least-squares answers leave the whole 0.1 m/s unmet
    for approach in ("pinv", "dls"):
        assert _row(rows, approach)["velocity_residual"] == pytest.approx(speeds.LIFT_SPEED, rel=1e-3)
    assert rows[0]["rank"] < 6


def _reference(robot):
    from bench.adapters import make_adapter

    return make_adapter("reference", robot)


def test_newton_diverges_and_lm_stays_in_range_on_a_short_sweep():
    sweep = newton_vs_lm.make_sweep("textbook_biped", n_targets=21)  # the slide's 0 … 0.4 m, 20 mm steps
    knee = {m: max(abs(r["knee_deg"]) for r in newton_vs_lm.reference_sweep(sweep, m)) for m in ("newton", "lm")}
    assert knee["newton"] > 2 * 180.0
    lm = newton_vs_lm.reference_sweep(sweep, "lm")
    assert knee["lm"] <= 180.0 and all(r["within_limits"] and r["finite"] for r in lm)
    # the reachable start is solved exactly; the last target is out of reach (leg 0.6 m)
    assert lm[0]["position_error"] < 1e-9 and lm[-1]["position_error"] > 0.05


@pytest.mark.parametrize("method", newton_vs_lm.REFERENCE_METHODS)
def test_lecture_loop_keeps_the_raw_angles_that_solve_ik_wraps(method):
    """The figure's loop is solve_ik without the modulo-2π report: same poses, same angles mod 2π."""
    from reference_impl.ik import solve_ik

    sweep = newton_vs_lm.make_sweep("op3", n_targets=5)
    leg, options = sweep.leg, {"step": newton_vs_lm.NEWTON_STEP} if method == "newton" else {}
    for target in sweep.targets[[1, 4]]:  # one reachable target, one out of reach
        q, iterations, converged, _ = newton_vs_lm.lecture_solve(leg, target, method, sweep.q_start)
        raw = q[leg.columns]
        res = solve_ik(leg.robot, leg.foot, target, method=method, q0=sweep.q_start, max_iter=10, **options)
        wrapped = np.array([res.q[j] for j in leg.joints])
        assert np.abs(np.angle(np.exp(1j * (raw - wrapped)))).max() < 1e-9
        assert (iterations, converged) == (res.iterations, res.converged)


def test_newton_raw_angles_leave_the_circle_past_the_singularity():
    sweep = newton_vs_lm.make_sweep("textbook_biped", n_targets=41)
    rows = newton_vs_lm.reference_sweep(sweep, "newton")
    assert max(abs(r["knee_deg"]) for r in rows) > 360.0  # a wrapped angle never could


@pytest.mark.parametrize("robot", ["op3", "textbook_biped"])
@pytest.mark.parametrize("family", list(singular.FAMILIES))
def test_each_singular_family_is_flagged_by_rank_and_sigma_min(robot, family):
    leg = make_leg(robot)
    nominal = singular.measure_values(leg.jacobian(leg.nominal()))
    rows = singular.family_sweep(leg, family, np.array([0.0, 0.1]))
    at, away = rows[0], rows[1]
    assert at["rank"] < 6 and at["sigma_min"] < 1e-12
    assert singular.flags(at, nominal)["rank"] and singular.flags(at, nominal)["sigma_min"]
    assert away["rank"] == 6 and not singular.flags(away, nominal)["sigma_min"]
    # reference_impl.singularity's geometric classifier names the same family, at distance 0
    assert singular.FAMILIES[family] in at["classified"] and at["family_distance"] < 1e-9
    assert singular.FAMILIES[family] not in away["classified"]


def test_aligned_families_are_collinear_axes_inside_the_op3_limits():
    leg = make_leg("op3")
    for family, roles in singular.ALIGNED_ROLES.items():
        q = singular.singular_posture(leg, family)
        pair = tuple(leg.joints.index(leg.roles[role]) for role in roles)
        residual, _ = line_residual(leg.robot, leg.joints, q[None], pair)
        assert np.linalg.norm(residual) < 1e-12
        lower, upper = leg.robot.joint_limits
        assert np.all((lower <= q) & (q <= upper))


def test_run_lecture_quick_writes_every_output_and_the_report_section(tmp_path):
    frames = run_lecture(tmp_path, LECTURE_ROBOTS, quick=True)
    for name, frame in frames.items():
        assert (tmp_path / f"{name}.csv").is_file() and (tmp_path / f"{name}.meta.json").is_file()
        assert len(frame) > 0
    for png in ("singularity_measures", "newton_vs_lm_textbook_biped", "newton_vs_lm_op3"):
        assert (tmp_path / f"{png}.png").read_bytes()[:4] == b"\x89PNG"
    summary = frames["newton_vs_lm_summary"].set_index(["robot", "method"])
    assert not summary.loc[("textbook_biped", "newton"), "bounded"]
    assert summary.loc[("textbook_biped", "lm"), "bounded"]
    text = report_section(tmp_path)
    assert "Newton vs Levenberg-Marquardt" in text and "(newton_vs_lm_op3.png)" in text
    assert "singularity_measures.png" in text and "Not run" not in text


def test_report_section_says_what_is_missing(tmp_path):
    assert "Not run" in report_section(tmp_path)
