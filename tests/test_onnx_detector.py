"""Tests of OnnxDetector on tiny ONNX models built here: layouts, letterbox, errors."""

import pickle
import sys

import numpy as np
import pytest

from vrufeat.datasets import load_sample_video
from vrufeat.video import OnnxDetector, track_video

onnx = pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")
TensorProto, helper, numpy_helper = onnx.TensorProto, onnx.helper, onnx.numpy_helper

OPSET = [helper.make_opsetid("", 17)]


def _save(path, nodes, inputs, outputs):
    graph = helper.make_graph(nodes, "test", inputs, outputs)
    onnx.save(helper.make_model(graph, opset_imports=OPSET), str(path))
    return path


def _constant_model(path, output, input_shape=(1, 3, 640, 640), dtype=TensorProto.FLOAT):
    """A model whose first output is ``output`` whatever the image."""
    output = np.asarray(output, np.float32)
    return _save(path, [helper.make_node("Constant", [], ["out"],
                                         value=numpy_helper.from_array(output))],
                 [helper.make_tensor_value_info("images", dtype, list(input_shape))],
                 [helper.make_tensor_value_info("out", TensorProto.FLOAT, list(output.shape))])


def _red_box_model(path, size=320):
    """A model that boxes the pixels of the red channel above 0.9, as one NMS row.

    Input ``(1, 3, size, size)``: RGB in [0, 1], so it finds a red rectangle of a
    BGR image only if the detector swaps the channels, scales by 1/255 and pads
    with grey 114 (0.45, below the threshold).
    """
    def const(name, value, dtype=np.float32):
        return helper.make_node("Constant", [], [name],
                                value=numpy_helper.from_array(np.asarray(value, dtype)))

    nodes = [const("channel", 0, np.int64), const("thr", 0.9), const("one", 1.0),
             const("idx", np.arange(size)), const("big", float(size)),
             const("tail", [[0.9, 0.0]]), const("shape", [1, 1, 6], np.int64),
             helper.make_node("Gather", ["images", "channel"], ["red"], axis=1),
             helper.make_node("Greater", ["red", "thr"], ["on"]),
             helper.make_node("Cast", ["on"], ["mask"], to=TensorProto.FLOAT),
             helper.make_node("ReduceMax", ["mask"], ["x_any"], axes=[1], keepdims=0),
             helper.make_node("ReduceMax", ["mask"], ["y_any"], axes=[2], keepdims=0)]
    for axis in ("x", "y"):
        nodes += [helper.make_node("Mul", [f"{axis}_any", "idx"], [f"{axis}_at"]),
                  helper.make_node("ReduceMax", [f"{axis}_at"], [f"{axis}_last"], keepdims=1),
                  helper.make_node("Add", [f"{axis}_last", "one"], [f"{axis}2"]),
                  helper.make_node("Sub", ["one", f"{axis}_any"], [f"{axis}_off"]),
                  helper.make_node("Mul", [f"{axis}_off", "big"], [f"{axis}_pen"]),
                  helper.make_node("Add", ["idx", f"{axis}_pen"], [f"{axis}_from"]),
                  helper.make_node("ReduceMin", [f"{axis}_from"], [f"{axis}1"], keepdims=1)]
    nodes += [helper.make_node("Concat", ["x1", "y1", "x2", "y2", "tail"], ["row"], axis=1),
              helper.make_node("Reshape", ["row", "shape"], ["out"])]
    return _save(path, nodes,
                 [helper.make_tensor_value_info("images", TensorProto.FLOAT,
                                                [1, 3, size, size])],
                 [helper.make_tensor_value_info("out", TensorProto.FLOAT, [1, 1, 6])])


def _yolov8_head(columns, n=12):
    """A raw (1, 4 + C, n) head holding ``columns`` [cx, cy, w, h, scores...], zeros after."""
    columns = np.asarray(columns, np.float32)
    head = np.zeros((n, columns.shape[1]), np.float32)
    head[:len(columns)] = columns
    return head.T[None]


