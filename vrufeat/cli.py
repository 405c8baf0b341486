"""The command line, ``python -m vrufeat``: fit a model, and run one over a video."""

import argparse
import csv
import importlib
import json
import sys
from pathlib import Path

import cv2
import joblib
import numpy as np
from sklearn.pipeline import make_pipeline

from .datasets import load_jaad, load_sample, make_pedestrians
from .stream import StreamPredictor
from .video import (MOTDetections, draw_overlay, read_mot_detections, track_video,
                    write_video)
from .windows import SlidingWindow

DETECTIONS_HELP = """\
per-frame tracked pedestrians: a MOT Challenge file (det.txt / gt.txt lines
"frame,id,x,y,w,h,score,..."; frame 1 is the video's first frame) or a JSON list of
{"frame": int (0 = first frame), "ids": [...], "boxes": [[x1, y1, x2, y2], ...],
"poses": [[[x, y, visibility] * 17], ...] (optional)}"""


def build_parser():
    """The argument parser of ``python -m vrufeat`` (subcommands ``fit`` and ``predict``).

    Examples
    --------
    >>> from vrufeat.cli import build_parser
    >>> args = build_parser().parse_args(["fit", "--data", "synthetic", "-o", "m.joblib"])
    >>> args.command, args.estimator
    ('fit', 'estimators.VRUNetEstimator')
    """
    parser = argparse.ArgumentParser(
        prog="python -m vrufeat",
        description="Fit VRU intent models on tracks and run them over videos.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    fit = sub.add_parser("fit", help="fit a model on windows of JAAD, the sample or "
                                     "synthetic tracks and save it (joblib)",
                         description="Cut tracks into windows (SlidingWindow) and fit an "
                                     "estimator on them; save the fitted model with joblib.")
    fit.add_argument("--data", choices=("sample", "jaad", "synthetic"), default="sample",
                     help="tracks to fit on: the bundled JAAD sample, the JAAD annotations "
                          "at --jaad-path, or make_pedestrians (default: %(default)s)")
    fit.add_argument("--jaad-path", type=Path,
                     help="JAAD annotation folder or .tar.xz archive (for --data jaad)")
    fit.add_argument("--subset", choices=("all", "beh"), default="beh",
                     help="JAAD pedestrians: behaviour ones or all (default: %(default)s)")
    fit.add_argument("--split", choices=("train", "val", "test", "all"), default="train",
                     help="JAAD default split to fit on (default: %(default)s)")
    fit.add_argument("--n-tracks", type=int, default=30,
                     help="synthetic tracks for --data synthetic (default: %(default)s)")
    fit.add_argument("--estimator", default="estimators.VRUNetEstimator",
                     help="import path of the estimator class (default: %(default)s)")
    fit.add_argument("--params", default="{}",
                     help='estimator parameters as JSON, e.g. \'{"max_epochs": 5}\'')
    fit.add_argument("--features", nargs="+", default=[], metavar="CLASS",
                     help="import paths of transformers put before the estimator in a "
                          "Pipeline (default parameters), e.g. vrufeat.boxes.BoxFeatures")
    fit.add_argument("--task",
                     help="fit on this one label (e.g. gait) instead of all of y; windows "
                          "with the unknown label -1 are left out")
    fit.add_argument("--obs-len", type=int, default=15,
                     help="observed frames per window (default: %(default)s)")
    fit.add_argument("--horizon", type=int, default=30,
                     help="predicted frames per window (default: %(default)s)")
    fit.add_argument("--stride", type=int, default=5,
                     help="step between windows of a track (default: %(default)s)")
    fit.add_argument("--pad", action="store_true",
                     help="pad short tracks at the start (SlidingWindow(pad='start'))")
    fit.add_argument("--random-state", type=int, default=0,
                     help="seed of the synthetic data (default: %(default)s)")
    fit.add_argument("-o", "--output", type=Path, required=True,
                     help="file to save the fitted model to (joblib)")

    pred = sub.add_parser("predict", help="run a saved model over a video frame by frame",
                          description="Stream per-frame tracked pedestrians through a saved "
                                      "model (StreamPredictor) and write the annotated mp4 "
                                      "and the per-frame predictions.",
                          formatter_class=argparse.RawDescriptionHelpFormatter,
                          epilog="DETECTIONS: " + DETECTIONS_HELP)
    pred.add_argument("model", type=Path, help="a model saved by 'fit' (joblib)")
    pred.add_argument("--video", type=Path,
                      help="input video; without it, frames are blank (--image-size)")
    pred.add_argument("--detections", type=Path,
                      help="tracked pedestrians per frame (see DETECTIONS below); without "
                           "it the video is tracked with vrufeat.video.track_video")
    pred.add_argument("--track", action="store_true",
                      help="--detections is an untracked det.txt (ids -1): associate its "
                           "boxes into tracks with vrufeat.video.track_video (needs --video)")
    pred.add_argument("--pose", choices=("none", "mediapipe"), default="none",
                      help="pose estimator when the video is tracked here (mediapipe needs "
                           "the video extra; default: %(default)s)")
    pred.add_argument("--image-size", default="1920x1080",
                      help="WIDTHxHEIGHT of blank frames without --video "
                           "(default: %(default)s)")
    pred.add_argument("--fps", type=float, default=None,
                      help="frame rate of the output (default: the video's, else 30)")
    pred.add_argument("--tasks", nargs="+",
                      help="names of the model's predict_proba outputs, for single-task "
                           "classifiers (e.g. --tasks gait)")
    pred.add_argument("--pad", action="store_true",
                      help="predict tracks younger than the observation length")
    pred.add_argument("--max-gap", type=int, default=0,
                      help="frames a track may be missing before it is dropped "
                           "(default: %(default)s)")
    pred.add_argument("-o", "--output", type=Path, required=True,
                      help="annotated mp4 to write")
    pred.add_argument("--json", type=Path, help="write the per-frame predictions as JSON")
    pred.add_argument("--csv", type=Path,
                      help="write the per-frame predictions as CSV (one row per track "
                           "and frame: probabilities and the last predicted box)")
    return parser


