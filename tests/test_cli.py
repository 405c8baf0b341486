"""The command line, end to end on a tiny video."""

import csv
import json
import subprocess
import sys

import cv2
import joblib
import numpy as np
import pytest
from skorch.helper import SliceDict

from estimators import ConstantVelocity
from vrufeat.cli import main
from vrufeat.video import read_frames

N_FRAMES, W, H = 12, 96, 64


@pytest.fixture
def clip(tmp_path):
    """A 12-frame video and the MOT file of two pedestrians walking across it."""
    video = tmp_path / "in.mp4"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 10.0, (W, H))
    for _ in range(N_FRAMES):
        writer.write(np.full((H, W, 3), 90, np.uint8))
    writer.release()
    lines = [f"{f + 1},{i},{5 + 2 * f + 40 * i},{10 + 5 * i},12,30,1"
             for f in range(N_FRAMES) for i in (1, 2) if not (i == 2 and f < 4)]
    det = tmp_path / "det.txt"
    det.write_text("\n".join(lines) + "\n")
    return video, det


def _frame_count(path):
    """Frames really decoded from a video file."""
    return sum(1 for _ in read_frames(path))


def test_fit_then_predict_over_a_video(tmp_path, clip, capsys):
    video, det = clip
    model = tmp_path / "cv.joblib"
    assert main(["fit", "--data", "synthetic", "--n-tracks", "3", "--estimator",
                 "estimators.ConstantVelocity", "--params", '{"n_frames": 3}',
                 "--obs-len", "4", "--horizon", "6", "-o", str(model)]) == 0
    out, js, table = tmp_path / "out.mp4", tmp_path / "p.json", tmp_path / "p.csv"
    assert main(["predict", str(model), "--video", str(video), "--detections", str(det),
                 "-o", str(out), "--json", str(js), "--csv", str(table)]) == 0
    assert "wrote 12 frames" in capsys.readouterr().out
    assert _frame_count(out) == N_FRAMES
    cap = cv2.VideoCapture(str(out))
    assert (cap.get(cv2.CAP_PROP_FRAME_WIDTH), cap.get(cv2.CAP_PROP_FRAME_HEIGHT)) == (W, H)
    cap.release()
    records = json.loads(js.read_text())
    # One row per frame and pedestrian: 12 of pedestrian 1, 8 of pedestrian 2.
    assert len(records) == 20 and records[0]["time_s"] == 0.0
    # The model was fitted at 30 fps (synthetic tracks), the clip runs at 10: its 4
    # observed frames span 0.1 s, one clip frame, so each pedestrian is predicted from its
    # second frame (1 from index 1, 2 from index 5) ...
    predicted = {}
    for r in records:
        if r["end_x1"] is not None:
            predicted.setdefault(r["frame"], []).append(r["track_id"])
    assert min(predicted) == 1 and predicted[4] == [1] and predicted[5] == [1, 2]
    # ... and its 6 predicted frames (0.2 s) are 2 clip frames: 2 px per clip frame to the
    # right, 2 frames ahead of x1 = 45 + 2 * 11.
    rows = list(csv.DictReader(table.open()))
    last = [r for r in rows if r["frame"] == "11" and r["track_id"] == "1"][0]
    assert float(last["end_x1"]) == pytest.approx(45 + 2 * 11 + 2 * 2, abs=1e-3)
    assert last["end_frame"] == "13"


def test_predict_on_blank_frames_with_a_classifier(tmp_path):
    model = tmp_path / "gait.joblib"
    assert main(["fit", "--data", "synthetic", "--n-tracks", "4", "--estimator",
                 "estimators.GaitClassifier", "--features", "vrufeat.boxes.BoxFeatures", "--params",
                 '{"max_epochs": 1, "width": 4, "random_state": 0}', "--task", "gait",
                 "--obs-len", "5", "--horizon", "0", "-o", str(model)]) == 0
    records = [{"frame": f, "ids": ["a"], "boxes": [[10 + f, 5, 30 + f, 50]],
                "poses": np.zeros((1, 17, 3)).tolist()} for f in range(8)]
    det = tmp_path / "det.json"
    det.write_text(json.dumps(records))
    out = tmp_path / "o.mp4"
    code = main(["predict", str(model), "--detections", str(det), "--image-size", "80x60",
                 "--tasks", "gait", "-o", str(out), "--json", str(tmp_path / "p.json")])
    assert code == 0 and _frame_count(out) == 8
    rows = json.loads((tmp_path / "p.json").read_text())
    last = rows[-1]
    assert last["track_id"] == "a" and last["gait"] in ("standing", "walking")
    assert last["gait_standing"] + last["gait_walking"] == pytest.approx(1, abs=1e-5)


