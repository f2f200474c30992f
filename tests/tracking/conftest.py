"""What the race tests share: real processes released at one barrier."""

import multiprocessing
from collections.abc import Callable
from multiprocessing.context import BaseContext

# What the racers import, loaded once in multiprocessing's fork server: each racer is a fork of that server (a
# process of its own, racing on a real store), started in milliseconds instead of the seconds a spawned
# interpreter takes to import MLflow and Optuna again. The server never runs test code, so no racer inherits a
# store, a connection or a cache from another.
PRELOAD = ["mlflow", "optuna", "stewart.tracking.store", "stewart.tracking.datasets", "stewart.deploy.registry",
           "stewart.study.sweep"]  # fmt: skip


def racing_context() -> BaseContext:
    """The multiprocessing context racers start in: forks of a fork server that has :data:`PRELOAD` loaded."""
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(PRELOAD)
    return context


def released_at_a_barrier(target: Callable[..., None], workers: int, *args: object) -> tuple[list, list]:
    """Run ``target(*args, barrier, failures, found)`` in `workers` processes sharing one barrier (which `target`
    waits at before each racing call) and two lists; check that each exited 0, return (failures, found)."""
    context = racing_context()
    with context.Manager() as manager:
        barrier, failures, found = manager.Barrier(workers), manager.list(), manager.list()
        processes = [context.Process(target=target, args=(*args, barrier, failures, found)) for _ in range(workers)]
        for process in processes:
            process.start()
        for process in processes:
            process.join(timeout=180)
        assert [p.exitcode for p in processes] == [0] * workers
        return list(failures), list(found)
