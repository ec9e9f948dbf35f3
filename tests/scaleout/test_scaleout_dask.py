"""Batches and a certificate on a local Dask cluster (2 worker processes) against
the in-process computation, bit for bit; a worker killed mid-batch loses nothing."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
from _scaleout_helpers import KillOnce, assert_same_batch, batch_case, pid_alive
from conftest import need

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


_HEARTBEAT_SCRIPT = '''
import logging
from fixedtime.executors import open_executor

def report():
    # what a worker logs when its heartbeat meets the scheduler closing, and another error
    logging.getLogger("distributed.worker").error("Failed to communicate with scheduler during heartbeat.")
    logging.getLogger("distributed.worker").error("another error of the worker")
    return 1

if __name__ == "__main__":
    with open_executor("dask", workers=1) as ex:
        print(ex.submit(report).result())
'''


def test_a_workers_heartbeat_meeting_the_closing_scheduler_is_not_printed(tmp_path):
    # a SIGTERM test caught it once: the local cluster's scheduler closed while a worker's
    # periodic heartbeat was on its way, and the worker printed a traceback after the
    # command's last line. The workers of a cluster the executor starts drop that one report;
    # their other errors still reach the command's stderr.
    need("distributed", "dask")
    script = tmp_path / "heartbeat.py"
    script.write_text(_HEARTBEAT_SCRIPT)
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=180, cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.strip() == "1", r.stderr
    assert "another error of the worker" in r.stderr
    assert "Failed to communicate with scheduler" not in r.stderr, r.stderr