@pytest.mark.parametrize("size, box", [((300, 200), (100, 50, 160, 130)),
                                       ((150, 400), (20, 300, 70, 390)),
                                       ((320, 320), (0, 0, 40, 100))])
def test_letterbox_maps_back_to_the_image(tmp_path, size, box):
    detector = OnnxDetector(_red_box_model(tmp_path / "red.onnx"))
    image = np.zeros((size[1], size[0], 3), np.uint8)
    x1, y1, x2, y2 = box
    image[y1:y2, x1:x2] = (0, 0, 255)  # red in BGR
    boxes, scores = detector.detect(image)
    assert boxes.dtype == scores.dtype == np.float32
    assert boxes.shape == (1, 4)
    np.testing.assert_allclose(boxes[0], box, atol=1.5)
    image[y1:y2, x1:x2] = (255, 0, 0)  # blue: the model sees no red
    assert len(detector.detect(image)[0]) == 0


def test_constant_boxes_scale_pad_and_clip(tmp_path):
    rows = [[[100, 200, 300, 400, 0.9, 0],     # inside the image
             [-40, 150, 100, 260, 0.8, 0],     # crosses its left edge: clipped
             [100, 10, 200, 150, 0.9, 0]]]     # in the top padding only: dropped
    detector = OnnxDetector(_constant_model(tmp_path / "m.onnx", rows))
    # 320x160 into 640x640: scale 2, padded by 160 rows above and below
    boxes, scores = detector.detect(np.zeros((160, 320, 3), np.uint8))
    np.testing.assert_allclose(boxes, [[50, 20, 150, 120], [0, 0, 50, 50]])
    np.testing.assert_allclose(scores, [0.9, 0.8])


def test_nms_layout_keeps_one_class_above_the_threshold(tmp_path):
    rows = [[[10, 10, 50, 90, 0.9, 0], [60, 10, 90, 90, 0.3, 0], [10, 10, 50, 90, 0.95, 2],
             [0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0]]]  # padding rows of an NMS export
    path = _constant_model(tmp_path / "m.onnx", rows, input_shape=(1, 3, 128, 128))
    image = np.zeros((128, 128, 3), np.uint8)
    boxes, scores = OnnxDetector(path).detect(image)
    np.testing.assert_allclose(boxes, [[10, 10, 50, 90], [60, 10, 90, 90]])
    np.testing.assert_allclose(scores, [0.9, 0.3])
    assert OnnxDetector(path, score_threshold=0.5).detect(image)[0].tolist() == \
        [[10, 10, 50, 90]]
    np.testing.assert_allclose(OnnxDetector(path, class_id=2).detect(image)[1], [0.95])
    assert len(OnnxDetector(path, class_id=1).detect(image)[0]) == 0


def test_yolov8_head(tmp_path):
    head = _yolov8_head([[100, 100, 40, 80, 0.9, 0.0, 0.0],    # person
                         [102, 100, 40, 80, 0.8, 0.0, 0.0],    # the same person: suppressed
                         [300, 200, 20, 60, 0.3, 0.1, 0.0],    # a weaker person
                         [400, 300, 50, 50, 0.5, 0.0, 0.9],    # class 2 at heart: not a person
                         [500, 100, 30, 30, 0.1, 0.0, 0.0]])   # below the threshold
    assert head.shape == (1, 7, 12)
    path = _constant_model(tmp_path / "v8.onnx", head)
    image = np.zeros((640, 640, 3), np.uint8)
    boxes, scores = OnnxDetector(path).detect(image)
    np.testing.assert_allclose(boxes, [[80, 60, 120, 140], [290, 170, 310, 230]])
    np.testing.assert_allclose(scores, [0.9, 0.3])
    assert len(OnnxDetector(path, score_threshold=0.5).detect(image)[0]) == 1
    assert len(OnnxDetector(path, nms_threshold=1.0).detect(image)[0]) == 3
    np.testing.assert_allclose(OnnxDetector(path, class_id=2).detect(image)[0],
                               [[375, 275, 425, 325]])


