"""What the race tests share: real processes released at one barrier."""

from collections.abc import Callable

from tests.conftest import forked_context


def released_at_a_barrier(target: Callable[..., None], workers: int, *args: object) -> tuple[list, list]:
    """Run ``target(*args, barrier, failures, found)`` in `workers` processes sharing one barrier (which `target`
    waits at before each racing call) and two lists; check that each exited 0, return (failures, found)."""
    context = forked_context()
    with context.Manager() as manager:
        barrier, failures, found = manager.Barrier(workers), manager.list(), manager.list()
        processes = [context.Process(target=target, args=(*args, barrier, failures, found)) for _ in range(workers)]
        for process in processes:
            process.start()
        for process in processes:
            process.join(timeout=180)
        assert [p.exitcode for p in processes] == [0] * workers
        return list(failures), list(found)
