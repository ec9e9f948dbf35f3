"""One cache of URDF files (fixedtime.plants.pinocchio.load_urdf_cached): a file is read once
per process while it stays the same, and again when it changes; every study's robot builder
goes through it; the robots built from one read never share what they change.

Reads are counted by wrapping the one function that reads a file (``_read_urdf``), and in a
worker process by the module's own count (``urdf_cache_info``)."""

from __future__ import annotations

import os

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio", reason="needs the robots extra: pip install 'fixedtime[robots]'")

import fixedtime.plants.pinocchio as P  # noqa: E402
from fixedtime.plants import PinocchioRobot  # noqa: E402
from test_robot_files import _URDF as _ARM, GOOD as _GOOD  # noqa: E402

# the two-joint arm of the URDF checks, its first link's mass left to each test
_URDF = _ARM.format(**dict(_GOOD, mass1="{m1}"))


@pytest.fixture
def reads(monkeypatch):
    """The paths read in this process from now on (a fresh cache)."""
    seen = []
    real = P._read_urdf

    def counting(path, inertia):
        seen.append(str(path))
        return real(path, inertia)

    P.clear_urdf_cache()
    monkeypatch.setattr(P, "_read_urdf", counting)
    yield seen
    P.clear_urdf_cache()


def _write(path, m1="2.0", bump_ns=0):
    """Write the file with link l1's mass ``m1``; ``bump_ns``: set its mtime that far after the
    previous one (a rewrite of the same size within the file system's timestamp granularity
    would otherwise keep the stamp)."""
    before = path.stat().st_mtime_ns if path.exists() else None
    path.write_text(_URDF.format(m1=m1))
    if bump_ns and before is not None:
        os.utime(path, ns=(before + bump_ns, before + bump_ns))
    return path


def test_the_same_file_is_read_once(tmp_path, reads):
    f = _write(tmp_path / "arm.urdf")
    a = PinocchioRobot(f)
    b = PinocchioRobot(str(f), armature=0.1)
    c = PinocchioRobot(tmp_path / "." / "arm.urdf")  # another spelling of the same path
    assert reads == [str(f.resolve())]
    assert P.load_urdf_cached(f) is P.load_urdf_cached(str(f))  # one entry, the same object
    assert a.total_mass() == b.total_mass() == c.total_mass() == pytest.approx(3.5)
    # copies made from a robot do not read the file: scaled, nominal
    a.nominal(0.9), a.scaled(mass=1.1, inertia=0.8), b.nominal(0.5).nominal(0.5)
    assert len(reads) == 1


def test_a_rewritten_file_is_read_again(tmp_path, reads):
    f = _write(tmp_path / "arm.urdf", m1="2.0")
    assert PinocchioRobot(f).total_mass() == pytest.approx(3.5)
    _write(f, m1="3.0", bump_ns=10_000_000)  # same size, a later mtime
    assert f.stat().st_size == len(_URDF.format(m1="2.0"))
    assert PinocchioRobot(f).total_mass() == pytest.approx(4.5)
    _write(f, m1="3.25")  # another size, whatever the clock says
    assert PinocchioRobot(f).total_mass() == pytest.approx(4.75)
    assert len(reads) == 3
    assert P.urdf_cache_info()["files"] == [str(f.resolve())]  # the older versions are dropped
    PinocchioRobot(f)
    assert len(reads) == 3


def test_the_inertia_mode_is_part_of_the_key(tmp_path, reads):
    f = _write(tmp_path / "arm.urdf")
    PinocchioRobot(f)
    PinocchioRobot(f, inertia="balance")
    PinocchioRobot(f, inertia="balance")
    assert len(reads) == 2


def test_the_cache_keeps_a_few_files(tmp_path, reads):
    files = [_write(tmp_path / f"arm{i}.urdf") for i in range(P.URDF_CACHE_SIZE + 2)]
    for f in files:
        PinocchioRobot(f)
    info = P.urdf_cache_info()
    assert len(info["files"]) == P.URDF_CACHE_SIZE
    assert info["files"] == [str(f.resolve()) for f in files[-P.URDF_CACHE_SIZE:]]
    PinocchioRobot(files[0])  # dropped first (least recently used): read again
    assert len(reads) == len(files) + 1


def test_a_refused_file_is_not_kept(tmp_path, reads):
    f = _write(tmp_path / "arm.urdf", m1="nan")
    for _ in range(2):
        with pytest.raises(ValueError, match="not finite"):
            PinocchioRobot(f)
    assert len(reads) == 2 and P.urdf_cache_info()["files"] == []