def test_yolov5_head_scores_objectness_times_class(tmp_path):
    rows = np.zeros((1, 10, 7), np.float32)
    rows[0, 0] = [100, 100, 40, 80, 0.5, 0.9, 0.1]  # 0.45: kept
    rows[0, 1] = [300, 300, 40, 80, 0.9, 0.2, 0.0]  # 0.18: dropped
    path = _constant_model(tmp_path / "v5.onnx", rows)
    boxes, scores = OnnxDetector(path).detect(np.zeros((640, 640, 3), np.uint8))
    np.testing.assert_allclose(boxes, [[80, 60, 120, 140]])
    np.testing.assert_allclose(scores, [0.45], rtol=1e-6)
    # a one-class YOLOv5 head is (1, N, 6) like an NMS output: named explicitly
    single = _constant_model(tmp_path / "v5_1.onnx", rows[..., :6])
    image = np.zeros((640, 640, 3), np.uint8)
    assert OnnxDetector(single).detect(image)[0].tolist() == []  # read as x1 y1 x2 y2
    np.testing.assert_allclose(OnnxDetector(single, layout="yolov5").detect(image)[1],
                               [0.45], rtol=1e-6)


def test_half_precision_input(tmp_path):
    path = _constant_model(tmp_path / "half.onnx", [[[10, 20, 30, 40, 0.9, 0]]],
                           dtype=TensorProto.FLOAT16)
    boxes, _ = OnnxDetector(path).detect(np.zeros((640, 640, 3), np.uint8))
    np.testing.assert_allclose(boxes, [[10, 20, 30, 40]])


def test_dynamic_input_size(tmp_path):
    rows = [[[100, 100, 200, 200, 0.9, 0]]]
    path = _constant_model(tmp_path / "dyn.onnx", rows, input_shape=(1, 3, "h", "w"))
    image = np.zeros((640, 640, 3), np.uint8)
    np.testing.assert_allclose(OnnxDetector(path).detect(image)[0], [[100, 100, 200, 200]])
    np.testing.assert_allclose(OnnxDetector(path, input_size=320).detect(image)[0],
                               [[200, 200, 400, 400]])
    fixed = _constant_model(tmp_path / "fixed.onnx", rows)
    with pytest.raises(ValueError, match="model's input is 640x640 .*not input_size 320x256"):
        OnnxDetector(fixed, input_size=(320, 256))


@pytest.mark.parametrize("output, match", [
    (np.zeros((1, 3)), r"output of shape \(1, 3\); expected \(1, N, 6\) rows \[x1, y1, x2, "
                       r"y2, score, class\] after NMS, \(1, N, 5 \+ C\).*\(1, 4 \+ C, N\)"),
    (np.zeros((2, 5, 6)), r"output of shape \(2, 5, 6\); expected \(1, N, 6\)"),
    (np.zeros((1, 4, 100)), r"output of shape \(1, 4, 100\) is not \(1, 4 \+ C, N\)"),
    (np.zeros((1, 5, 3)), r"output of shape \(1, 5, 3\) is not \(1, N, 5 \+ C\)"),
])
def test_wrong_output_layout_names_the_expected_shapes(tmp_path, output, match):
    path = _constant_model(tmp_path / "bad.onnx", output)
    with pytest.raises(ValueError, match=match):
        OnnxDetector(path)


def test_wrong_layout_found_at_run_time(tmp_path):
    # the output's last size is computed from the image, so no one knows it before a run
    def const(name, value, dtype):
        return helper.make_node("Constant", [], [name],
                                value=numpy_helper.from_array(np.asarray(value, dtype)))

    nodes = [const("rows", np.zeros(15), np.float32), const("zero", 0.0, np.float32),
             const("three", 3.0, np.float32), const("head", [1, -1], np.int64),
             const("flat", [1], np.int64),
             helper.make_node("ReduceMax", ["images"], ["peak"], keepdims=0),
             helper.make_node("Mul", ["peak", "zero"], ["nothing"]),
             helper.make_node("Add", ["nothing", "three"], ["k"]),
             helper.make_node("Cast", ["k"], ["k_int"], to=TensorProto.INT64),
             helper.make_node("Reshape", ["k_int", "flat"], ["k_1"]),
             helper.make_node("Concat", ["head", "k_1"], ["shape"], axis=0),
             helper.make_node("Reshape", ["rows", "shape"], ["out"])]
    path = _save(tmp_path / "dyn.onnx", nodes,
                 [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, 64, 64])],
                 [helper.make_tensor_value_info("out", TensorProto.FLOAT, [1, "n", "k"])])
    detector = OnnxDetector(path)
    with pytest.raises(ValueError, match=r"dyn.onnx: output of shape \(1, 5, 3\) is not"):
        detector.detect(np.zeros((64, 64, 3), np.uint8))


