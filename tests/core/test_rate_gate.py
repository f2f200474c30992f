"""The rate estimator after NR whose gate remembers: a stream is the batch, nothing reads the future, the memory is
the exponentially weighted mean it claims, the gate's weights are a softmax over the full members, the bank
is the FIRs it holds, and its guard holds exactly what the guard's spec holds, in a stream as in a batch."""

import dataclasses
import itertools

import numpy as np
import pytest

from stewart.core.errors import CorruptFileError
from stewart.core.npz import read_npz, write_npz
from stewart.core.rate_gate import RateGate
from stewart.core.rate_gate_parts import GATE_KINDS, HEAD, decays, savgol_taps
from stewart.core.rate_guard import GUARD_PERSIST, GUARD_SPAN, Guard
from stewart.core.sensors import causal_savgol
from stewart.core.window_filter import FIRFilter

DT = 0.02
LENGTHS = (5, 9, 17)
TAUS = {"accel": (0.1, 0.5, 2.0), "residual": (0.2, 1.0)}  # s


def random_correction(rng, window: int, hidden: int = 6) -> dict[str, np.ndarray]:
    """A random correction over `window` poses, large enough to move every estimate."""
    arrays = {"c_mean": rng.normal(size=(6, window + 1)) * 1e-3, "c_std": rng.uniform(0.01, 0.1, (6, window + 1))}
    arrays |= {"c_w1": rng.normal(size=(hidden, window + 7)) * 0.3, "c_b1": rng.normal(size=hidden)}
    arrays |= {"c_w2": rng.normal(size=(hidden, hidden)) * 0.3, "c_b2": rng.normal(size=hidden)}
    return arrays | {"c_w3": rng.normal(size=(2, hidden)), "c_b3": rng.normal(size=2), "c_scale": np.full((2, 6), 0.1)}


def random_gate(rng, lengths=LENGTHS, hidden=8, every=3, logits=1.0, recurrent=False, correction=0,
                ages=False, guard=False) -> RateGate:  # fmt: skip
    """A bank of random FIRs and a random gate, an MLP or a GRU (its last layer scaled by `logits`), reading the
    memory's ages too if `ages`, with a random correction over the last `correction` poses (0: none), and with
    `guard` a guard whose caps hold most of its estimates."""
    k = len(lengths)
    taps = rng.normal(size=(2, 6, sum(lengths)))
    stats = 5
    inputs = k * stats + 6 + (stats if ages else 0)
    gate = {"mean": rng.normal(size=(6, k * stats)), "std": rng.uniform(0.5, 2.0, size=(6, k * stats))}
    if recurrent:
        gate |= {"wi": rng.normal(size=(3 * hidden, inputs)) * 0.3, "bi": rng.normal(size=3 * hidden)}
        gate |= {"wh": rng.normal(size=(3 * hidden, hidden)) * 0.3, "bh": rng.normal(size=3 * hidden)}
    else:
        gate |= {"w1": rng.normal(size=(hidden, inputs)) * 0.3, "b1": rng.normal(size=hidden)}
        gate |= {"w2": rng.normal(size=(hidden, hidden)) * 0.3, "b2": rng.normal(size=hidden)}
    gate |= {"w3": rng.normal(size=(2 * k, hidden)) * logits, "b3": rng.normal(size=2 * k) * logits}
    gate |= random_correction(rng, correction) if correction else {}
    names = tuple(f"m/{n}" for n in lengths)
    kind = "recurrent" if recurrent else "memory"
    held = Guard(DT, np.full(6, 1e-5), np.full((2, 6), 0.05)) if guard else None
    return RateGate(DT, np.array(lengths), taps, TAUS, names, gate, every, gate_kind=kind, ages=ages, guard=held)