def main(argv=None):
    """Run the command line; returns the exit status (0 success, 1 error).

    Errors are printed as one line on stderr.
    """
    args = build_parser().parse_args(argv)
    try:
        if args.command == "fit":
            run_fit(args)
        else:
            run_predict(args)
    except (ValueError, TypeError, KeyError, FileNotFoundError, ImportError, OSError) as exc:
        message = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        print(f"python -m vrufeat {args.command}: error: {message}", file=sys.stderr)
        return 1
    return 0


# -- fit ----------------------------------------------------------------------
def resolve_estimator(path):
    """The class named by an import path such as ``"estimators.VRUNetEstimator"``.

    Examples
    --------
    >>> from vrufeat.cli import resolve_estimator
    >>> resolve_estimator("sklearn.dummy.DummyClassifier").__name__
    'DummyClassifier'
    """
    module, _, name = path.rpartition(".")
    if not module:
        raise ValueError(f"an estimator or transformer must be named by an import path like "
                         f"'estimators.VRUNetEstimator', got {path!r}")
    try:
        cls = getattr(importlib.import_module(module), name)
    except ModuleNotFoundError:
        raise ImportError(f"cannot import module {module!r} of {path!r}") from None
    except AttributeError:
        raise ImportError(f"module {module!r} has no {name!r}") from None
    return cls


def _tracks(args):
    if args.data == "synthetic":
        return make_pedestrians(args.n_tracks, random_state=args.random_state)
    split = None if args.split == "all" else args.split
    if args.data == "sample":
        return load_sample(subset=args.subset, split=split)
    if args.jaad_path is None:
        raise ValueError("--data jaad needs --jaad-path")
    if not args.jaad_path.exists():
        raise FileNotFoundError(f"JAAD annotations not found: {args.jaad_path}")
    return load_jaad(args.jaad_path, subset=args.subset, split=split)