def test_robots_from_one_read_share_nothing_they_change(tmp_path, reads):
    """The cached model is never changed: scaled copies, a mass scale, the model handed out."""
    f = _write(tmp_path / "arm.urdf")
    fresh = pin.buildModelFromUrdf(str(f))
    heavy = PinocchioRobot(f, mass_scale=2.0, armature=0.3, gravity=(0.0, 0.0, -1.0))
    heavy.model.inertias[1] = pin.Inertia.Zero()  # a copy: the robot's own model stays
    plain = PinocchioRobot(f)
    plain.scaled(mass=3.0)
    assert len(reads) == 1
    cached = P.load_urdf_cached(f).model
    for i in range(1, fresh.njoints):
        np.testing.assert_array_equal(cached.inertias[i].toDynamicParameters(),
                                      fresh.inertias[i].toDynamicParameters())
    np.testing.assert_array_equal(cached.armature, fresh.armature)
    np.testing.assert_array_equal(np.asarray(cached.gravity.linear), np.asarray(fresh.gravity.linear))
    assert plain.total_mass() == pytest.approx(3.5) and heavy.total_mass() == pytest.approx(7.0)
    assert PinocchioRobot(f).mass_matrix(np.zeros(2))[1, 1] == pytest.approx(plain.mass_matrix(np.zeros(2))[1, 1])


def test_a_scaled_copy_is_of_the_file_its_robot_was_read_from(tmp_path, reads):
    """The true plant and the model a study scales from it are one version of the file, even
    when the file changes in between."""
    f = _write(tmp_path / "arm.urdf", m1="2.0")
    robot = PinocchioRobot(f)
    _write(f, m1="3.0", bump_ns=10_000_000)
    assert robot.nominal(0.5).total_mass() == pytest.approx(0.5 * 3.5)
    assert PinocchioRobot(f).nominal(0.5).total_mass() == pytest.approx(0.5 * 4.5)


def _study_plants():
    """Each study's own robot builder, as its command and its workers call it."""
    from fixedtime.explore.config import RobotSpec, robot_setup as explore_setup
    from fixedtime.robots import robot_case
    from fixedtime.studies.certify.case import case_of
    from fixedtime.studies.robustness.study import SweepConfig, _setup
    from fixedtime.studies.tuning.objective import robot_setup

    return {
        "tune": lambda f: robot_setup(str(f)).plant,
        "certify": lambda f: case_of(str(f)).setup.plant,
        "robustness": lambda f: _setup(SweepConfig(robot=str(f)))[0].plant,
        "explore": lambda f: explore_setup(RobotSpec(str(f)))[0].plant,
        "simulate": lambda f: robot_case(str(f)).plant,
    }


@pytest.mark.parametrize("study", ["tune", "certify", "robustness", "explore", "simulate"])
def test_every_study_reads_once_and_sees_an_edited_file(tmp_path, reads, study):
    build = _study_plants()[study]
    f = _write(tmp_path / "arm.urdf", m1="2.0")
    assert build(f).total_mass() == pytest.approx(3.5)
    assert build(f).total_mass() == pytest.approx(3.5)  # a second study of the same file, one process
    assert len(reads) == 1
    _write(f, m1="3.0", bump_ns=10_000_000)
    assert build(f).total_mass() == pytest.approx(4.5)
    assert len(reads) == 2


def test_two_tuning_ensembles_see_an_edited_file(tmp_path, reads):
    """The rows of the tune ensemble (true-plant parameters) follow the file."""
    from fixedtime.studies.tuning.objective import make_robot_ensemble

    f = _write(tmp_path / "arm.urdf", m1="2.0")
    a = make_robot_ensemble(str(f), 3, 0).plant_params
    _write(f, m1="3.0", bump_ns=10_000_000)
    b = make_robot_ensemble(str(f), 3, 0).plant_params
    assert len(reads) == 2
    assert not np.array_equal(a, b)
    assert np.array_equal(make_robot_ensemble(str(f), 3, 0).plant_params, b) and len(reads) == 2


def _reads_in_this_process(path):
    """A worker's task: load the robot as a study does; the process's read count after it."""
    from fixedtime.robots import robot_case

    robot_case(path)
    return os.getpid(), P.urdf_cache_info()["reads"]


def test_a_worker_process_reads_a_file_once(tmp_path):
    """The process pool of robustness and certify (spawned workers): four tasks on one worker,
    one read there."""
    from fixedtime.executors import ProcessPool

    f = _write(tmp_path / "arm.urdf")
    with ProcessPool(1) as pool:
        got = [pool.submit(_reads_in_this_process, str(f)).result(timeout=120) for _ in range(4)]
    assert len({pid for pid, _ in got}) == 1 and got[0][0] != os.getpid()
    assert [n for _, n in got] == [1, 1, 1, 1]


def test_a_pickled_robot_carries_its_own_model_only(tmp_path, reads):
    """A robot sent to a worker does not carry the file's full model beside its own; there its
    copies are built from the worker's read of the file."""
    import pickle

    f = _write(tmp_path / "arm.urdf")
    robot = PinocchioRobot(f, armature=0.2)
    back = pickle.loads(pickle.dumps(robot))
    assert back == robot and "_src" not in {k for k, v in back.__dict__.items() if v is not None}
    q = np.array([0.3, -0.4])
    np.testing.assert_array_equal(back.mass_matrix(q), robot.mass_matrix(q))
    np.testing.assert_array_equal(back.nominal(0.9).mass_matrix(q), robot.nominal(0.9).mass_matrix(q))
    assert len(reads) == 1  # this process had the file already
