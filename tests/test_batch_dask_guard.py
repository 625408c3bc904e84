"""A Dask cluster without workers fails the batch after DaskPool.NO_WORKER_LIMIT seconds
instead of leaving it waiting forever."""
import time

import pytest

from flexfmu.batch.pool import DaskPool


class _Client:
    def __init__(self, workers):
        self.workers = workers

    def scheduler_info(self):
        return {"workers": self.workers}


def _pool(workers):
    pool = DaskPool.__new__(DaskPool)          # no cluster: only the guard's state
    pool._client, pool._futures, pool.description = _Client(workers), {object(): None}, "Dask LocalCluster"
    pool.NO_WORKER_LIMIT = 0.01
    return pool


def test_no_worker_for_longer_than_the_limit_is_an_error():
    pool = _pool({})
    pool._check_workers()                       # the first time without a worker starts the clock
    time.sleep(0.02)
    with pytest.raises(RuntimeError, match=r"no worker for .* while 1 members wait"):
        pool._check_workers()


def test_a_worker_resets_the_clock():
    pool = _pool({})
    pool._check_workers()
    time.sleep(0.02)
    pool._client.workers = {"tcp://127.0.0.1:1": {}}
    pool._check_workers()                       # a worker is back: no error, clock cleared
    assert pool._no_worker_since is None