def run_fit(args):
    """Fit the estimator of ``args`` (from :func:`build_parser`) and save it."""
    try:
        params = json.loads(args.params)
    except json.JSONDecodeError as exc:
        raise ValueError(f"--params is not valid JSON: {exc}") from None
    if not isinstance(params, dict):
        raise ValueError(f"--params must be a JSON object, got {args.params!r}")
    estimator = resolve_estimator(args.estimator)(**params)
    if args.features:
        estimator = make_pipeline(*(resolve_estimator(f)() for f in args.features), estimator)
    windows = SlidingWindow(args.obs_len, args.horizon, stride=args.stride,
                            pad="start" if args.pad else None).transform(_tracks(args))
    X, y = windows.X, windows.y
    if args.task is not None:
        if args.task not in y:
            raise ValueError(f"--task {args.task!r} is not a label of the windows; they have "
                             f"{sorted(y)}")
        keep = np.flatnonzero(np.asarray(y[args.task]) >= 0) if args.task != "trajectory" \
            else np.arange(len(windows))
        X, y = X[keep], y[args.task][keep]
    estimator.fit(X, y)
    if not args.output.parent.is_dir():
        raise FileNotFoundError(f"folder of --output does not exist: {args.output.parent}")
    joblib.dump(estimator, args.output)
    print(f"fitted {args.estimator} on {len(y)} windows; saved to {args.output}")


# -- predict ------------------------------------------------------------------
def read_detections(path):
    """Per-frame tracked pedestrians from a MOT file or a JSON list (see ``--help``).

    Returns
    -------
    dict
        Video frame index (0 = first frame) -> ``(ids, boxes (n, 4), poses (n, 17, 3) or
        None)``.

    Examples
    --------
    >>> import os, tempfile
    >>> from vrufeat.cli import read_detections
    >>> path = os.path.join(tempfile.mkdtemp(), "det.txt")
    >>> _ = open(path, "w").write("1,3,10,20,30,60,1\\n2,3,12,20,30,60,1\\n")
    >>> ids, boxes, poses = read_detections(path)[1]
    >>> ids, boxes.tolist(), poses
    ([3], [[12.0, 20.0, 42.0, 80.0]], None)
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"detections file not found: {path}")
    if path.suffix.lower() == ".json":
        return _read_json_detections(path)
    out = {}
    for frame, (boxes, _, ids) in read_mot_detections(path, ids=True).items():
        if (ids < 0).any():
            raise ValueError(f"{path}: every detection needs a track id >= 0 (an untracked "
                             "det.txt has id -1; track it first)")
        out[frame] = (ids.tolist(), boxes.astype(np.float64), None)
    if not out:
        raise ValueError(f"{path} holds no detections")
    return out


def _read_json_detections(path):
    try:
        records = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path} is not valid JSON: {exc}") from None
    if not isinstance(records, list):
        raise ValueError(f"{path} must hold a JSON list of per-frame records")
    out = {}
    for k, rec in enumerate(records):
        if not isinstance(rec, dict) or not {"frame", "ids", "boxes"} <= set(rec):
            raise ValueError(f"{path}: record {k} needs 'frame', 'ids' and 'boxes'")
        boxes = np.asarray(rec["boxes"], dtype=np.float64).reshape(-1, 4)
        poses = rec.get("poses")
        out[int(rec["frame"])] = (list(rec["ids"]), boxes,
                                  None if poses is None else np.asarray(poses, np.float64))
    return out


def detections_from_tracks(tracks):
    """Per-frame ``(ids, boxes, poses)`` of a TrackSet (as :func:`read_detections` gives).

    Examples
    --------
    >>> from vrufeat.datasets import Track
    >>> from vrufeat.cli import detections_from_tracks
    >>> dets = detections_from_tracks([Track("v", "a", [0, 1], [[0, 0, 5, 9], [1, 0, 6, 9]])])
    >>> dets[1][0], dets[1][1].tolist()
    (['a'], [[1.0, 0.0, 6.0, 9.0]])
    """
    out = {}
    for track in tracks:
        for row, frame in enumerate(track.frames):
            ids, boxes, poses = out.setdefault(int(frame), ([], [], []))
            ids.append(track.ped_id)
            boxes.append(track.box[row])
            poses.append(None if track.pose is None else track.pose[row])
    return {f: (ids, np.asarray(boxes), None if poses[0] is None else np.asarray(poses))
            for f, (ids, boxes, poses) in sorted(out.items())}


def _frames(args, n_blank):
    """The video's frames (BGR) and fps, or ``n_blank`` black frames at 30 fps."""
    if args.video is None:
        try:
            width, height = (int(v) for v in args.image_size.lower().split("x"))
        except ValueError:
            raise ValueError(f"--image-size must be WIDTHxHEIGHT, got "
                             f"{args.image_size!r}") from None
        blank = np.zeros((height, width, 3), np.uint8)
        return (blank for _ in range(n_blank)), 30.0
    if not args.video.is_file():
        raise FileNotFoundError(f"video not found: {args.video}")
    capture = cv2.VideoCapture(str(args.video))
    if not capture.isOpened():
        raise ValueError(f"OpenCV cannot read the video {args.video}")
    fps = capture.get(cv2.CAP_PROP_FPS) or 30.0

    def read():
        try:
            ok, image = capture.read()
            while ok:
                yield image
                ok, image = capture.read()
        finally:
            capture.release()
    return read(), fps


