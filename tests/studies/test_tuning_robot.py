"""``tune --robot``: a tiny study on the Panda end to end, its gains file read
back by ``simulate --robot panda --gains``, and its score recomputed from
independent simulate() runs of the same ensemble."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="needs the robots extra: pip install 'fixedtime[robots]'")
pytest.importorskip("optuna", reason="needs the tune extra: pip install 'fixedtime[tune]'")

from fixedtime import simulate  # noqa: E402
from fixedtime.cli import main  # noqa: E402
from fixedtime.controllers.gains_file import read_gains_toml  # noqa: E402
from fixedtime.controllers.spaces import robot_space  # noqa: E402
from fixedtime.studies import tuning  # noqa: E402
from fixedtime.studies.tuning.objective import robot_setup  # noqa: E402


@pytest.mark.parametrize("controller", ["ftnsm", "anftsmc", "ctc"])
def test_robot_space_ties_the_joints(controller):
    space = robot_space(controller)
    rng = np.random.default_rng(0)
    case = robot_setup("panda")
    for _ in range(5):
        x = space.sample(rng)
        g = space.gains(x)
        assert space.encode(g) == pytest.approx(x)
        ctrl = tuning.build_controller(controller, g, case.model)  # 7 joints from shared values
        assert ctrl.n_dof == 7


def test_tune_robot_end_to_end(tmp_path, capsys):
    out = tmp_path / "tune"
    args = ["tune", "--robot", "panda", "--controller", "ftnsm", "--trials", "3", "--ensemble", "2",
            "--t-final", "1.0", "--transient", "0.5", "--out", str(out), "--quiet"]
    assert main(args) == 0
    gains_file = out / "best_gains_ftnsm.toml"
    name, gains = read_gains_toml(gains_file)
    assert name == "ftnsm"
    meta = json.loads((out / "study_ftnsm.json").read_text())
    assert meta["objective"]["robot"] == "panda"
    # the CLI accepts the file on the robot
    assert main(["simulate", "--robot", "panda", "--controller", "ftnsm", "--gains", str(gains_file),
                 "--t-final", "0.2"]) == 0
    # the study's best score, recomputed run by run with simulate() on the same ensemble
    spec = tuning.ObjectiveSpec(ensemble_size=2, t_final=1.0, transient=0.5, robot="panda")
    ens = tuning.objective_ensemble(spec)
    case = robot_setup("panda")
    ctrl = tuning.build_controller("ftnsm", gains, case.model)
    worst, peak = 0.0, 0.0
    plant = case.plant
    # the ensemble's draws, redone here: q0 offsets, then (mass, inertia) factors
    rng = np.random.default_rng(spec.seed)
    q0 = plant.home() + rng.uniform(-spec.q0_spread, spec.q0_spread, size=(2, 7))
    factors = 1.0 + rng.uniform(-spec.param_spread, spec.param_spread, size=(2, 2))
    np.testing.assert_array_equal(ens.q0, q0)
    for b in range(ens.size):
        run_plant = plant.scaled(mass=float(factors[b, 0]), inertia=float(factors[b, 1]))
        np.testing.assert_array_equal(ens.plant_params[b], run_plant.tree_params())
        r = simulate(run_plant, ctrl, case.reference, q0=q0[b], t_final=1.0, dt=1e-3,
                     disturbance=case.disturbance)
        sel = r.t >= 0.5
        e = r.q[sel] - r.q_ref[sel]
        worst = max(worst, float(np.linalg.norm(np.sqrt((e ** 2).mean(axis=0)))))
        peak = max(peak, float((np.abs(r.tau).max(axis=0) / plant.effort_limits).max()))
    assert meta["best_feasible"]  # the kappa-scaled start already is
    assert meta["best_value"] == pytest.approx(worst, rel=2e-2)
    assert peak <= 1.0
