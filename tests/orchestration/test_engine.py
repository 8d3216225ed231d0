"""The engine: every task once, results by index, what a worker keeps between tasks."""

from __future__ import annotations

import os

import pytest

from nacpg_cosim.orchestration.engine import Engine, worker_cache


def square_with_worker(x: int) -> tuple[int, int, int]:
    made = worker_cache("made", lambda: [os.getpid()])
    made.append(x)  # the same list for every task on this worker
    return x * x, made[0], len(made)


def fail_on_three(x: int) -> int:
    if x == 3:
        raise ValueError("three")
    return x


@pytest.fixture(scope="module")
def engine():
    with Engine(workers=2) as started:
        yield started


def test_every_task_runs_once_and_workers_keep_what_they_made(engine):
    assert engine.workers == 2
    results = dict(engine.map(square_with_worker, range(40)))
    assert sorted(results) == list(range(40)) and all(results[x][0] == x * x for x in results)
    pids = {pid for _, pid, _ in results.values()}
    assert 1 <= len(pids) <= 2
    for pid in pids:  # a worker's cache grows by one per task it ran: it was made once
        counts = sorted(count for _, owner, count in results.values() if owner == pid)
        assert counts == list(range(counts[0], counts[0] + len(counts)))


def test_a_failing_task_raises_its_exception(engine):
    with pytest.raises(ValueError, match="three"):
        dict(engine.map(fail_on_three, range(6)))


def test_zero_workers_are_refused():
    with pytest.raises(ValueError, match="at least one worker"):
        Engine(workers=0)
