"""The project as a user installs it: the wheel built from the tracked files, installed (not editable)
into a fresh virtual environment, holds every subpackage and data file, and runs from outside the
repository (`python -m bench list`, a smoke run on the OP3 with two libraries)."""
from __future__ import annotations

import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("reference_impl", "bench", "robots")


def _tracked() -> list[str]:
    done = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"not a git checkout ({done.stderr.strip()}): the tracked files are the wheel's source")
    return [line for line in done.stdout.splitlines() if (REPO / line).is_file()]


def _run(command, **kwargs):
    done = subprocess.run(command, capture_output=True, text=True, timeout=600, **kwargs)
    assert done.returncode == 0, f"{command}: exit {done.returncode}\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return done


def _wheel_in_fresh_venv(tmp: Path) -> tuple[Path, Path]:
    """(python of a fresh venv holding the wheel only, no dependency; the wheel)."""
    source = tmp / "source"  # the tracked files only, so the build leaves nothing in the checkout
    for name in _tracked():
        (source / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / name, source / name)
    _run([sys.executable, "-m", "pip", "wheel", str(source), "--no-deps", "--no-build-isolation", "--no-index",
          "-w", str(tmp / "dist")])
    wheel = next((tmp / "dist").glob("*.whl"))
    venv = tmp / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)])
    python = venv / "bin" / "python"
    _run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "--no-index", str(wheel)])
    return python, wheel


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(python of a fresh venv holding the wheel, with this interpreter's packages as its dependencies;
    the wheel's file names; the folder)."""
    tmp = tmp_path_factory.mktemp("packaging")
    python, wheel = _wheel_in_fresh_venv(tmp)
    # the dependencies: this interpreter's site-packages, processed as a site dir (its .pth files too),
    # after the fresh venv's own, which holds the wheel
    fresh = Path(_run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip())
    ours = dict.fromkeys([sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]])
    (fresh / "zz_dependencies.pth").write_text("".join(f"import site; site.addsitedir({p!r})\n" for p in ours))
    with zipfile.ZipFile(wheel) as archive:
        names = set(archive.namelist())
    return python, names, tmp


@pytest.mark.end_to_end
def test_the_wheel_holds_every_subpackage_and_data_file(installed):
    _, names, _ = installed
    tracked = [n for n in _tracked() if n.split("/")[0] in PACKAGES and "__pycache__" not in n]
    missing = [n for n in tracked if n not in names]
    assert not missing, f"tracked files of the packages missing from the wheel: {missing}"
    packages = {str(Path(n).parent) for n in tracked if n.endswith("/__init__.py")}
    assert {"bench/adapters", "bench/steps/lecture", "bench/timing", "reference_impl/fast"} <= packages


@pytest.mark.end_to_end
def test_the_installed_suite_runs_from_outside_the_repository(installed):
    python, _, tmp = installed
    outside = tmp / "user"
    outside.mkdir()
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp), "MPLBACKEND": "Agg"}
    where = _run([str(python), "-c", "import bench, robots, reference_impl; print(bench.__file__, robots.__file__, "
                  "reference_impl.__file__)"], cwd=outside, env=env).stdout
    assert str(REPO) not in where and str(tmp / "venv") in where, where  # the wheel's copy, not the checkout
    listing = _run([str(python), "-m", "bench", "list"], cwd=outside, env=env).stdout
    assert "pinocchio" in listing and "op3" in listing
    run = _run([str(python), "-m", "bench", "run", "--profile", "smoke", "--robot", "op3", "--library", "reference",
                "--library", "pinocchio", "--out", "results"], cwd=outside, env=env)
    assert run.stderr.strip().splitlines()[-1].startswith("== total"), run.stderr[-2000:]
    for name in ("conformance.csv", "timing.csv", "ik_summary.csv", "lecture_jacobian_speeds.csv", "REPORT.md"):
        assert (outside / "results" / name).is_file(), name


@pytest.mark.end_to_end
def test_without_the_bench_extra_the_cli_says_what_to_install(tmp_path):
    """The wheel alone, no dependencies (a plain `pip install .` without them): `python -m bench` names
    the missing packages of the 'bench' extra and the command that installs them, exit 2, no traceback."""
    python, _ = _wheel_in_fresh_venv(tmp_path)
    done = subprocess.run([str(python), "-m", "bench", "list"], capture_output=True, text=True, timeout=120,
                          cwd=tmp_path, env={"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)})
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    assert "missing: pandas, matplotlib" in done.stderr and "pip install '.[bench]'" in done.stderr
