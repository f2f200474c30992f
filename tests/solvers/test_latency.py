"""Measuring streaming steps side by side: the calls take turns step by step, each on its own steps in order, and
each gets its median and p99."""

from stewart.solvers.latency import paired_latency_us


def test_paired_calls_take_turns_on_their_own_steps_and_each_gets_its_median_and_p99():
    order = []
    calls = [lambda step: order.append(("a", step)), lambda step: order.append(("b", step))]
    measured = paired_latency_us(calls, [[1, 2, 3], [10, 20, 30]], repeats=2)
    assert order[:2] == [("a", 1), ("b", 10)]  # each compiled once, before timing
    timed = [("a", 1), ("b", 10), ("a", 2), ("b", 20), ("a", 3), ("b", 30)]
    assert order[2:] == timed * 2
    assert len(measured) == 2
    for median, p99 in measured:
        assert 0 < median <= p99
