"""Build the pretrained models shipped in ``estimators/pretrained`` and write their model cards.

Four models, each fitted with a fixed ``random_state`` and scored beside the
simple baselines of its benchmark, in the same run, on data it was not
trained on:

- ``crossing``: gradient boosting on pooled ``BoxFeatures`` (boxes only, no
  traffic context: a video has none), JAAD_all by the crossing protocol
  (``SlidingWindow.crossing_benchmark()``), fitted on the train split and
  scored on the test split, beside logistic regression on the same features
  and "always crossing".
- ``trajectory``: ``BoxTrajectoryRegressor`` on boxes only (the best box
  model of ``benchmarks/jaad_trajectory.py``), JAAD_all by the trajectory
  protocol (15 observed, 45 predicted frames; train windows with stride 2),
  scored on the test split beside ``ConstantVelocity`` (last 10 frames).
- ``gait`` (``GaitClassifier`` on ``LegGeometry``) and
  ``attention_orientation`` (``AttentionOrientationClassifier`` on
  ``HeadKeypoints``): pose only, trained on ``make_pedestrians(...,
  pose_noise="mediapipe")`` at 30 fps, 1920x1080, 1 s windows; scored on
  synthetic pedestrians of another seed and, streamed at the video's own
  frame rate and size through ``StreamPredictor``, on the real people of
  ``vtest.avi`` with the box-derived labels of ``benchmarks/pose_transfer.py``,
  beside logistic regression on the pooled features of the same input.

Every model shares the domain 30 fps, 1920x1080 (JAAD's), so that
``PretrainedModels`` runs them as one. The model files, their cards
(``<name>.json``: training data, protocol, domain, figures, library versions,
licence of the data) and a section of RESULTS.md are this script's output. Two
builds give the same weights and the same figures; the files' bytes still differ,
since torch writes a new serialization id into every tensor it pickles.
Run from the repository root (about 10 minutes on 2 cores)::

    python -m benchmarks.build_pretrained [--archive PATH] [--quick]
"""

import hashlib
import json
import time

import joblib
import numpy as np
from sklearn.dummy import DummyClassifier
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import accuracy_score, balanced_accuracy_score, f1_score, roc_auc_score
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from benchmarks import pose_transfer
from benchmarks._common import JAAD_ARCHIVE, TRAIN_STRIDE, Run, parser
from benchmarks._report import markdown_table, write_results, write_section
from estimators import AttentionOrientationClassifier, BoxTrajectoryRegressor, \
    ConstantVelocity, GaitClassifier
from estimators.pretrained import MODELS_DIR, installed_versions
from vrufeat.augment import augment
from vrufeat.boxes import BoxFeatures
from vrufeat.datasets import fetch_vtest, load_jaad, make_pedestrians
from vrufeat.metrics import task_average_precision, trajectory_errors
from vrufeat.pose import HeadKeypoints, LegGeometry
from vrufeat.stream import StreamPredictor
from vrufeat.temporal import TemporalImputer, TemporalPooling
from vrufeat.windows import SlidingWindow

NAME = "build_pretrained"
SEED = 0
#: The domain every shipped model shares (JAAD's; the synthetic pedestrians are made in it).
FPS, IMAGE_SIZE = 30.0, (1920, 1080)
#: Synthetic training and held-out tracks; pose windows (1 s at 30 fps) and their stride.
N_SYNTHETIC, N_HELD_OUT, POSE_OBS, POSE_STRIDE = 150, 60, 30, 2
JAAD_LICENCE = ("JAAD annotations: MIT licence (Kotseruba, Rasouli, Tsotsos, York "
                "University; github.com/ykotseruba/JAAD)")
SYNTHETIC_LICENCE = "synthetic pedestrians made by vrufeat.datasets.make_pedestrians (ours, MIT)"


# -- crossing -------------------------------------------------------------------------------
def crossing_models(quick):
    boosting = dict(max_iter=20) if quick else {}
    return {
        "shipped: gradient boosting on pooled BoxFeatures": make_pipeline(
            BoxFeatures(), TemporalPooling(),
            HistGradientBoostingClassifier(random_state=SEED, **boosting)),
        "logistic regression on pooled BoxFeatures": make_pipeline(
            BoxFeatures(), TemporalPooling(), StandardScaler(),
            LogisticRegression(max_iter=3000)),
        "always crossing": DummyClassifier(strategy="constant", constant=1),
    }


def crossing_scores(y, proba):
    pred = (proba >= 0.5).astype(int)
    return {"acc": accuracy_score(y, pred), "balanced_acc": balanced_accuracy_score(y, pred),
            "auc": roc_auc_score(y, proba), "f1": f1_score(y, pred)}


