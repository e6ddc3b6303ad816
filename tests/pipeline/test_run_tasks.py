"""pipeline.execute.stages.run_tasks: the client's list scheduling of a stage's tasks on real workers.

A task is submitted once its inputs are there and a worker thread is free for it, the highest
priority first: so a chain's next task runs on whichever worker is free, never queued behind
another chain's long task, and a failure stops the stage without submitting what depends on it.
"""

from __future__ import annotations

import os
import time

import pytest

from pipeline.errors import SegmentFailed
from pipeline.execute.stages import run_tasks
from pipeline.stages.base import After, Task


def step(previous, name: str, seconds: float):
    """A chain's task: waits ``seconds``; returns its name, its worker's pid, when it started and
    ended, and the names of the chain so far."""
    start = time.time()
    time.sleep(seconds)
    chain = (previous or {}).get("chain", ())
    return {"name": name, "pid": os.getpid(), "start": start, "end": time.time(), "chain": (*chain, name)}


def fails(previous, name: str, seconds: float):
    raise ValueError(f"{name} fails on purpose")


def chains(spec: dict[str, list[float]], failing: tuple[str, ...] = ()) -> list[Task]:
    """Tasks of chains named by ``spec`` (chain -> the seconds of its tasks), chain by chain; a
    chain's k-th task receives the (k-1)-th's result and has the priority the sweep's tasks have,
    the number of tasks its chain has left. The tasks named in ``failing`` raise."""
    out = []
    for chain, secs in spec.items():
        prev = None
        for k, s in enumerate(secs):
            name = f"{chain}{k}"
            out.append(Task(name, fails if name in failing else step, (prev, name, s), f"task {name}", len(secs) - k))
            prev = After(name)
    return out


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        with Client(cluster) as c:
            c.wait_for_workers(2)
            yield c


def test_results_come_in_task_order_each_chain_receiving_its_predecessor(client):
    tasks = chains({"a": [0.0, 0.0, 0.0], "b": [0.0, 0.0]})
    seen = []
    results, keys = run_tasks(client, tasks, seen.append)
    assert [r["name"] for r in results] == ["a0", "a1", "a2", "b0", "b1"]
    assert results[2]["chain"] == ("a0", "a1", "a2") and results[4]["chain"] == ("b0", "b1")
    assert sorted(r["name"] for r in seen) == sorted(r["name"] for r in results)
    assert len(keys) == len(tasks)


def test_every_chain_starts_before_any_chain_takes_its_second_step(client):
    """Three chains of two on two workers, a0 and b0 first: a0 ends first and frees one thread while
    b0 runs on for 1.3 s more, with c0 (2 tasks left in its chain) and a1 (1 left) both ready. c0
    takes the thread, and a1 the one c0 frees 0.2 s later. (With a0 and b0 ending at once, c0 and a1
    would be handed out together and could start in either order.)"""
    results, _ = run_tasks(client, chains({"a": [0.2, 0.2], "b": [1.5, 0.2], "c": [0.2, 0.2]}), lambda r: None)
    by = {r["name"]: r for r in results}
    assert by["a0"]["end"] <= by["c0"]["start"] < by["a1"]["start"], by


def test_a_task_goes_to_a_worker_only_when_a_thread_is_free_there(client):
    """No task waits on a worker behind another: each worker holds at most one task at a time (its one
    thread), so a chain's next task goes to whichever worker is free, never queued behind another
    chain's long task on the worker that ran its predecessor. (Submitted all at once as linked
    futures, the three chain heads were assigned at once, two to one worker.)"""
    import threading

    most, stop = [0], threading.Event()

    def watch():
        while not stop.is_set():
            most[0] = max([most[0], *map(len, client.processing().values())])
            time.sleep(0.02)

    watcher = threading.Thread(target=watch)
    watcher.start()
    try:
        results, _ = run_tasks(client, chains({"x": [0.3] * 3, "long": [1.5], "y": [0.3] * 3}), lambda r: None)
    finally:
        stop.set()
        watcher.join()
    assert most[0] == 1, f"a worker held {most[0]} tasks at once"
    by = {r["name"]: r for r in results}
    slow = by["long0"]
    beside = [r for r in results if r["name"] != "long0" and r["start"] < slow["end"] and r["end"] > slow["start"]]
    assert beside and all(r["pid"] != slow["pid"] for r in beside)  # the other worker ran them meanwhile


def test_a_failed_task_is_named_and_what_receives_it_is_never_submitted(client):
    tasks = chains({"a": [0.0, 0.0, 0.0]}, failing=("a1",))
    seen = []
    with pytest.raises(SegmentFailed, match="task a1") as err:
        run_tasks(client, tasks, seen.append)
    assert isinstance(err.value.__cause__, ValueError)
    assert [r["name"] for r in seen] == ["a0"]  # a2 was never run
