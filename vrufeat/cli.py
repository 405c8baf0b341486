"""The command line, ``python -m vrufeat``: fit a model, and run one over a video."""

import argparse
import importlib
import json
import sys
import warnings
from importlib.metadata import entry_points
from pathlib import Path

import joblib
import numpy as np
from sklearn.pipeline import make_pipeline

from .datasets import load_jaad, load_sample, make_pedestrians
from .video import MOTDetections, TrackedDetections, VideoPredictor, read_mot_detections
from .video._given import JSON_LAYOUT
from .video._table import TABLE_COLUMNS
from .windows import SlidingWindow

DETECTIONS_HELP = """\
pedestrians per frame: a MOT Challenge file (det.txt / gt.txt lines
"frame,id,x,y,w,h,score,..."; frame 1 is the video's first frame; id -1 everywhere is an
untracked det.txt, which is tracked here) or """ + JSON_LAYOUT

#: Entry-point group under which packages register estimators for ``fit --estimator``.
ESTIMATOR_GROUP = "vrufeat.models"
#: Entry-point group of pretrained model sets: ``predict`` without a model file calls the
#: one named ``default`` with ``pose=True/False`` and runs the fitted model it returns.
PRETRAINED_GROUP = "vrufeat.pretrained"


def build_parser():
    """The argument parser of ``python -m vrufeat`` (subcommands ``fit`` and ``predict``).

    Examples
    --------
    >>> from vrufeat.cli import build_parser
    >>> args = build_parser().parse_args(["fit", "--data", "synthetic", "-o", "m.joblib"])
    >>> args.command, args.estimator
    ('fit', 'vrunet')
    """
    parser = argparse.ArgumentParser(
        prog="python -m vrufeat",
        description="Fit VRU intent models on tracks and run them over videos.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_fit(sub)
    _add_predict(sub)
    return parser


def _add_fit(sub):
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
    fit.add_argument("--estimator", default="vrunet",
                     help="the estimator: a name registered under the entry-point group "
                          f"{ESTIMATOR_GROUP!r} (this project registers vrunet, gait, "
                          "attention, distraction, crossing, constant_velocity, "
                          "box_trajectory) or an import path of a class "
                          "(default: %(default)s)")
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


def _add_predict(sub):
    pred = sub.add_parser("predict", help="run a saved model over a video frame by frame",
                          description="Detect, track and (optionally) estimate the pose of "
                                      "the people of a video, or read them from a file, run "
                                      "a saved model on every frame (VideoPredictor), and "
                                      "write the annotated mp4 and the table of per-frame "
                                      "predictions.",
                          formatter_class=argparse.RawDescriptionHelpFormatter,
                          epilog="DETECTIONS: " + DETECTIONS_HELP)
    pred.add_argument("model", type=Path, nargs="?", default=None,
                      help="a model saved by 'fit' (joblib); without it, the pretrained "
                           "models shipped with the package (crossing and trajectory from "
                           "boxes, trained on JAAD; with --pose, gait, attention and "
                           "orientation from pose, trained on synthetic pedestrians)")
    pred.add_argument("--video", type=Path,
                      help="input video; without it, frames are blank (--image-size)")
    pred.add_argument("--detections", type=Path,
                      help="pedestrians per frame (see DETECTIONS below); without it the "
                           "video's people are found by --detector and tracked")
    pred.add_argument("--detector", choices=("foreground", "hog"), default="foreground",
                      help="people detector without --detections: HOG on the moving parts "
                           "of a fixed camera's frames, or HOG on whole frames (a moving "
                           "camera) (default: %(default)s)")
    pred.add_argument("--track", action="store_true",
                      help="track the boxes of --detections here even if the file has ids")
    pred.add_argument("--pose", choices=("none", "mediapipe"), default="none",
                      help="pose estimator on the tracked boxes (mediapipe needs the video "
                           "extra; default: %(default)s)")
    pred.add_argument("--image-size", default="1920x1080",
                      help="WIDTHxHEIGHT of blank frames without --video "
                           "(default: %(default)s)")
    pred.add_argument("--fps", type=float, default=None,
                      help="the video's frame rate, for files whose rate OpenCV cannot read "
                           "(default: the video's; 30 for blank frames)")
    pred.add_argument("--start", type=int, default=0,
                      help="first frame to process (default: %(default)s)")
    pred.add_argument("--stop", type=int, default=None,
                      help="frame to stop before (default: the end)")
    pred.add_argument("--step", type=int, default=1,
                      help="process every STEP-th frame (default: %(default)s)")
    pred.add_argument("--detect-every", type=int, default=1,
                      help="detect on every N-th processed frame, the tracker predicts the "
                           "boxes in between (default: %(default)s)")
    pred.add_argument("--pose-every", type=int, default=5,
                      help="estimate each track's pose every N-th processed frame "
                           "(default: %(default)s)")
    pred.add_argument("--tasks", nargs="+",
                      help="names of the model's predict_proba outputs, for single-task "
                           "classifiers (e.g. --tasks gait)")
    pred.add_argument("--label",
                      help="the task every label shows (default: each person's most "
                           "confident)")
    pred.add_argument("--pad", action="store_true",
                      help="also predict tracks younger than the model's observation length, "
                           "their first frame repeated (for models trained on padded windows)")
    pred.add_argument("--max-gap", type=int, default=2,
                      help="frames a track may be missing before the model forgets it "
                           "(default: %(default)s)")
    pred.add_argument("--quiet", action="store_true", help="no progress bar")
    pred.add_argument("-o", "--output", type=Path, required=True,
                      help="annotated mp4 to write")
    pred.add_argument("--json", type=Path, help="write the table as JSON (a list of rows)")
    pred.add_argument("--csv", type=Path, help="write the table as CSV")
    pred.add_argument("--parquet", type=Path,
                      help="write the table as Parquet (needs pandas and pyarrow)")
    pred.epilog += ("\n\nTABLE: one row per frame and pedestrian: " + ", ".join(TABLE_COLUMNS)
                    + ", then per task its class and class probabilities (<task>_<class>) "
                      "and, for trajectory models, end_frame, end_x1 .. end_y2.")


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
    """The class named by a registered name (``"vrunet"``) or an import path (``"pkg.mod.Cls"``).

    Names are the entry points of the group ``vrufeat.models`` of the
    installed packages (a package registers its estimators in its metadata,
    e.g. ``[options.entry_points]`` of its setup.cfg), so the command line
    knows them without naming any package here.

    Examples
    --------
    >>> from vrufeat.cli import resolve_estimator
    >>> resolve_estimator("sklearn.dummy.DummyClassifier").__name__
    'DummyClassifier'
    >>> resolve_estimator("constant_velocity").__name__
    'ConstantVelocity'
    """
    registered = {ep.name: ep for ep in entry_points(group=ESTIMATOR_GROUP)}
    if path in registered:
        try:
            return registered[path].load()
        except (ImportError, AttributeError) as exc:
            raise ImportError(f"the estimator registered as {path!r} does not import "
                              f"({exc}); reinstall the package that registers it") from None
    module, _, name = path.rpartition(".")
    if not module:
        raise ValueError(f"{path!r} is neither a registered estimator "
                         f"({', '.join(sorted(registered)) or 'none registered: reinstall'}) "
                         "nor an import path like 'package.module.Class'")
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
def load_model(path):
    """A model saved by ``fit`` (joblib), or a ValueError that names the file.

    Examples
    --------
    >>> import os, tempfile
    >>> from vrufeat.cli import load_model
    >>> path = os.path.join(tempfile.mkdtemp(), "notes.txt")
    >>> _ = open(path, "w").write("not a model")
    >>> try:
    ...     load_model(path)
    ... except ValueError as exc:
    ...     print(str(exc)[-56:])
    is not a model saved by 'python -m vrufeat fit' (joblib)
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"model file not found: {path}")
    try:
        model = joblib.load(path)
    # A corrupt or foreign file fails inside pickle with any of many exception types
    # (UnpicklingError, EOFError, KeyError, ValueError, ...): all mean the same here.
    except Exception as exc:
        raise ValueError(f"{path} ({type(exc).__name__}: {exc}) is not a model saved by "
                         "'python -m vrufeat fit' (joblib)") from None
    if not hasattr(model, "fit"):
        raise ValueError(f"{path} holds a {type(model).__name__}, which is not a model saved "
                         "by 'python -m vrufeat fit' (joblib)")
    return model


def load_pretrained(pose):
    """The pretrained models registered as ``default`` under ``PRETRAINED_GROUP``, fitted.

    ``pose`` says whether the tracks will carry pose (the models that read
    pose are left out without it). The package that ships them registers
    the entry point, so the command line names no package of models.

    Examples
    --------
    >>> from vrufeat.cli import load_pretrained
    >>> load_pretrained(pose=False).tasks_
    ('crossing',)
    """
    found = {ep.name: ep for ep in entry_points(group=PRETRAINED_GROUP)}
    if "default" not in found:
        raise ImportError(f"no pretrained models are installed (no entry point 'default' in "
                          f"the group {PRETRAINED_GROUP!r}): give a model file saved by "
                          "'python -m vrufeat fit', or reinstall vrufeat")
    return found["default"].load()(pose=pose)


def front_end(args):
    """The detector, tracker and pose estimator that ``predict`` runs with ``args``.

    A tracked ``--detections`` file serves all three (its ids, and its poses where it
    has them); an untracked ``det.txt`` (ids -1) or ``--track`` gives its boxes to
    :class:`~vrufeat.video.ByteTracker`; without ``--detections`` the video's
    people are found by ``--detector`` (:class:`~vrufeat.video.ForegroundDetector`
    by default).
    """
    pose = None if args.pose == "none" else args.pose
    if args.detections is None:
        if args.video is None:
            raise ValueError("predict needs --video, --detections or both")
        return args.detector, "bytetrack", pose
    if not args.detections.is_file():
        raise FileNotFoundError(f"detections file not found: {args.detections}")
    if args.track or _untracked(args.detections):
        return MOTDetections(args.detections), "bytetrack", pose
    given = TrackedDetections.read(args.detections)
    if given.has_poses and pose is None:
        pose = given
    return given, given, pose


def _untracked(path):
    """Whether a MOT file has no track ids at all (-1 on every line); mixed ids are refused."""
    if path.suffix.lower() == ".json":
        return False
    ids = np.concatenate([rec[2] for rec in read_mot_detections(path, ids=True).values()]
                         or [np.zeros(0)])
    if (ids < 0).all():
        return len(ids) > 0
    if (ids < 0).any():
        raise ValueError(f"{path} has track ids on some lines and -1 on others: give a "
                         "tracked file, or --track to track its boxes here")
    return False


def _source(args, frames):
    """The video file, or blank frames of ``--image-size`` over the detections' frames."""
    if args.video is not None:
        if not args.video.is_file():
            raise FileNotFoundError(f"video not found: {args.video}")
        return args.video, args.fps
    try:
        width, height = (int(v) for v in args.image_size.lower().split("x"))
    except ValueError:
        raise ValueError(f"--image-size must be WIDTHxHEIGHT, got {args.image_size!r}") from None
    blank = np.zeros((height, width, 3), np.uint8)
    stop = frames[-1] + 1 if args.stop is None else args.stop
    return ((f, blank) for f in range(args.start, stop, args.step)), args.fps or 30.0


def run_predict(args):
    """Run the saved model of ``args`` over the video or detections; write the outputs.

    Without a model file, the pretrained models (:func:`load_pretrained`) run:
    those reading pose only where the tracks have pose (``--pose`` or poses
    in ``--detections``).
    """
    model = load_model(args.model) if args.model is not None else None
    for out in (args.output, args.json, args.csv, args.parquet):
        if out is not None and not out.parent.is_dir():
            raise FileNotFoundError(f"folder of the output {out} does not exist")
    detector, tracker, pose = front_end(args)
    if model is None:
        model = load_pretrained(pose=pose is not None)
        outputs = tuple(model.tasks_) + (("trajectory",) if model.horizon_ else ())
        print(f"no model file given: the pretrained models ({', '.join(outputs)})")
    # Poses read from a file are trusted; estimated ones also judge whether a box is a person.
    trusted = {"min_visible_fraction": 0.0} if pose is detector else {}
    video = VideoPredictor(model, detector, tracker, pose, detect_every=args.detect_every,
                           pose_every=args.pose_every, tasks=args.tasks, pad=args.pad,
                           max_gap=args.max_gap, **trusted)
    frames = detector.frames if isinstance(detector, TrackedDetections) else [0]
    source, fps = _source(args, frames)
    result = video.run(source, args.start, args.stop, args.step, fps=fps,
                       output=args.output, progress=not args.quiet, label=args.label)
    for path in (args.json, args.csv, args.parquet):
        if path is not None:
            result.write(path)
    n_people = len({r["track_id"] for r in result.rows})
    print(f"wrote {result.n_frames} frames to {args.output} ({n_people} tracks, "
          f"{len(result.rows)} table rows, {result.n_frames / max(sum(result.timings.values()), 1e-9):.1f} "
          "frames/s)")


def read_detections(path):
    """Deprecated: use ``vrufeat.video.TrackedDetections.read(path).by_frame``.

    Examples
    --------
    >>> import os, tempfile, warnings
    >>> from vrufeat.cli import read_detections
    >>> path = os.path.join(tempfile.mkdtemp(), "det.txt")
    >>> _ = open(path, "w").write("1,3,10,20,30,60,1\\n")
    >>> with warnings.catch_warnings(record=True):
    ...     read_detections(path)[0][0]
    [3]
    """
    warnings.warn("vrufeat.cli.read_detections is deprecated and will be removed in 0.3: use "
                  "vrufeat.video.TrackedDetections.read(path).by_frame", FutureWarning,
                  stacklevel=2)
    return TrackedDetections.read(path).by_frame


def detections_from_tracks(tracks):
    """Deprecated: use ``vrufeat.video.TrackedDetections.from_tracks(tracks).by_frame``.

    Examples
    --------
    >>> import warnings
    >>> from vrufeat.datasets import Track
    >>> from vrufeat.cli import detections_from_tracks
    >>> with warnings.catch_warnings(record=True):
    ...     dets = detections_from_tracks([Track("v", "a", [0, 1], [[0, 0, 5, 9]] * 2)])
    >>> dets[1][0]
    ['a']
    """
    warnings.warn("vrufeat.cli.detections_from_tracks is deprecated and will be removed in "
                  "0.3: use vrufeat.video.TrackedDetections.from_tracks(tracks).by_frame",
                  FutureWarning, stacklevel=2)
    return TrackedDetections.from_tracks(tracks).by_frame