def test_more_errors(tmp_path):
    not_onnx = tmp_path / "weights.onnx"
    not_onnx.write_text("not a model")
    with pytest.raises(ValueError, match="weights.onnx: not an ONNX model"):
        OnnxDetector(not_onnx)
    with pytest.raises(FileNotFoundError, match="missing.onnx"):
        OnnxDetector(tmp_path / "missing.onnx")
    grey = _constant_model(tmp_path / "grey.onnx", np.zeros((1, 1, 6)),
                           input_shape=(1, 1, 64, 64))
    with pytest.raises(ValueError, match=r"grey.onnx: expected one float input image of "
                                         r"shape \(1, 3, H, W\)"):
        OnnxDetector(grey)
    head = _constant_model(tmp_path / "v8.onnx", _yolov8_head([[1, 1, 1, 1, 0.5, 0.5]]))
    with pytest.raises(ValueError, match="class_id 2 but the output .* has 2 classes"):
        OnnxDetector(head, class_id=2)
    good = _constant_model(tmp_path / "good.onnx", np.zeros((1, 1, 6)))
    with pytest.raises(ValueError, match=r"expected a BGR uint8 image of shape"):
        OnnxDetector(good).detect(np.zeros((64, 64), np.uint8))
    for params, match in [({"score_threshold": 2}, "score_threshold"),
                          ({"layout": "ssd"}, "layout"), ({"n_threads": -1}, "n_threads"),
                          ({"class_id": 0.5}, "class_id"), ({"input_size": (1, 2, 3)},
                                                            "input_size")]:
        with pytest.raises(ValueError, match=match):
            OnnxDetector(good, **params)


def test_pickles_and_sets_threads(tmp_path):
    detector = OnnxDetector(_constant_model(tmp_path / "m.onnx", [[[1, 2, 30, 40, .9, 0]]]))
    assert detector._session.get_session_options().intra_op_num_threads == 1
    image = np.zeros((640, 640, 3), np.uint8)
    expected = detector.detect(image)
    again = pickle.loads(pickle.dumps(detector))
    assert not hasattr(again, "_session")
    for got, want in zip(again.detect(image), expected, strict=True):
        np.testing.assert_array_equal(got, want)
    two = OnnxDetector(detector.path, n_threads=2)
    assert two._session.get_session_options().intra_op_num_threads == 2


def test_missing_onnxruntime_says_how_to_install(tmp_path, monkeypatch):
    path = _constant_model(tmp_path / "m.onnx", np.zeros((1, 1, 6)))
    monkeypatch.setitem(sys.modules, "onnxruntime", None)
    with pytest.raises(ImportError, match=r'pip install "vrufeat\[onnx\]"'):
        OnnxDetector(path)


def test_track_video_with_an_onnx_detector(tmp_path):
    # vtest_clip is 768x576: into 640x640 at scale 5/6, 80 rows of padding above
    path = _constant_model(tmp_path / "m.onnx", [[[100, 180, 140, 280, 0.9, 0]]])
    tracks = track_video(load_sample_video(), detector=OnnxDetector(path),
                         pose_estimator=None, stop=8, progress=False)
    assert len(tracks) == 1 and len(tracks[0]) == 8
    np.testing.assert_allclose(tracks[0].box, [[120, 120, 168, 240]] * 8, atol=1e-4)
