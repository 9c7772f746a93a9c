"""The scripts of examples/: each runs to the end and prints what its slide shows."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from bench.adapters import ADAPTERS
from reference_impl import load_robot
from robots import get_robot_spec

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
TIME_LIMIT = 120  # s per script


def run_example(name: str) -> str:
    """stdout of examples/<name> run as a student would (python examples/<name>), after exit 0."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, str(EXAMPLES / name)], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=TIME_LIMIT)
    assert done.returncode == 0, f"{name} exited {done.returncode}:\n{done.stderr[-3000:]}"
    return done.stdout


def number(pattern: str, text: str) -> list[float]:
    """The groups of the first match of pattern in text, as floats (AssertionError if none)."""
    match = re.search(pattern, text)
    assert match, f"no line matching {pattern!r} in:\n{text[-2000:]}"
    return [float(g) for g in match.groups()]


def test_every_example_is_tested():
    """Each script in examples/ has a test here (a new one cannot go unrun)."""
    tested = {"01_link_tree_and_fk.py", "02_jacobian_foot_lift.py", "03_newton_vs_lm.py",
              "04_singularity_measures.py", "05_reference_vs_pinocchio.py", "06_closed_form_leg_ik.py"}
    assert {p.name for p in EXAMPLES.glob("*.py")} == tested


def test_link_tree_and_fk():
    """The OP3 tree shows every link, the mass is the robot's, bending the knees lifts the sole."""
    out = run_example("01_link_tree_and_fk.py")
    robot = load_robot(get_robot_spec("op3").urdf)
    assert all(f"] {name}  (parent" in out for name in robot.link_names)
    assert number(r"total mass: ([\d.]+) kg", out) == [round(robot.total_mass(), 5)]
    straight, bent, lift = number(r"left sole height: straight (\S+) m, bent (\S+) m .* by (\S+) m", out)
    assert straight < bent and lift == pytest.approx(bent - straight, abs=1e-5) and lift > 0


def test_jacobian_foot_lift():
    """The slide's joint speeds (−0.33, 0.67, −0.33 rad/s) bent; a singular J for the straight leg."""
    out = run_example("02_jacobian_foot_lift.py")
    assert number(r"ankle pitch: (\S+), (\S+), (\S+) rad/s", out) == [-0.33, 0.67, -0.33]
    assert "LinAlgError: Singular matrix" in out.split("straight leg")[1]


def test_newton_vs_lm():
    """Past the stretch Newton's knee winds up by whole turns while LM's stays within ±30°."""
    out = run_example("03_newton_vs_lm.py")
    newton_low, _ = number(r"newton: knee angle over the sweep from (\S+)° to (\S+)°", out)
    lm_low, lm_high = number(r"lm: knee angle over the sweep from (\S+)° to (\S+)°", out)
    assert newton_low < -360.0
    assert -30.0 < lm_low and lm_high <= 50.0 + 1e-9


def test_singularity_measures():
    """Rank 6 while the knee is bent, 5 at the straight knee; σ_min proportional to the knee angle."""
    out = run_example("04_singularity_measures.py")
    rows = re.findall(r"^\s+([\d.]+)\s+\S+\s+(\d)\s+(\S+)", out, flags=re.MULTILINE)
    ranks = {float(knee): int(rank) for knee, rank, _ in rows}
    assert len(ranks) == 8 and ranks[0.0] == 5 and all(r == 6 for k, r in ranks.items() if k > 0)
    assert number(r"σ_min\(1°\) / σ_min\(0.5°\) = (\S+)", out)[0] == pytest.approx(2.0, abs=0.01)


def test_reference_vs_pinocchio():
    """FK and Jacobians of the reference and Pinocchio agree to 1e-12, or the script says why it skipped."""
    out = run_example("05_reference_vs_pinocchio.py")
    reason = ADAPTERS["pinocchio"].unavailable_reason()
    if reason:
        assert f"skipped: Pinocchio cannot run here ({reason})" in out
        return
    assert number(r"largest FK difference: (\S+)", out)[0] <= 1e-12
    assert number(r"largest Jacobian difference: (\S+)", out)[0] <= 1e-12


def test_closed_form_leg_ik():
    """The closed form recovers the posture that made the target, exactly, and lists all 8 branches."""
    out = run_example("06_closed_form_leg_ik.py")
    assert "closed form, branch 0: success True" in out
    rows = re.findall(r"^(l_\w+)\s+(\S+)\s+(\S+)$", out, flags=re.MULTILINE)
    assert len(rows) == 6 and all(abs(float(a) - float(b)) <= 1e-6 for _, a, b in rows)
    position, rotation = number(r"FK error of the answer: position (\S+) m, rotation (\S+) rad", out)
    assert position <= 1e-12 and rotation <= 1e-12
    assert len(re.findall(r"^\s+[0-7]\s", out, flags=re.MULTILINE)) == 8