KINDS = pytest.mark.parametrize(
    "kind",
    [
        {},
        {"recurrent": True, "every": 5},
        {"correction": 12},
        {"recurrent": True, "every": 5, "correction": 12},
        {"ages": True},
        {"recurrent": True, "every": 5, "ages": True},
        {"correction": 12, "guard": True},
    ],
    ids=[
        "memory",
        "recurrent",
        "memory+correction",
        "recurrent+correction",
        "memory+ages",
        "recurrent+ages",
        "memory+correction+guard",
    ],
)  # the gate's two kinds, each bare, corrected and reading its memory's ages, and one guarded; a recurrent gate's
# first step is a regular one


def motion(rng, n=2, steps=120) -> np.ndarray:
    t = np.arange(steps) * DT
    return 0.05 * np.sin(2 * np.pi * rng.uniform(0.2, 2.0, (n, 1, 6)) * t[:, None]) + rng.normal(0, 1e-5, (n, steps, 6))


@KINDS
def test_one_pose_at_a_time_gives_the_batch_to_1e_9(kind, rng):
    gate = random_gate(rng, **kind)
    poses = motion(rng)
    rate, accel = gate.apply(poses)
    stepper = gate.stepper()
    streamed = np.array([np.concatenate(stepper.push(p)) for p in poses[1]])
    np.testing.assert_allclose(streamed, np.concatenate([rate[1], accel[1]], axis=-1), rtol=0, atol=1e-9)


@KINDS
def test_no_estimate_reads_a_later_pose(kind, rng):
    gate = random_gate(rng, **kind)
    poses = motion(rng, n=1)
    changed = poses.copy()
    changed[0, 70:] += rng.normal(0, 1e-2, (50, 6))
    for before, after in zip(gate.apply(poses), gate.apply(changed), strict=True):
        np.testing.assert_array_equal(before[0, :70], after[0, :70])
        assert not np.allclose(before[0, 70:], after[0, 70:])


def held_at_caps(bare, reference, caps, persist) -> tuple[np.ndarray, np.ndarray]:
    """The guard's hold, value by value (the spec): an estimate (T, 2, 6) whose value has lain beyond ±caps (2, 6)
    of `reference` (T, 2, 6) for `persist` samples in a row or more is held at its cap; and the rows (T,) held."""
    out, held, runs = bare.copy(), np.zeros(len(bare), dtype=bool), np.zeros((2, 6), dtype=int)
    for t in range(len(bare)):
        for q in range(2):
            for d in range(6):
                gap = bare[t, q, d] - reference[t, q, d]
                runs[q, d] = 0 if abs(gap) <= caps[q, d] else runs[q, d] + 1
                if runs[q, d] >= persist:
                    out[t, q, d] = reference[t, q, d] + np.sign(gap) * caps[q, d]
                    held[t] = True
    return out, held


