"""The job state machine of service.job_store, transition by transition, and the recoveries of
service.job_queue: every event at every state ends where the table in the store's docstring says,
a flagged job always ends cancelled, and nothing a dead or silent runner leaves behind stays
``running`` or holds a place in the queue.

In-process and fast: the store is a file in tmp_path, the queue runs no drivers. The signals on a
real server are in test_job_signals.py.
"""

from __future__ import annotations

import os
import sqlite3
import subprocess
import sys
import threading
import time

import pytest

from service.job_queue import JobQueue
from service.job_store import MAX_CRASHES, JobStore, QueueFull
from service.settings import Settings

ME = f"server-{os.getpid()}-test"


def _dead_owner() -> str:
    """An owner token naming a process that has exited (its pid is not reused this soon)."""
    child = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True,
                           check=True)
    return f"server-{child.stdout.strip()}-gone"


def _job_in(store: JobStore, state: str) -> str:
    """A job brought to ``state`` by the store's own transitions; ``running+flag`` is running and cancelled."""
    job = store.create("simulate", {}, 1).id
    if state == "queued":
        return job
    if state == "cancelled":
        store.cancel(job)
        return job
    assert store.claim(job, ME)
    if state == "running+flag":
        store.cancel(job)
    elif state in ("done", "failed"):
        assert store.finish(job, state, owner=ME)
    return job


def _where(store: JobStore, job_id: str) -> str:
    job = store.get(job_id)
    return job.state + ("+flag" if job.cancel_requested and job.state == "running" else "")


EVENTS = {
    "claim": lambda store, job: store.claim(job, "server-1-other"),
    "cancel": lambda store, job: store.cancel(job),
    "finish": lambda store, job: store.finish(job, "done", result={}, owner=ME),
    "release": lambda store, job: store.release(job, ME),
    "recover": lambda store, job: store.recover(job, ME),
}
#: state -> event -> state after; the table of service.job_store's docstring.
TRANSITIONS = {
    "queued": {"claim": "running", "cancel": "cancelled", "finish": "queued", "release": "queued", "recover": "queued"},
    "running": {"claim": "running", "cancel": "running+flag", "finish": "done", "release": "queued",
                "recover": "queued"},
    "running+flag": {"claim": "running+flag", "cancel": "running+flag", "finish": "done", "release": "cancelled",
                     "recover": "cancelled"},
    **{final: dict.fromkeys(("claim", "cancel", "finish", "release", "recover"), final)
       for final in ("done", "failed", "cancelled")},
}


@pytest.mark.parametrize("state", list(TRANSITIONS))
def test_every_event_in_every_state_goes_where_the_table_says(tmp_path, state):
    store = JobStore(tmp_path / "jobs.sqlite")
    for event, expected in TRANSITIONS[state].items():
        job = _job_in(store, state)
        EVENTS[event](store, job)
        assert _where(store, job) == expected, (state, event)
        after = store.get(job)
        if after.final:
            assert after.finished is not None and after.owner is None
        if after.state == "queued":
            assert not after.cancel_requested  # a queued job is never flagged


def test_a_flagged_job_is_never_claimed_and_a_queued_one_never_flagged(tmp_path):
    store = JobStore(tmp_path / "jobs.sqlite")
    job = _job_in(store, "running+flag")
    store.release(job, ME)
    assert not store.claim(job, ME) and store.get(job).state == "cancelled"
    # A runner that lost its job (recovered meanwhile) changes nothing with its late transitions.
    job = _job_in(store, "running")
    assert store.recover(job, ME)
    assert not store.finish(job, "done", owner=ME) and store.release(job, ME) == "queued"
    assert store.claim(job, "server-1-other") and not store.finish(job, "done", owner=ME)


def test_cancel_racing_release_always_ends_cancelled(tmp_path):
    """A DELETE and a stop (SIGTERM) at the same moment: whichever transaction comes first, the
    job ends cancelled, never queued with the flag set (which no driver would ever take)."""
    store = JobStore(tmp_path / "jobs.sqlite")
    jobs = [_job_in(store, "running") for _ in range(40)]
    barrier = threading.Barrier(2)

    def race(job, first_cancel):
        def cancel():
            barrier.wait()
            store.cancel(job)

        def release():
            barrier.wait()
            store.release(job, ME)

        threads = [threading.Thread(target=f) for f in ((cancel, release) if first_cancel else (release, cancel))]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()

    for i, job in enumerate(jobs):
        race(job, i % 2 == 0)
    assert {store.get(job).state for job in jobs} == {"cancelled"}