def test_predict_without_a_model_file_runs_the_pretrained_models(tmp_path, capsys):
    # A pedestrian walking right at 30 fps (blank frames' default rate), no pose.
    records = [{"frame": f, "ids": ["a"], "boxes": [[400 + 4 * f, 300, 460 + 4 * f, 450]]}
               for f in range(20)]
    det = tmp_path / "det.json"
    det.write_text(json.dumps(records))
    assert main(["predict", "--detections", str(det), "--image-size", "1280x720", "--quiet",
                 "-o", str(tmp_path / "o.mp4"), "--json", str(tmp_path / "p.json")]) == 0
    assert "pretrained models (crossing, trajectory)" in capsys.readouterr().out
    rows = json.loads((tmp_path / "p.json").read_text())
    assert rows[14]["crossing"] == "" and rows[15]["crossing"] in ("crossing", "not_crossing")
    # Its path goes on to the right, 45 frames (1.5 s) ahead.
    last = rows[-1]
    assert last["end_frame"] == 19 + 45 and last["end_x1"] > last["x1"]


@pytest.mark.parametrize("argv, message", [
    (["predict", "missing.joblib", "-o", "x.mp4"], "model file not found"),
    (["fit", "--estimator", "nowhere.Model", "-o", "m.joblib"], "cannot import module"),
    (["fit", "--params", "{bad", "-o", "m.joblib"], "not valid JSON"),
])
def test_errors_are_one_line_and_non_zero(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_help_documents_the_subcommands():
    out = subprocess.run([sys.executable, "-m", "vrufeat", "--help"], capture_output=True,
                         text=True, check=True).stdout
    assert "fit" in out and "predict" in out


def test_predict_tracks_the_bundled_clip(tmp_path):
    from vrufeat.datasets._sample_video import SAMPLE_DETECTIONS_PATH, SAMPLE_VIDEO_PATH
    model = tmp_path / "cv.joblib"
    assert main(["fit", "--data", "synthetic", "--n-tracks", "3", "--estimator",
                 "estimators.ConstantVelocity", "--obs-len", "5", "-o", str(model)]) == 0
    out = tmp_path / "clip.mp4"
    # The bundled det.txt is untracked (ids -1): it is tracked without being asked to.
    assert main(["predict", str(model), "--video", str(SAMPLE_VIDEO_PATH), "--detections",
                 str(SAMPLE_DETECTIONS_PATH), "-o", str(out),
                 "--json", str(tmp_path / "p.json")]) == 0
    assert _frame_count(out) == _frame_count(SAMPLE_VIDEO_PATH)
    assert any(r["end_x1"] is not None for r in json.loads((tmp_path / "p.json").read_text()))


@pytest.mark.parametrize("content", [b"just some text\n", None])
def test_a_file_that_is_not_a_model_is_one_line(tmp_path, capsys, content):
    path = tmp_path / "model.joblib"
    if content is None:  # a pickle cut short, as by a failed copy
        joblib.dump({"weights": np.arange(1000)}, path)
        path.write_bytes(path.read_bytes()[:100])
    else:
        path.write_bytes(content)
    assert main(["predict", str(path), "--video", "x.mp4", "-o", str(tmp_path / "o.mp4")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(path) in err and "is not a model" in err


def test_boxes_with_no_size_are_refused(tmp_path, capsys):
    model = tmp_path / "cv.joblib"
    joblib.dump(ConstantVelocity(horizon=3).fit(SliceDict(box=np.zeros((1, 4, 4)))), model)
    det = tmp_path / "det.json"
    det.write_text(json.dumps([{"frame": 0, "ids": [1], "boxes": [[30, 10, 20, 40]]}]))
    assert main(["predict", str(model), "--detections", str(det), "--image-size", "80x60",
                 "-o", str(tmp_path / "o.mp4")]) == 1
    assert "x2 > x1" in capsys.readouterr().err


def test_untracked_and_tracked_lines_in_one_file_name_the_flag(tmp_path, capsys):
    model = tmp_path / "cv.joblib"
    joblib.dump(ConstantVelocity(horizon=3).fit(SliceDict(box=np.zeros((1, 4, 4)))), model)
    det = tmp_path / "det.txt"
    det.write_text("1,-1,10,20,30,60,1\n1,4,50,20,30,60,1\n")
    assert main(["predict", str(model), "--detections", str(det), "--image-size", "80x60",
                 "-o", str(tmp_path / "o.mp4")]) == 1
    assert "--track" in capsys.readouterr().err


def test_predict_start_stop_step(tmp_path, clip):
    video, det = clip
    model = tmp_path / "cv.joblib"
    joblib.dump(ConstantVelocity(horizon=3).fit(SliceDict(box=np.zeros((1, 4, 4)))), model)
    out, table = tmp_path / "o.mp4", tmp_path / "t.csv"
    assert main(["predict", str(model), "--video", str(video), "--detections", str(det),
                 "--start", "2", "--stop", "10", "--step", "2", "--quiet", "-o", str(out),
                 "--csv", str(table)]) == 0
    rows = list(csv.DictReader(table.open()))
    assert sorted({int(r["frame"]) for r in rows}) == [2, 4, 6, 8]
    assert _frame_count(out) == 4


def test_registered_estimator_names():
    assert main(["fit", "--data", "synthetic", "--n-tracks", "2", "--estimator", "nonsense",
                 "-o", "m.joblib"]) == 1
