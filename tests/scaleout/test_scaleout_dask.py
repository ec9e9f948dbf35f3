"""Batches and a certificate on a local Dask cluster (2 worker processes) against
the in-process computation, bit for bit; a worker killed mid-batch loses nothing."""

from __future__ import annotations

import numpy as np
from _scaleout_helpers import KillOnce, assert_same_batch, batch_case, pid_alive

from fixedtime import executors


def test_dask_batch_equals_in_process_bit_for_bit(dask_executor):
    run = batch_case()
    assert executors.worker_count(dask_executor) == 2
    assert_same_batch(run(), run(executor=dask_executor, chunk_size=3))
    assert_same_batch(run(), run(executor=dask_executor))  # chunk size from the cost of a run


def test_dask_worker_killed_mid_batch_loses_nothing(dask_executor, tmp_path):
    run = batch_case()
    ref = run()
    killer = KillOnce(dask_executor, tmp_path / "killed", at=2)
    got = run(executor=killer, chunk_size=2)
    pid = killer.killed_pid()
    assert not pid_alive(pid)  # a worker process really died; its nanny started a new one
    assert_same_batch(ref, got)


def test_certify_through_dask_equals_in_process(dask_executor):
    from fixedtime.studies.certify import CertifySettings, certify

    s = CertifySettings(samples=6, closed_loop_samples=6, seed=3, t_final=1.0, chunk_size=2, reduced_chunk_size=3,
                        configs=("ftnsm", "ctc"), sigma_band=0.5, dt_check_runs=0, continuous_samples=0,
                        radius_directions=0)
    here = certify(settings=s, figures=False)
    there = certify(settings=s, executor=dask_executor, threads=1, figures=False)
    assert there.computed_chunks == here.computed_chunks == 2 * 3 + 3 * 2
    assert set(there.data) == set(here.data)
    for k, v in here.data.items():
        np.testing.assert_array_equal(there.data[k], v, err_msg=k)


def test_robustness_sweep_through_dask_equals_in_process(dask_executor):
    from fixedtime.studies.robustness import SweepConfig, run_sweeps

    cfg = SweepConfig(t_final=1.0, window=(0.5, 1.0), seeds=2, torque_limits=(20.0,), noise_q=(1e-3,),
                      factors=("torque_limit", "noise_q"))
    here = run_sweeps(cfg)
    there = run_sweeps(cfg, executor=dask_executor)
    assert len(here) == len(there) > 0
    for a, b in zip(here, there):
        assert set(a) == set(b)
        for k in a:
            np.testing.assert_array_equal(np.asarray(a[k]), np.asarray(b[k]), err_msg=k)
