"""`stewart-export`: a checkpoint's graphs written into the folder named."""

import json

import pytest

from stewart.commands import export as export_command
from tests.conftest import run_command, untrained

pytest.importorskip("onnxruntime", reason="the onnx extra is not installed: pip install -e .[onnx]")


def test_stewart_export_writes_a_checkpoints_graphs(tmp_path, monkeypatch, capsys):
    model = untrained()
    checkpoint = tmp_path / "model.ckpt"
    import torch

    torch.save({"state_dict": model.state_dict(), "hyper_parameters": dict(model.hparams),
                "pytorch-lightning_version": "2.6"}, checkpoint)  # fmt: skip
    run_command(export_command.main, monkeypatch, f"run={checkpoint}", f"out={tmp_path / 'out'}")
    assert "channels.json, sequence.onnx, step.onnx" in capsys.readouterr().out
    assert json.loads((tmp_path / "out" / "channels.json").read_text())["source"] == str(checkpoint)
