"""Batches on a local Ray instance (2 CPUs, worker processes) against the
in-process batch, bit for bit; a worker killed mid-batch loses nothing."""

from __future__ import annotations

import pytest
from _scaleout_helpers import KillOnce, assert_same_batch, batch_case, pid_alive

from fixedtime import executors


def test_ray_batch_equals_in_process_bit_for_bit(ray_session):
    run = batch_case()
    ex = executors.RayExecutor()
    assert executors.worker_count(ex) == 2
    assert_same_batch(run(), run(executor=ex, chunk_size=3))


def test_ray_worker_killed_mid_batch_is_resubmitted_by_map_chunks(ray_session, tmp_path):
    # max_retries=0: Ray does not re-run the task itself, so the resubmission is map_chunks'
    run = batch_case()
    ref = run()
    killer = KillOnce(executors.RayExecutor(max_retries=0), tmp_path / "killed", at=2)
    got = run(executor=killer, chunk_size=2)
    assert not pid_alive(killer.killed_pid())
    assert killer.submissions == 6 + 1
    assert_same_batch(ref, got)


def test_ray_executor_errors_of_a_chunk_reach_the_caller(ray_session):
    def boom(x):
        raise ValueError(f"bad chunk {x}")

    with pytest.raises(ValueError, match="bad chunk 1"):
        executors.map_chunks(executors.RayExecutor(), boom, [(1,)])


def test_open_executor_ray_uses_the_running_instance_and_leaves_it_open(ray_session):
    run = batch_case(runs=4)
    with executors.open_executor("ray") as ex:
        assert isinstance(ex, executors.RayExecutor)
        got = run(executor=ex, chunk_size=2)
    assert ray_session.is_initialized()
    assert_same_batch(run(), got)
