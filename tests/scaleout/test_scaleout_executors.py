"""fixedtime.executors without the extras: the chunk mapper against a scripted
executor, chunk sizes against the overhead bound they promise, a process pool
that loses a worker mid-batch, and the names open_executor accepts."""

from __future__ import annotations

import math
from concurrent.futures import Executor, Future
from concurrent.futures.process import BrokenProcessPool

import pytest
from _scaleout_helpers import KillOnce, assert_same_batch, batch_case, pid_alive

from fixedtime import executors
from fixedtime.executors import (SECONDS_PER_STEP_DOF, ProcessPool, WorkerLost, chunk_size_for, map_chunks,
                                 open_executor, worker_died)


class Scripted(Executor):
    """Runs calls at once, in reverse order of submission (results arrive out of
    order); ``fail[(chunk_arg, attempt)]`` is an exception to set instead."""

    def __init__(self, fail=None):
        self.fail = fail or {}
        self.attempts = {}
        self.calls = []

    def submit(self, fn, /, *args):
        key = args[0]
        k = self.attempts[key] = self.attempts.get(key, -1) + 1
        self.calls.append(key)
        f = Future()
        if (key, k) in self.fail:
            f.set_exception(self.fail[(key, k)])
        else:
            f.set_result(fn(*args))
        return f


def _square(x):
    return x * x


class KilledWorker(Exception):  # same name as Dask's: recognised by name
    pass


def test_results_in_chunk_order_and_on_result_sees_each_once():
    seen = []
    got = map_chunks(Scripted(), _square, [(i,) for i in range(7)], on_result=lambda i, r: seen.append((i, r)))
    assert got == [i * i for i in range(7)]
    assert sorted(seen) == [(i, i * i) for i in range(7)]


def test_a_chunk_whose_worker_died_is_resubmitted_until_it_succeeds():
    ex = Scripted(fail={(3, 0): BrokenProcessPool("gone"), (3, 1): KilledWorker("again"), (5, 0): BrokenProcessPool()})
    got = map_chunks(ex, _square, [(i,) for i in range(6)], retries=2)
    assert got == [i * i for i in range(6)]
    assert ex.calls.count(3) == 3 and ex.calls.count(5) == 2 and ex.calls.count(0) == 1


def test_retries_are_bounded_with_a_clear_error():
    ex = Scripted(fail={(1, k): BrokenProcessPool("gone") for k in range(5)})
    with pytest.raises(WorkerLost, match=r"chunk 1 of 3 lost its worker 3 times .*after 2 resubmissions"):
        map_chunks(ex, _square, [(0,), (1,), (2,)], retries=2)
    assert ex.calls.count(1) == 3


def test_an_error_of_the_chunk_itself_is_not_retried():
    ex = Scripted(fail={(2, 0): ZeroDivisionError("bad chunk")})
    with pytest.raises(ZeroDivisionError, match="bad chunk"):
        map_chunks(ex, _square, [(i,) for i in range(4)])
    assert ex.calls.count(2) == 1


def test_worker_death_classification():
    assert worker_died(BrokenProcessPool()) and worker_died(KilledWorker())
    assert not worker_died(ValueError()) and not worker_died(RuntimeError("KilledWorker"))


@pytest.mark.parametrize("kw, word", [({"retries": -1}, "retries"), ({"retries": 1.5}, "retries"),
                                      ({"on_result": 3}, "on_result")])
def test_bad_map_arguments_name_themselves(kw, word):
    with pytest.raises((ValueError, TypeError), match=word):
        map_chunks(None, _square, [(1,)], **kw)


def test_chunks_must_be_argument_tuples():
    with pytest.raises(TypeError, match=r"chunks\[1\]"):
        map_chunks(None, _square, [(1,), 2])


@pytest.mark.parametrize("runs, steps, dof, workers, overhead", [
    (10_000, 10_000, 2, 2, 0.02), (100_000, 25_000, 2, 64, 0.05), (50, 500, 2, 8, 0.02),
    (1_000_000, 1_000, 6, 200, 0.01), (3, 100, 1, 1, 0.5)])
