"""ONNX export of VRUNetEstimator and the onnxruntime runner."""

import numpy as np
import pytest

from estimators import ConstantVelocity, VRUNetEstimator
from estimators.onnx import OnnxVRUNet, export_onnx
from vrufeat.datasets import make_pedestrians
from vrufeat.windows import SlidingWindow

pytest.importorskip("onnxruntime")
pytest.importorskip("onnx")

TINY = dict(filters=4, hidden=4, head_hidden=4, context_hidden=4, scene_size=(6, 8),
            scene_filters=(2, 2, 2, 2), scene_fc=(4,), lr=1e-2, max_epochs=2, random_state=0)


@pytest.fixture(scope="module")
def windows():
    return SlidingWindow(8, 5, stride=3).transform(
        make_pedestrians(5, scene_size=(12, 16), random_state=1))


@pytest.mark.parametrize("settings", [
    dict(modalities=("pose", "box", "scene", "context")),
    dict(modalities=("pose", "scene"), traj_target="centre"),
    dict(modalities=("box", "context"), tasks=()),
    dict(modalities=("box", "context"), traj_decoder="mlp", traj_hidden=8),
    dict(modalities=("box",), box_stats=True),
    dict(modalities=("box",), box_stats=True, box_shape=True, box_place="last",
         traj_decoder="mlp", traj_hidden=8),
], ids=["all", "no-box-centre", "trajectory-only", "mlp-decoder", "box-stats", "demo"])
def test_onnx_predictions_match_torch(windows, tmp_path, settings):
    net = VRUNetEstimator(**TINY, **settings).fit(windows.X, windows.y)
    path = net.export_onnx(tmp_path / "vrunet.onnx")
    runner = OnnxVRUNet(path, n_threads=1)
    assert runner.tasks_ == net.tasks_ and runner.horizon_ == net.horizon_
    torch_out, onnx_out = net.predict_all(windows.X), runner.predict_all(windows.X)
    for a, b in zip(torch_out["proba"], onnx_out["proba"]):
        np.testing.assert_allclose(b, a, atol=1e-4)
    np.testing.assert_array_equal(onnx_out["labels"], torch_out["labels"])
    # Trajectories are in pixels: 1e-4 relative to the image size.
    np.testing.assert_allclose(onnx_out["trajectory"], torch_out["trajectory"], atol=0.2)
    np.testing.assert_allclose(runner.predict_trajectory(windows.X[:3]),
                               net.predict_trajectory(windows.X[:3]), atol=0.2)


def test_mirror_averaging_switched_after_fit_is_exported(windows, tmp_path):
    net = VRUNetEstimator(**TINY, modalities=("box", "context"), flip_average=False)
    net.fit(windows.X, windows.y).set_params(flip_average=True)
    runner = OnnxVRUNet(net.export_onnx(tmp_path / "vrunet.onnx"), n_threads=1)
    averaged, plain = net.predict_all(windows.X), net.set_params(
        flip_average=False).predict_all(windows.X)
    onnx_out = runner.predict_all(windows.X)
    np.testing.assert_allclose(onnx_out["trajectory"], averaged["trajectory"], atol=0.2)
    assert np.abs(averaged["trajectory"] - plain["trajectory"]).max() > 0.2


def test_unsupported_and_bad_input(windows, tmp_path):
    net = VRUNetEstimator(modalities=("box",), inference_dtype="bfloat16", **TINY).fit(
        windows.X, windows.y)
    with pytest.raises(ValueError, match="inference_dtype='float32' only"):
        net.export_onnx(tmp_path / "x.onnx")
    with pytest.raises(TypeError, match="takes a VRUNetEstimator"):
        export_onnx(ConstantVelocity().fit(windows.X), tmp_path / "x.onnx")
    with pytest.raises(FileNotFoundError, match="folder"):
        net.set_params(inference_dtype="float32").export_onnx(tmp_path / "no" / "x.onnx")
    with pytest.raises(FileNotFoundError, match="not found"):
        OnnxVRUNet(tmp_path / "missing.onnx")