@pytest.mark.parametrize("persist", [1, GUARD_PERSIST])
def test_a_guarded_estimate_is_the_bare_one_held_at_its_caps_of_the_reference_after_persist_samples_beyond(
    persist, rng
):
    bare = random_gate(rng, correction=12)
    poses = motion(rng, steps=300)
    plain = np.stack(bare.apply(poses), axis=-2)
    unbounded = Guard(DT, np.full(6, 1e-5), np.full((2, 6), np.inf))
    reference = unbounded.reference(poses)
    caps = np.quantile(np.abs(plain - reference).reshape(-1, 2, 6), 0.8, axis=0)  # a fifth of the values beyond
    guarded = dataclasses.replace(bare, guard=dataclasses.replace(unbounded, caps=caps, persist=persist))
    rate, accel, held = guarded.flagged(poses)
    for n in range(len(poses)):
        expected, expected_held = held_at_caps(plain[n], reference[n], caps, persist)
        np.testing.assert_allclose(np.stack([rate[n], accel[n]], axis=-2), expected, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(held[n], expected_held)
    assert 0 < held.sum() < held.size


def test_a_guarded_stream_pushed_in_pieces_is_the_batch(rng):
    gate = random_gate(rng, correction=12, guard=True)
    poses = motion(rng, n=1, steps=300)[0]
    rate, accel, held = gate.flagged(poses[None])
    stepper, out = gate.stepper(), np.empty((len(poses), 2, 6))
    cuts = [0, 1, 2, 3, 40, GUARD_SPAN + 3, 180, 181, 300]  # the start-up a pose at a time, then across the ring
    streamed = np.concatenate([stepper.run(poses[a:b], out[a:b]) for a, b in itertools.pairwise(cuts)])
    np.testing.assert_array_equal(streamed, held[0])
    np.testing.assert_allclose(out, np.stack([rate[0], accel[0]], axis=-2), rtol=0, atol=1e-9)
    assert held.any()


def test_the_memory_is_the_bias_corrected_exponentially_weighted_mean_of_each_members_squares(rng):
    gate = random_gate(rng)
    poses = motion(rng, n=1)
    estimates, features = gate.bank_features(poses)  # every step
    k, n = 1, LENGTHS[1]  # member 1, full from step n - 1 on
    accel = estimates[0, n - 1 :, k, 1]  # (T', 6)
    for s, beta in enumerate(decays(gate.taus["accel"], DT)):
        weights = beta ** np.arange(len(accel))[::-1]
        direct = (weights[:, None] * accel**2).sum(axis=0) / weights.sum()  # at the last step
        np.testing.assert_allclose(np.exp(features[0, -1, :, k, s]) - 1e-12, direct, rtol=1e-9)
    pose, rate = poses[0, n - 1 :], estimates[0, n - 1 :, k, 0]
    residual = pose[1:] - (pose[:-1] + DT * rate[:-1] + 0.5 * DT**2 * accel[:-1])  # constant acceleration
    for s, beta in enumerate(decays(gate.taus["residual"], DT)):
        weights = beta ** np.arange(len(residual))[::-1]
        direct = (weights[:, None] * residual**2).sum(axis=0) / weights.sum()
        np.testing.assert_allclose(np.exp(features[0, -1, :, k, 3 + s]) - 1e-18, direct, rtol=1e-7)
    assert (features[0, : n - 1, :, k] == 0).all()  # nothing before the member is full


def test_each_member_is_the_fir_it_holds_with_or_without_the_memory_beside_it(rng):
    gate = random_gate(rng)
    poses = motion(rng)
    estimates = gate.bank_estimates(poses)
    np.testing.assert_array_equal(estimates, gate.bank_features(poses)[0])
    for k, (start, n) in enumerate(zip(gate.starts, gate.lengths, strict=True)):
        taps = gate.taps[..., start : start + n]
        fir = FIRFilter(DT, 5, 2, rate_weights=taps[0], accel_weights=taps[1])
        rate, accel = fir.apply(poses)
        np.testing.assert_allclose(estimates[:, n - 1 :, k, 0], rate[:, n - 1 :], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(estimates[:, n - 1 :, k, 1], accel[:, n - 1 :], rtol=1e-9, atol=1e-12)


def test_the_gates_weights_are_a_softmax_over_the_full_members_only(rng):
    gate = random_gate(rng, every=1)
    stepper = gate.stepper()
    for count, pose in enumerate(motion(rng, n=1)[0, :30], start=1):
        stepper.push(pose)
        weights = stepper.state.weights  # (2, 6, K)
        if count >= LENGTHS[0]:
            np.testing.assert_allclose(weights.sum(axis=-1), 1.0, rtol=1e-12)
            assert (weights[..., np.array(LENGTHS) > count] == 0).all()
            assert (weights[..., np.array(LENGTHS) <= count] > 0).all()


def test_a_gate_that_reads_its_memorys_ages_reads_one_minus_each_decay_to_the_pose_count(rng):
    gate = random_gate(rng, every=1, ages=True, logits=3.0)
    w1 = np.zeros_like(gate.gate["w1"])
    w1[:, -5:] = rng.normal(size=(w1.shape[0], 5))  # the gate sees the ages alone: its weights are theirs
    aged = dataclasses.replace(gate, gate=gate.gate | {"w1": w1})
    assert aged.n_ages == 5
    taus = aged.all_taus
    stepper = aged.stepper()
    g = aged.gate
    for count, pose in enumerate(motion(rng, n=1)[0, :40], start=1):
        stepper.push(pose)
        if count < LENGTHS[0]:
            continue
        ages = 1.0 - np.exp(-count * DT / taus)
        body = _silu(g["w2"] @ _silu(w1[:, -5:] @ ages + g["b1"]) + g["b2"])
        logits = (g["w3"] @ body + g["b3"]).reshape(2, -1)
        full = np.array(LENGTHS) <= count
        expected = np.where(full, np.exp(logits - logits[:, full].max(axis=1, keepdims=True)), 0.0)
        expected /= expected.sum(axis=1, keepdims=True)
        for d in range(6):  # every DOF alike: its one-hot has no weight
            np.testing.assert_allclose(stepper.state.weights[:, d], expected, rtol=1e-9, err_msg=f"pose {count}")


def test_identical_members_give_the_member_whatever_the_gate_says(rng):
    gate = random_gate(rng, lengths=(9, 9), logits=5.0)
    same = np.concatenate([gate.taps[..., :9]] * 2, axis=-1)
    twins = RateGate(DT, gate.lengths, same, gate.taus, gate.members, gate.gate, 1)
    poses = motion(rng)
    fir = FIRFilter(DT, 5, 2, rate_weights=same[0, :, :9], accel_weights=same[1, :, :9])
    for ours, theirs in zip(twins.apply(poses), fir.apply(poses), strict=True):
        np.testing.assert_allclose(ours[:, 8:], theirs[:, 8:], rtol=1e-9, atol=1e-12)


def test_before_the_shortest_member_is_full_a_quadratic_fit_over_every_pose_so_far_stands_in(rng):
    gate = random_gate(rng)
    poses = motion(rng)
    ours = gate.apply(poses)
    theirs = causal_savgol(poses, DT, LENGTHS[0], 2)  # its start-up is a fit over every sample so far
    for a, b in zip(ours, theirs, strict=True):
        np.testing.assert_allclose(a[:, : LENGTHS[0] - 1], b[:, : LENGTHS[0] - 1], rtol=1e-9, atol=1e-12)


@KINDS
def test_a_saved_estimator_reads_back_and_estimates_alike(kind, rng, tmp_path):
    gate = random_gate(rng, **kind)
    path = gate.save(tmp_path / "gate.npz", resolution_um=10.0)
    back = RateGate.read(path)
    assert back.meta["resolution_um"] == 10.0
    assert back.members == gate.members
    assert back.gate_every == gate.gate_every
    assert (back.gate_kind, back.memory_kind, back.ages) == (gate.gate_kind, gate.memory_kind, gate.ages)
    assert back.taus == gate.taus
    assert back.correction_window == gate.correction_window
    assert (back.guard is None) == (gate.guard is None)
    if gate.guard is not None:
        np.testing.assert_array_equal(back.guard.caps, gate.guard.caps)
        np.testing.assert_array_equal(back.guard.noise, gate.guard.noise)
        assert back.guard.persist == gate.guard.persist
    poses = motion(rng)
    for a, b in zip(gate.apply(poses), back.apply(poses), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)  # float32 on disk


def test_a_file_that_is_no_estimator_is_refused_naming_it(tmp_path):
    path = tmp_path / "gate.npz"
    path.write_bytes(b"not a zip")
    with pytest.raises(CorruptFileError, match=r"gate\.npz"):
        RateGate.read(path)


def test_a_gate_that_does_not_fit_its_bank_is_refused_naming_the_array(rng):
    gate = random_gate(rng)
    wrong = dict(gate.gate) | {"w3": np.zeros((1, 8))}
    with pytest.raises(ValueError, match="w3 has shape"):
        RateGate(DT, gate.lengths, gate.taps, gate.taus, gate.members, wrong, 1)
    odd = dict(gate.gate) | {"w1": np.zeros((8, gate.gate["w1"].shape[1] + 2))}
    with pytest.raises(ValueError, match="reads 23 inputs: 15 memory features and 6 for the DOF, then 5 ages or none"):
        RateGate(DT, gate.lengths, gate.taps, gate.taus, gate.members, odd, 1)
    assert set(HEAD + GATE_KINDS["memory"].body) == set(gate.gate)


def _silu(x):
    return x / (1.0 + np.exp(-x))


def test_the_correction_adds_its_mlp_of_the_last_poses_and_the_gated_estimates_from_its_windows_full_on(rng):
    window = 12
    corrected = random_gate(rng, correction=window)
    bare = {k: v for k, v in corrected.gate.items() if not k.startswith("c_")}
    gated = RateGate(DT, corrected.lengths, corrected.taps, corrected.taus,
                     corrected.members, bare, corrected.gate_every)  # fmt: skip
    poses = motion(rng, n=1, steps=60)[0]
    ours = np.stack(corrected.apply(poses), axis=1)  # (T, 2, 6)
    plain = np.stack(gated.apply(poses), axis=1)
    np.testing.assert_array_equal(ours[: window - 1], plain[: window - 1])
    c = corrected.gate
    for t in range(window - 1, len(poses)):
        older = (poses[t - window + 1 : t] - poses[t]).T  # (6, window - 1), oldest first
        raw = np.concatenate([older, plain[t].T], axis=1)  # (6, window + 1)
        x = np.concatenate([(raw - c["c_mean"]) / c["c_std"], np.eye(6)], axis=1)
        body = _silu(_silu(x @ c["c_w1"].T + c["c_b1"]) @ c["c_w2"].T + c["c_b2"])
        expected = plain[t] + (body @ c["c_w3"].T + c["c_b3"]).T * c["c_scale"]
        np.testing.assert_allclose(ours[t], expected, rtol=1e-9, atol=1e-12, err_msg=f"step {t}")


def test_a_correction_that_does_not_fit_is_refused_naming_the_array_or_the_window(rng):
    gate = random_gate(rng, correction=12)
    args = (DT, gate.lengths, gate.taps, gate.taus, gate.members)
    with pytest.raises(ValueError, match="c_w2 has shape"):
        RateGate(*args, gate.gate | {"c_w2": np.zeros((6, 5))}, gate.gate_every)
    with pytest.raises(ValueError, match="the correction has no c_scale"):
        RateGate(*args, {k: v for k, v in gate.gate.items() if k != "c_scale"}, gate.gate_every)
    long = gate.gate | random_correction(rng, 18)
    with pytest.raises(ValueError, match="reads 18 poses; it needs 2 to the longest member's 17"):
        RateGate(*args, long, gate.gate_every)


def test_a_recurrent_gate_that_would_step_off_its_training_grid_is_refused(rng):
    gate = random_gate(rng, recurrent=True, every=5)
    with pytest.raises(ValueError, match="ready at a multiple of that, not at 5"):
        dataclasses.replace(gate, gate_every=3)
    incomplete = {k: v for k, v in gate.gate.items() if k != "bh"}
    with pytest.raises(ValueError, match="the recurrent gate has no bh"):
        dataclasses.replace(gate, gate=incomplete)


def test_a_growing_savgol_member_is_the_causal_savgol_fit_from_its_first_ready_pose_on(rng):
    gate = random_gate(rng, lengths=(9, 15))
    taps = savgol_taps(15, 3, DT)
    grown = RateGate(
        DT, gate.lengths, np.concatenate([gate.taps[..., :9], taps], axis=-1), gate.taus,
        gate.members, gate.gate, 1, growing=((1, 3, 6),),
    )  # fmt: skip
    assert list(grown.ready) == [9, 6]
    poses = motion(rng)
    estimates = grown.bank_estimates(poses)[:, :, 1]  # (N, T, 2, 6)
    rate, accel = causal_savgol(poses, DT, 15, 3)  # over every sample so far until 15 exist
    np.testing.assert_allclose(estimates[:, 5:, 0], rate[:, 5:], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(estimates[:, 5:, 1], accel[:, 5:], rtol=1e-9, atol=1e-12)
    assert (estimates[:, :5] == 0).all()


def test_an_estimators_kinds_that_disagree_with_its_arrays_are_refused_naming_what_disagrees(rng):
    gate = random_gate(rng)
    with pytest.raises(ValueError, match="a recurrent gate holds another kind's w1, w2, b1, b2"):
        dataclasses.replace(gate, gate_kind="recurrent")
    with pytest.raises(ValueError, match=r"reads 21 inputs: .* then 5 ages or none \(ages, by its file\)"):
        dataclasses.replace(gate, ages=True)
    with pytest.raises(ValueError, match="a step memory with time constants"):
        dataclasses.replace(gate, memory_kind="step")
    with pytest.raises(ValueError, match="gate kind 'lstm', expected one of memory, recurrent"):
        dataclasses.replace(gate, gate_kind="lstm")
    with pytest.raises(ValueError, match=r"time constants for \['residual', 'accel'\], expected some for one or more"):
        dataclasses.replace(gate, taus={"residual": (0.2, 1.0), "accel": (0.1, 0.5, 2.0)})
    with pytest.raises(ValueError, match=r"time constants for \['jerk'\], expected some for one or more of"):
        dataclasses.replace(gate, taus={"jerk": (1.0,)})


def test_a_step_memory_is_one_gate_step_a_statistic(rng):
    gate = random_gate(rng, recurrent=True, every=5)
    step = {"accel": (5 * DT,), "residual": (5 * DT,)}
    gru = gate.gate | {"mean": gate.gate["mean"][:, :6], "std": gate.gate["std"][:, :6]}
    gru["wi"] = gru["wi"][:, -(6 + 6) :]  # 3 members, 2 statistics, the one-hot
    stepped = dataclasses.replace(gate, taus=step, memory_kind="step", gate=gru)
    assert stepped.n_stats == 2


def test_a_file_whose_kinds_disagree_with_its_arrays_is_refused_naming_it(rng, tmp_path):
    path = random_gate(rng, ages=True).save(tmp_path / "gate.npz")
    arrays, meta = read_npz(path)
    write_npz(path, arrays, meta | {"ages": False})
    with pytest.raises(CorruptFileError, match=r"gate\.npz: ValueError: .*5 ages or none \(none, by its file\)"):
        RateGate.read(path)


def test_a_file_whose_guard_is_misshapen_is_refused_naming_it(rng, tmp_path):
    path = random_gate(rng, guard=True).save(tmp_path / "gate.npz")
    arrays, meta = read_npz(path)
    write_npz(path, arrays, meta | {"guard": meta["guard"] | {"caps": [[0.1] * 6]}})
    with pytest.raises(CorruptFileError, match=r"gate\.npz: ValueError: guard: caps must be \(2, 6\)"):
        RateGate.read(path)


def test_a_statistic_with_no_time_constants_is_not_gathered_so_a_file_from_before_a_statistic_still_reads(rng):
    gate = random_gate(rng, every=1)
    k = len(LENGTHS)
    narrow = {"mean": gate.gate["mean"][:, : 3 * k], "std": gate.gate["std"][:, : 3 * k]}
    narrow["w1"] = np.concatenate([gate.gate["w1"][:, : 3 * k], gate.gate["w1"][:, -6:]], axis=1)
    accel_only = dataclasses.replace(gate, taus={"accel": TAUS["accel"]}, gate=gate.gate | narrow)
    assert accel_only.n_stats == 3
    poses = motion(rng, n=1)
    features = accel_only.bank_features(poses)[1]
    np.testing.assert_array_equal(features, gate.bank_features(poses)[1][..., :3])  # the accelerations' alone