def run_predict(args):
    """Stream the detections of ``args`` through the saved model; write the outputs."""
    if not args.model.is_file():
        raise FileNotFoundError(f"model file not found: {args.model}")
    for out in (args.output, args.json, args.csv):
        if out is not None and not out.parent.is_dir():
            raise FileNotFoundError(f"folder of the output {out} does not exist")
    model = joblib.load(args.model)
    stream = StreamPredictor(model, tasks=args.tasks, pad=args.pad, max_gap=args.max_gap)
    if args.detections is not None and not args.track:
        detections = read_detections(args.detections)
    elif args.video is not None:
        if args.detections is not None and not args.detections.is_file():
            raise FileNotFoundError(f"detections file not found: {args.detections}")
        detector = "hog" if args.detections is None else MOTDetections(args.detections)
        tracks = track_video(args.video, detector=detector,
                             pose_estimator=None if args.pose == "none" else args.pose,
                             progress=False)
        detections = detections_from_tracks(tracks)
    else:
        raise ValueError("predict needs --video, --detections (tracked) or both")
    if not detections:
        raise ValueError("the detections hold no frame")
    frames, fps = _frames(args, max(detections) + 1)
    records = []

    def annotated():
        for index, image in enumerate(frames):
            if index not in detections:
                yield image
                continue
            ids, boxes, poses = detections[index]
            predictions = stream.update(index, ids, boxes, poses)
            records.append({"frame": index, "predictions": predictions})
            yield draw_overlay(image, ids, boxes, poses, predictions)

    n_frames = write_video(args.output, annotated(), fps=args.fps or fps)
    if args.json is not None:
        args.json.write_text(json.dumps(
            [{"frame": r["frame"],
              "predictions": {str(k): {t: np.asarray(v).tolist() for t, v in p.items()}
                              for k, p in r["predictions"].items()}} for r in records]))
    if args.csv is not None:
        _write_csv(args.csv, records, stream)
    print(f"wrote {n_frames} frames to {args.output}")


def _write_csv(path, records, stream):
    columns = ["frame", "id"]
    for task in stream.tasks_:
        columns += [f"{task}_p{k}" for k in range(_n_classes(records, task))]
    if stream.has_trajectory_:
        end = _first(records, "trajectory")
        columns += (["end_cx", "end_cy"] if end is not None and end.shape[1] == 2
                    else ["end_x1", "end_y1", "end_x2", "end_y2"])
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(columns)
        for rec in records:
            for key, pred in rec["predictions"].items():
                row = [rec["frame"], key]
                for task in stream.tasks_:
                    row += [f"{p:.6g}" for p in pred[task]]
                if stream.has_trajectory_:
                    row += [f"{v:.2f}" for v in np.asarray(pred["trajectory"])[-1]]
                writer.writerow(row)


def _n_classes(records, task):
    first = _first(records, task)
    return 0 if first is None else len(first)


def _first(records, key):
    """The first prediction's ``key`` entry, or None without predictions."""
    for rec in records:
        for pred in rec["predictions"].values():
            return np.asarray(pred[key])
    return None
