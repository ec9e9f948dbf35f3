"""simulate_batch on robots: the compiled tree family in the batch kernel.

The reference is simulate() of the same robot (its own compiled loop, itself
checked against the Pinocchio Python-object loop in test_tree.py), run by run.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="needs the robots extra: pip install 'fixedtime[robots]'")

from fixedtime import simulate, simulate_batch  # noqa: E402
from fixedtime.controllers.factory import make_controller  # noqa: E402
from fixedtime.robots import robot_case  # noqa: E402

T = 1.0


@pytest.fixture(scope="module")
def case():
    return robot_case("panda")


def test_batch_of_one_equals_simulate(case):
    ctrl = make_controller("ftnsm", case.model)
    r = simulate(case.plant, ctrl, case.reference, q0=case.q0, t_final=T, dt=1e-3, disturbance=case.disturbance)
    b = simulate_batch(case.plant, ctrl, case.reference, q0=case.q0[None], t_final=T, dt=1e-3,
                       disturbance=case.disturbance, save_every=1, window=None)
    assert b.status[0] == "ok" and r.status == "ok"
    np.testing.assert_allclose(b.q[0], r.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.tau[0], r.tau, rtol=0, atol=1e-9)
    assert np.abs(r.q - r.q_ref).max() > 1e-3  # the run did something to compare


def test_batch_of_mass_scales_equals_three_simulate_calls(case):
    ctrl = make_controller("ftnsm", case.model)
    scales = (0.8, 1.0, 1.3)
    plants = [case.plant.scaled(mass=s) for s in scales]
    Q0 = np.tile(case.q0, (3, 1))
    b = simulate_batch(plants, ctrl, case.reference, q0=Q0, t_final=T, dt=1e-3,
                       disturbance=case.disturbance, save_every=1, window=None)
    # the same batch from raw parameter rows
    b2 = simulate_batch(case.plant, ctrl, case.reference, q0=Q0, t_final=T, dt=1e-3,
                        disturbance=case.disturbance, save_every=1, window=None,
                        plant_params=np.stack([p.tree_params() for p in plants]))
    np.testing.assert_array_equal(b.q, b2.q)
    for k, p in enumerate(plants):
        r = simulate(p, ctrl, case.reference, q0=case.q0, t_final=T, dt=1e-3, disturbance=case.disturbance)
        np.testing.assert_allclose(b.q[k], r.q, rtol=0, atol=1e-12)
    # the mass scale matters: the three runs differ
    assert np.abs(b.q[0] - b.q[2]).max() > 1e-5


def test_tree_rows_are_checked(case):
    ctrl = make_controller("ctc", case.model)
    row = case.plant.tree_params().copy()
    bad = np.stack([row, row.copy()])
    bad[1, 4 + 28 * 2 + 17] = -1.0  # joint 2's mass
    with pytest.raises(ValueError, match=r"plant_params row 1: joint 2: the body mass"):
        simulate_batch(case.plant, ctrl, case.reference, q0=np.tile(case.q0, (2, 1)), t_final=0.01,
                       window=None, plant_params=bad)
    twisted = np.stack([row.copy()])
    twisted[0, 4 + 28 * 1 + 22] = 10.0  # joint 1's I_xy, far beyond its I_xx, I_yy: indefinite
    with pytest.raises(ValueError, match=r"plant_params row 0: joint 1: the rotational inertia .* not positive"):
        simulate_batch(case.plant, ctrl, case.reference, q0=case.q0[None], t_final=0.01,
                       window=None, plant_params=twisted)
    moved = np.stack([row.copy()])
    moved[0, 4 + 28 * 3 + 12] += 0.1  # joint 3's placement
    with pytest.raises(ValueError, match=r"model_params row 0: joint 3: the structure"):
        simulate_batch(case.plant, ctrl, case.reference, q0=case.q0[None], t_final=0.01,
                       window=None, model_params=moved)
    from fixedtime.plants import PinocchioRobot
    with pytest.raises(ValueError, match="same parameter layout"):
        simulate_batch([case.plant, PinocchioRobot("ur5")], ctrl, case.reference,
                       q0=np.tile(case.q0, (2, 1)), t_final=0.01, window=None)
