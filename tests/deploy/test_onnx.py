"""ONNX export: the sequence and single-step graphs agree with the learned solver, the state carried as a
controller carries it; the export is whole or absent."""

import json

import numpy as np
import pytest

from stewart.core.channels import INPUT_NAMES, TARGET_NAMES
from stewart.deploy import onnx as export_module
from stewart.deploy.onnx import OnnxStepper, export_onnx, run_sequences
from stewart.solvers.learned import LearnedFK
from tests.conftest import untrained

pytest.importorskip("onnxruntime", reason="the onnx extra is not installed: pip install -e .[onnx]")


onnx = pytest.importorskip("onnx", reason="the onnx extra is not installed: pip install -e .[onnx]")


TOLERANCE = 1e-5


NETWORKS = {
    "lstm-zero-state": ["model.initial_state=zero"],
    "lstm-learned-state": ["model.initial_state=learned", "model.num_layers=2"],
    "mlp-with-skip": ["model=mlp", "model.skip=true", "data.window=1"],
    "lstm-lengths-only": ["data.inputs=lengths"],
}


def legs(n_steps=25, n=2):
    rng = np.random.default_rng(7)
    lengths = 1.0 + 0.02 * rng.standard_normal((n, n_steps, 6))
    rates, accels = 0.02 * rng.standard_normal((2, n, n_steps, 6))
    return lengths, rates, accels


@pytest.mark.parametrize("overrides", NETWORKS.values(), ids=NETWORKS.keys())
def test_the_onnx_graphs_agree_with_predict_and_with_the_compiled_stream(tmp_path, overrides):
    model = untrained(*overrides)
    fk = LearnedFK(model)
    manifest = json.loads(export_onnx(model, tmp_path / "fk", "test").read_text())
    for name in ("sequence.onnx", "step.onnx"):
        onnx.checker.check_model(str(tmp_path / "fk" / name))
    lengths, rates, accels = legs()
    given = (lengths, rates, accels) if fk.takes_rates else (lengths,)
    assert [c["name"] for c in manifest["inputs"]] == list(INPUT_NAMES[: model.n_inputs])
    assert [c["name"] for c in manifest["outputs"]] == list(TARGET_NAMES)
    expected = np.concatenate(fk.predict(*given), axis=-1)
    np.testing.assert_allclose(run_sequences(tmp_path / "fk", np.concatenate(given, axis=-1)), expected, atol=TOLERANCE)
    onnx_stepper, compiled = OnnxStepper(tmp_path / "fk"), fk.stream()
    for sequence in range(2):  # the second after reset: the state starts afresh
        onnx_stepper.reset()
        compiled.reset()
        for t in range(lengths.shape[1]):
            tick = [a[sequence, t] for a in given]
            np.testing.assert_allclose(
                np.concatenate(onnx_stepper.step(*tick)), np.concatenate(compiled.step(*tick)), atol=TOLERANCE
            )


def test_the_manifest_says_how_to_start_the_state(tmp_path):
    learned = json.loads(export_onnx(untrained("model.initial_state=learned"), tmp_path / "a", "x").read_text())
    zero = json.loads(export_onnx(untrained(), tmp_path / "b", "x").read_text())
    mlp = json.loads(export_onnx(untrained("model=mlp", "data.window=1"), tmp_path / "c", "x").read_text())
    assert learned["state"] == {"shape": [1, "N", 8], "initial": "start.onnx"}
    assert (tmp_path / "a" / "start.onnx").exists()
    assert zero["state"]["initial"] == "zeros"
    assert zero["step"]["inputs"] == ["inputs", "h", "c"]
    assert "state" not in mlp
    assert mlp["step"]["inputs"] == ["inputs"]


def test_a_failed_export_leaves_nothing_and_a_new_one_replaces_the_old_whole(tmp_path, monkeypatch):
    export_onnx(untrained(), tmp_path / "fk", "first")
    write = export_module.write_graph
    calls = []

    def fail_second(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError("disk full")
        return write(*args, **kwargs)

    monkeypatch.setattr(export_module, "write_graph", fail_second)
    with pytest.raises(RuntimeError, match="disk full"):
        export_onnx(untrained(), tmp_path / "fk", "second")
    assert json.loads((tmp_path / "fk" / "channels.json").read_text())["source"] == "first"  # the old one, whole
    assert [p.name for p in tmp_path.iterdir()] == ["fk"]  # no staging folder left
    monkeypatch.undo()
    export_onnx(untrained("model=mlp", "data.window=1"), tmp_path / "fk", "third")
    assert sorted(p.name for p in (tmp_path / "fk").iterdir()) == ["channels.json", "sequence.onnx", "step.onnx"]