def build_crossing(splits, quick):
    sw = SlidingWindow.crossing_benchmark()
    train, test = sw.transform(splits["train"]), sw.transform(splits["test"])
    rows, fitted = [], {}
    for name, model in crossing_models(quick).items():
        model.fit(train.X, train.y["crossing"])
        proba = model.predict_proba(test.X)[:, 1]
        rows.append({"model": name, **crossing_scores(test.y["crossing"], proba)})
        fitted[name] = model
    shipped = next(iter(fitted.values()))
    info = {
        "tasks": ["crossing"], "inputs": ["box"],
        "training_data": f"JAAD_all (behaviour and other pedestrians) default train split: "
                         f"{len(splits['train'])} tracks, {len(train)} windows",
        "protocol": "Kotseruba et al., WACV 2021 (SlidingWindow.crossing_benchmark()): 16 "
                    "observed frames ending 30-60 frames before the crossing event, stride "
                    "3, tracks of at least 76 frames, one label per track; boxes only (no "
                    "traffic context, no ego-vehicle action); no class weights, so the "
                    "probabilities keep JAAD_all's base rate of crossing",
        "test_data": f"JAAD_all default test split: {len(test)} windows "
                     f"({int(test.y['crossing'].sum())} crossing)",
        "obs_len": 16, "horizon": 0, "figures": rows,
        "licence": JAAD_LICENCE}
    return shipped, info


# -- trajectory ----------------------------------------------------------------------------
def build_trajectory(splits, quick):
    train = SlidingWindow.trajectory_benchmark().set_params(stride=TRAIN_STRIDE).transform(
        splits["train"])
    test = SlidingWindow.trajectory_benchmark().transform(splits["test"])
    shipped = BoxTrajectoryRegressor(ego_column=None, random_state=SEED,
                                     **({"max_epochs": 2} if quick else {}))
    models = {"shipped: BoxTrajectoryRegressor (boxes)": shipped,
              "ConstantVelocity (last 10 frames)": ConstantVelocity(n_frames=10)}
    rows = []
    for name, model in models.items():
        model.fit(train.X, train.y)
        rows.append({"model": name, **trajectory_errors(test.y["trajectory"],
                                                        model.predict_trajectory(test.X))})
    info = {
        "tasks": ["trajectory"], "inputs": ["box"],
        "training_data": f"JAAD_all default train split: {len(splits['train'])} tracks, "
                         f"{len(train)} windows (stride {TRAIN_STRIDE})",
        "protocol": "PIE / BiTraP / SGNet trajectory protocol "
                    "(SlidingWindow.trajectory_benchmark()): 15 observed and 45 predicted "
                    "frames (1.5 s), tracks of at least 61 frames, groups dropped; boxes "
                    "only (no ego-vehicle action)",
        "test_data": f"JAAD_all default test split: {len(test)} windows (stride 7); errors "
                     "in squared pixels of 1920x1080",
        "obs_len": 15, "horizon": 45, "figures": rows, "licence": JAAD_LICENCE}
    return shipped, info


# -- pose ----------------------------------------------------------------------------------
def pose_models(task, epochs):
    features = LegGeometry() if task == "gait" else HeadKeypoints()
    net = dict(max_epochs=epochs, lr=1e-3, width=16, class_weight="balanced",
               random_state=SEED)
    network = (GaitClassifier(**net) if task == "gait"
               else AttentionOrientationClassifier(tasks=("attention", "orientation"), **net))
    name = ("GaitClassifier (LegGeometry)" if task == "gait"
            else "AttentionOrientationClassifier (HeadKeypoints)")
    return {f"shipped: {name}": make_pipeline(features, TemporalImputer(), network),
            "logistic regression (pooled)": make_pipeline(
                features, TemporalImputer(), TemporalPooling(), StandardScaler(),
                LogisticRegression(class_weight="balanced", max_iter=2000))}


def _pose_targets(task, ws):
    """``(X, y)`` to fit the model of ``task`` on (known labels only where y is one array)."""
    if task == "gait":
        keep = ws.y["gait"] >= 0
        return ws.X[keep], ws.y["gait"][keep]
    return ws.X, np.column_stack([ws.y["attention"], ws.y["orientation"]])


def stream(model, tracks, tasks, fps, image_size):
    """``{(ped_id, frame): {task: proba}}`` of ``model`` streamed over ``tracks``."""
    predictor = StreamPredictor(model, tasks=tasks, fps=fps, image_size=image_size, max_gap=2)
    by_frame = {}
    for t in tracks:
        for k, f in enumerate(t.frames):
            by_frame.setdefault(int(f), []).append((t, k))
    out = {}
    for f in sorted(by_frame):
        here = by_frame[f]
        pred = predictor.update(f, ids=[t.ped_id for t, _ in here],
                                boxes=np.stack([t.box[k] for t, k in here]),
                                poses=np.stack([t.pose[k] for t, k in here]))
        out.update({(i, f): p for i, p in pred.items()})
    return out