def test_chunk_size_keeps_the_modelled_overhead_within_five_percent(runs, steps, dof, workers, overhead):
    size = chunk_size_for(runs, steps, dof, workers=workers, overhead_s=overhead)
    assert 1 <= size <= runs
    run_cost = steps * dof * SECONDS_PER_STEP_DOF
    if size < runs:  # a whole-batch chunk is the least overhead there is
        assert overhead / (size * run_cost) <= 0.05 + 1e-12
    # no larger than needed for 1 % overhead, unless the batch is too small to spread
    aim = math.ceil(overhead / (0.01 * run_cost))
    assert size <= max(aim, math.ceil(overhead / (0.05 * run_cost)))


def test_chunk_size_spreads_a_cheap_batch_over_the_workers():
    # 1 us of overhead on 10 s runs: the bound allows 1-run chunks; 4 chunks per worker then decide
    assert chunk_size_for(800, 10_000, 2, workers=4, overhead_s=1e-6) == 1
    assert chunk_size_for(800, 10_000, 2, workers=4, overhead_s=0.02, target_share=0.05) == \
        math.ceil(0.02 / (0.05 * 10_000 * 2 * SECONDS_PER_STEP_DOF))


@pytest.mark.parametrize("kw, word", [({"runs": 0}, "runs"), ({"dof": 1.5}, "dof"), ({"workers": 0}, "workers"),
                                      ({"overhead_s": float("nan")}, "overhead_s"), ({"max_share": 1.0}, "share")])
def test_bad_chunk_size_arguments_name_themselves(kw, word):
    base = dict(runs=10, steps=10, dof=2)
    base.update(kw)
    with pytest.raises(ValueError, match=word):
        chunk_size_for(**base)


def test_process_pool_loses_a_worker_mid_batch_and_the_batch_is_complete(tmp_path):
    run = batch_case()
    ref = run()
    with ProcessPool(2) as pool:
        killer = KillOnce(pool, tmp_path / "killed", at=2)
        got = run(executor=killer, chunk_size=2)
        assert pool.respawns == 1
    pid = killer.killed_pid()
    assert not pid_alive(pid)
    assert killer.submissions > 6  # 6 chunks, the lost one(s) submitted again
    assert_same_batch(ref, got)


def test_a_plain_process_pool_that_broke_gives_a_clear_error(tmp_path):
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    run = batch_case(runs=4)
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        with pytest.raises(WorkerLost, match="fixedtime.executors.ProcessPool"):
            run(executor=KillOnce(pool, tmp_path / "killed", at=0), chunk_size=2)


def test_open_executor_names_and_addresses():
    with open_executor("none") as ex:
        assert ex is None
    with pytest.raises(ValueError, match="process|none|dask|ray"):
        with open_executor("mpi"):
            pass
    with pytest.raises(ValueError, match="address"):
        with open_executor("process", address="tcp://127.0.0.1:8786"):
            pass
    with pytest.raises(ValueError, match="workers"):
        with open_executor("process", workers=0):
            pass


def test_open_process_executor_runs_a_batch_like_in_process():
    run = batch_case(runs=5)
    with open_executor("process", workers=2) as ex:
        assert executors.worker_count(ex) == 2
        got = run(executor=ex)
    assert_same_batch(run(), got)


def test_read_only_arrays_reach_a_ray_task_writable_and_unchanged():
    # what Ray's object store hands a task: read-only views, here inside a dict and a frozen dataclass
    import dataclasses

    import numpy as np

    @dataclasses.dataclass(frozen=True)
    class Box:
        a: np.ndarray
        k: int

    ro = np.arange(6.0).reshape(2, 3)
    ro.flags.writeable = False
    args = ({"x": ro, "box": Box(ro, 3), "n": [ro, 1]},)
    got = executors._writable(args)
    x, box, lst = got[0]["x"], got[0]["box"], got[0]["n"]
    for arr in (x, box.a, lst[0]):
        assert arr.flags.writeable and np.array_equal(arr, ro)
    assert box.k == 3 and not ro.flags.writeable
    rw = np.ones(3)
    assert executors._writable((rw,))[0] is rw  # writable arrays are not copied