def test_claims_race_and_one_wins(tmp_path):
    store = JobStore(tmp_path / "jobs.sqlite")
    job = store.create("simulate", {}, 1).id
    wins = []
    threads = [threading.Thread(target=lambda i=i: wins.append(store.claim(job, f"server-{i}-x"))) for i in range(8)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert wins.count(True) == 1


def test_the_queue_bound_counts_only_waiting_jobs(tmp_path):
    store = JobStore(tmp_path / "jobs.sqlite")
    first = store.create("simulate", {}, 1, queue_limit=2).id
    store.create("compare", {}, 1, queue_limit=2, lane=("simulate", "compare"))
    with pytest.raises(QueueFull):
        store.create("simulate", {}, 1, queue_limit=2, lane=("simulate", "compare"))
    store.cancel(first)
    store.create("simulate", {}, 1, queue_limit=2, lane=("simulate", "compare"))
    # A flagged row in the queued state (as an earlier version could leave) holds no place either.
    with sqlite3.connect(tmp_path / "jobs.sqlite") as db:
        db.execute("UPDATE jobs SET cancel_requested = 1 WHERE state = 'queued'")
    assert store.waiting(("simulate", "compare")) == 0
    store.create("simulate", {}, 1, queue_limit=1, lane=("simulate", "compare"))


def test_a_store_with_queued_flagged_jobs_is_folded_when_opened(tmp_path):
    path = tmp_path / "jobs.sqlite"
    store = JobStore(path)
    jobs = [store.create("simulate", {}, 1).id for _ in range(2)]
    with sqlite3.connect(path) as db:  # what an earlier version left after a cancel and a SIGTERM
        db.execute("UPDATE jobs SET cancel_requested = 1")
    reopened = JobStore(path)
    assert [reopened.get(job).state for job in jobs] == ["cancelled", "cancelled"]
    assert reopened.get(jobs[0]).finished is not None


def _queue(tmp_path, **settings) -> JobQueue:
    queue = JobQueue(Settings(data_dir=str(tmp_path), **settings))
    queue.store  # noqa: B018 (opens it)
    return queue


def _running_under(queue: JobQueue, owner: str, heartbeat_age: float = 0.0, flagged: bool = False) -> str:
    store = queue.store
    job = store.create("simulate", {}, 1).id
    assert store.claim(job, owner)
    if flagged:
        store.cancel(job)
    with sqlite3.connect(store.path) as db:
        db.execute("UPDATE jobs SET heartbeat = ? WHERE id = ?", (time.time() - heartbeat_age, job))
    return job


def test_a_job_whose_runner_died_is_recovered_at_once(tmp_path):
    queue = _queue(tmp_path)
    dead = _dead_owner()
    plain = _running_under(queue, dead)
    flagged = _running_under(queue, dead, flagged=True)
    queue._recover()
    assert queue.store.get(plain).state == "queued" and queue.store.get(plain).crashes == 1
    assert queue.store.get(flagged).state == "cancelled"


def test_a_silent_runner_loses_its_job_after_the_grace_and_not_before(tmp_path):
    queue = _queue(tmp_path, job_heartbeat_grace_seconds=30)
    alive = f"server-{os.getpid()}-another"  # a live process, but this is not its queue
    fresh = _running_under(queue, alive, heartbeat_age=5)
    silent = _running_under(queue, alive, heartbeat_age=31)
    silent_flagged = _running_under(queue, alive, heartbeat_age=31, flagged=True)
    queue._recover()
    assert [queue.store.get(j).state for j in (fresh, silent, silent_flagged)] == ["running", "queued", "cancelled"]


def test_cancelling_a_job_whose_runner_died_cancels_it_at_once(tmp_path):
    queue = _queue(tmp_path)
    job = _running_under(queue, _dead_owner())
    queue._recovered_at = time.monotonic()  # no recovery pass has seen it yet
    assert queue.cancel(job).state == "cancelled"


def test_a_job_that_keeps_killing_its_runner_fails(tmp_path):
    queue = _queue(tmp_path)
    store = queue.store
    job = store.create("simulate", {}, 1).id
    for crash in range(1, MAX_CRASHES + 1):
        owner = _dead_owner()
        assert store.claim(job, owner)
        queue._recovered_at = float("-inf")
        queue._recover()
        expected = "failed" if crash == MAX_CRASHES else "queued"
        assert store.get(job).state == expected, crash
    assert "not run again" in store.get(job).error
    # Progress between crashes (a sweep's committed runs) is not the mark of a poisonous job.
    sweep = store.create("sweep", {}, 10).id
    for index in range(MAX_CRASHES + 1):
        owner = _dead_owner()
        assert store.claim(sweep, owner)
        store.add_rows(sweep, [(index, {"run_index": index})], owner)
        assert store.recover(sweep, owner)
    assert store.get(sweep).state == "queued"