def real_scores(model, tasks, real, fps, size):
    """Balanced accuracy of the streamed model on the known box-derived labels of ``real``."""
    pred = stream(model, real, tasks, fps, size)
    out = {}
    for task in tasks:
        y, p = [], []
        for t in real:
            for k, f in enumerate(t.frames):
                if (t.ped_id, int(f)) in pred and t.labels[task][k] >= 0:
                    y.append(t.labels[task][k])
                    p.append(np.argmax(pred[t.ped_id, int(f)][task]))
        if not y:  # vtest has no labels of this task (attention)
            continue
        out[f"vtest_{task}_balanced_acc"] = balanced_accuracy_score(y, p)
        out[f"vtest_{task}_n"] = len(y)
    return out


def _held_out_ap(model, tasks, held):
    proba = model.predict_proba(held.X)
    proba = proba if isinstance(proba, list) else [proba]
    return {f"synthetic_{t}_ap": task_average_precision(t, held.y[t], p)
            for t, p in zip(tasks, proba)}


def pose_data(quick):
    """What both pose models are trained and scored on: synthetic training and held-out
    windows, and the real people of vtest.avi with their box-derived labels."""
    from vrufeat.video import video_info

    n_train, n_held = (20, 10) if quick else (N_SYNTHETIC, N_HELD_OUT)
    sw = SlidingWindow(obs_len=POSE_OBS, horizon=0, stride=POSE_STRIDE)
    # With every window mirrored too (flip_horizontal), so that a mirrored person gets the
    # same gait and the mirrored orientation.
    train = augment(sw.transform(make_pedestrians(n_train, pose_noise="mediapipe",
                                                  random_state=SEED)), flip=True)
    held = sw.transform(make_pedestrians(n_held, pose_noise="mediapipe", random_state=SEED + 1))
    video = fetch_vtest()
    info = video_info(video)
    fps, size = info["fps"], tuple(info["image_size"])
    rows_gt, pose = pose_transfer.gt_pose(video, pose_transfer.GT)
    real = pose_transfer.real_tracks(rows_gt, pose, size, fps, pose_transfer.RULE)
    return {"n_train": n_train, "n_held": n_held, "train": train, "held": held,
            "real": real, "fps": fps, "size": size}


def build_pose(task, data, quick):
    n_train, n_held, train, held, real, fps, size = (data[k] for k in (
        "n_train", "n_held", "train", "held", "real", "fps", "size"))
    tasks = ("gait",) if task == "gait" else ("attention", "orientation")
    models = pose_models(task, 2 if quick else 10)
    shipped_name, baseline = list(models)
    shipped = models[shipped_name]
    shipped.fit(*_pose_targets(task, train))
    rows = [{"model": shipped_name, **_held_out_ap(shipped, tasks, held),
             **real_scores(shipped, tasks, real, fps, size)}]
    # The baseline fits one task: gait, or orientation (vtest has no attention labels).
    target = tasks[-1]
    known = train.y[target] >= 0
    models[baseline].fit(train.X[known], train.y[target][known])
    rows.append({"model": f"{baseline}, {target}",
                 **_held_out_ap(models[baseline], (target,), held),
                 **real_scores(models[baseline], (target,), real, fps, size)})
    n_classes = {"gait": 2, "attention": 2, "orientation": 4}
    rows.append({"model": "chance", **{f"vtest_{t}_balanced_acc": 1 / n_classes[t]
                                       for t in tasks if t != "attention"}})
    card_info = {
        "tasks": list(tasks), "inputs": ["pose"],
        "training_data": f"make_pedestrians({n_train}, pose_noise='mediapipe', "
                         f"random_state={SEED}): {len(train)} windows (stride {POSE_STRIDE}), "
                         "half of them the others mirrored (augment(flip=True))",
        "protocol": f"windows of {POSE_OBS} observed frames (1 s at 30 fps), label at the "
                    "last frame; balanced class weights; pose-only input. Needs a pose on "
                    "most frames of the window (predict --pose mediapipe --pose-every 1); "
                    "missing keypoints are filled along time (TemporalImputer)",
        "test_data": f"synthetic: make_pedestrians({n_held}, pose_noise='mediapipe', "
                     f"random_state={SEED + 1}), {len(held)} windows (AP); real: the "
                     "ground-truth people of vtest.avi frames 0-399 with mediapipe pose, "
                     f"streamed at {fps:g} fps, {size[0]}x{size[1]} through StreamPredictor, "
                     "labels from the boxes alone (benchmarks/pose_transfer.py's rule; no "
                     "attention labels there), balanced accuracy",
        "obs_len": POSE_OBS, "horizon": 0, "figures": rows, "licence": SYNTHETIC_LICENCE}
    return shipped, card_info


