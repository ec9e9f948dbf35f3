"""``robustness --robot``: the sweeps on the Panda; a row recomputed from an
independent simulate() run."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="needs the robots extra: pip install 'fixedtime[robots]'")

from fixedtime import simulate  # noqa: E402
from fixedtime.controllers.factory import make_controller  # noqa: E402
from fixedtime.robots import robot_case, robust_gain_scale, scaled_gain_settings  # noqa: E402
from fixedtime.studies import robustness as R  # noqa: E402


def test_robot_param_scale_row_equals_simulate():
    cfg = R.SweepConfig(t_final=1.0, window=(0.5, 1.0), factors=("param_scale",), param_scales=(1.3,),
                        robot="panda")
    rows = R.run(cfg).rows
    assert len(rows) == 4 + 3 * 4 and all(r["status"] == "ok" for r in rows)
    row = next(r for r in rows if r["factor"] == "param_scale" and r["series"] == "masses"
               and r["variant"] == "FTNSM")
    case = robot_case("panda")
    kappa = robust_gain_scale(case.plant, case.model, case.disturbance)
    ctrl = make_controller("ftnsm", case.model, scaled_gain_settings("ftnsm", kappa))
    plant = case.model.scaled(mass=1.3, inertia=1.0, armature=1.0)  # masses 1.3 x the model's
    r = simulate(plant, ctrl, case.reference, q0=case.q0, t_final=1.0, dt=1e-3, disturbance=case.disturbance)
    sel = r.t >= 0.5
    e = r.q[sel] - r.q_ref[sel]
    assert row["rms"] == pytest.approx(float(np.linalg.norm(np.sqrt((e ** 2).mean(axis=0)))), rel=2e-2)
    assert row["peak"] == pytest.approx(float(np.abs(r.tau).max()), rel=1e-9)
    with pytest.raises(ValueError, match="robot"):
        R.SweepConfig(robot="")