# -- output --------------------------------------------------------------------------------
def for_prediction(model):
    """Drop what only training needs from the skorch nets inside ``model``; return it.

    The optimizers' state (Adam's moments) takes two thirds of a file, and a
    later ``partial_fit`` starts it afresh. The training history keeps one entry
    per epoch (losses, learning rate) without the per-batch records (whose
    unpickling was most of a file's load time) and without the epochs'
    durations (wall-clock times, which would make two builds' files differ).
    Predictions do not change.
    """
    import torch
    from skorch.history import History

    last = model.steps[-1][1] if hasattr(model, "steps") else model
    net = getattr(last, "net_", None)
    if net is None:
        return model
    for value in vars(net).values():
        if isinstance(value, torch.optim.Optimizer):
            value.state.clear()
    net.history_ = History([{k: v for k, v in epoch.items() if k not in ("batches", "dur")}
                            for epoch in net.history_])
    return model


def save(name, model, info, out_dir):
    """Write ``<name>.joblib`` and its card ``<name>.json``; return the card."""
    domain = StreamPredictor(model, tasks=tuple(t for t in info["tasks"] if t != "trajectory")
                             or None)
    if (domain.model_fps_, domain.model_image_size_) != (FPS, IMAGE_SIZE):
        raise ValueError(f"{name} was fitted at {domain.model_fps_} fps, "
                         f"{domain.model_image_size_}, not the shared {FPS} fps, {IMAGE_SIZE}")
    path = out_dir / f"{name}.joblib"
    for_prediction(model)
    joblib.dump(model, path, compress=3)
    data = path.read_bytes()
    card = {"name": name, "file": path.name, "sha256": hashlib.sha256(data).hexdigest(),
            "size_bytes": len(data), "estimator": repr(model), **info,
            "fps": FPS, "image_size": list(IMAGE_SIZE), "versions": installed_versions(),
            "random_state": SEED, "built_by": "python -m benchmarks.build_pretrained"}
    (out_dir / f"{name}.json").write_text(json.dumps(card, indent=1, default=float) + "\n")
    return card


def _format(column):
    if column.startswith(("mse", "c_mse", "cf_mse")):
        return "{:.0f}"  # squared pixels
    return "{:d}" if column.endswith("_n") else "{:.3f}"


def _markdown(cards, wall):
    parts = ["Models shipped in `estimators/pretrained` (`estimators.pretrained.load(name)`, "
             "`PretrainedModels`, `python -m vrufeat predict` without a model file), each "
             "scored beside the simple baselines of its benchmark in this run, on data it "
             "was not trained on. Domain of every model: 30 fps, 1920x1080.\n"]
    for c in cards:
        columns = ["model"] + sorted({k for r in c["figures"] for k in r} - {"model"})
        parts.append(f"**{c['name']}** ({', '.join(c['tasks'])}; {c['size_bytes'] / 1e3:.0f} "
                     f"kB). Training: {c['training_data']}. Protocol: {c['protocol']}. Test: "
                     f"{c['test_data']}.\n\n"
                     + markdown_table(c["figures"], columns, {k: _format(k) for k in columns}))
    return "\n\n".join(parts) + "\n"


def main(argv=None):
    p = parser(__doc__, quick="a smoke run: tiny fits, written to a temporary folder")
    p.add_argument("--archive", default=JAAD_ARCHIVE, help="JAAD annotation archive")
    args = p.parse_args(argv)
    out_dir = MODELS_DIR
    if args.quick:
        import tempfile
        from pathlib import Path
        out_dir = Path(tempfile.mkdtemp())
    with Run() as run:
        splits = {s: load_jaad(args.archive, subset="all", split=s) for s in ("train", "test")}
        pose = pose_data(args.quick)
        built = {"crossing": build_crossing(splits, args.quick),
                 "trajectory": build_trajectory(splits, args.quick),
                 "gait": build_pose("gait", pose, args.quick),
                 "attention_orientation": build_pose("attention_orientation", pose,
                                                     args.quick)}
        cards = [save(name, model, info, out_dir) for name, (model, info) in built.items()]
    md = _markdown(cards, run.wall_s)
    print(md)
    print(f"written to {out_dir}")
    if not args.quick:
        write_results(NAME, {"cards": cards, "wall_s": run.wall_s})
        write_section(NAME, md, run.wall_s)


if __name__ == "__main__":
    main()
