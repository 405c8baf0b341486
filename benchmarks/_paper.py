"""The paper protocol's data, splits and models: what paper_table, paper_table_cv and
gait_learning_curve share.

A :class:`Split` holds the train and test windows of one data set at one
observation length (JAAD: the default video split of the behaviour
pedestrians; synthetic: a seeded split by video); the model functions build
the estimators of the paper table's rows on it, unfitted; :func:`fit_task`
fits one on the windows whose label is known.
"""

from dataclasses import dataclass, field

import numpy as np
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import precision_recall_curve
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from benchmarks._common import JAAD_ARCHIVE as JAAD
from estimators import (AttentionOrientationClassifier, DistractionSVC, GaitClassifier,
                        known_labels)
from vrufeat import tasks
from vrufeat.boxes import BoxFeatures
from vrufeat.datasets import load_jaad, make_pedestrians
from vrufeat.metrics import task_average_precision
from vrufeat.pose import ArmAngles, HeadKeypoints, LegGeometry
from vrufeat.scene import SceneContextEncoder
from vrufeat.temporal import TemporalImputer, TemporalPooling
from vrufeat.windows import SlidingWindow

#: ``vrufeat.tasks.TASKS`` in the paper table's column order (GAIT, ATTN, DIST, ORNT, XNG).
TASKS = tuple(tasks.TASKS[i] for i in (0, 1, 3, 2, 4))

#: Observation lengths (frames) of the table.
OBS_LENS = (15, 30)
#: The tasks of the ResNets, which the linear row scores too.
LINEAR_TASKS = ("gait", "attention", "orientation")
#: Name of the ResNets' linear baseline row.
LINEAR_ROW = "Linear on the ResNets' pooled inputs"
COLUMNS = {t: f"{t}_ap" for t in TASKS}


@dataclass
class Settings:
    """Budget knobs: the full run and ``--quick`` differ only here."""

    train_stride: int = 10
    test_stride: int = 6
    synthetic_tracks: int = 150
    synthetic_val_tracks: int = 60
    resnet: dict = field(default_factory=dict)  # ResNet parameters other than their defaults
    width: int = 32  # VRUNet's filters and hidden units are 2 x width; the speed row's ResNet
    lr: float = 1e-3
    vrunet_max_epochs: int = 25
    vrunet_patience: int = 5
    vrunet_traj_weights: tuple = (1.0, 0.1)  # chosen on val
    speed_epochs: int = 1
    speed_repeats: int = 6


#: ``--quick``: the same run on small data and budgets.
QUICK = Settings(train_stride=40, test_stride=40, synthetic_tracks=30, synthetic_val_tracks=9,
                 resnet={"max_epochs": 2, "width": 8}, width=8, vrunet_max_epochs=2,
                 vrunet_patience=1,
                 speed_epochs=1, speed_repeats=2)


@dataclass
class Split:
    """Train and test windows of one data set at one observation length."""

    data: str
    obs_len: int
    train: object
    test: object
    tracks_train: object
    tracks_test: object
    settings: Settings
    crossing_now: np.ndarray  # crossing state at t of each test window, for evaluation only
    val: object = None  # VRUNet's early-stopping windows (JAAD's val split, synthetic: own videos)

    @property
    def has_pose(self):
        return "pose" in self.train.X


@dataclass
class Cell:
    """One table cell: the test AP (None when the model cannot run), what it used, details.

    ``curve`` is the test precision-recall curve ``(recall, precision, positive
    rate)`` (the rate: a random ranking's AP, the chance line), drawn but not
    written to the JSON.
    """

    ap: float | None
    inputs: str
    extra: dict = field(default_factory=dict)
    curve: tuple | None = None


def net_params(split):
    """The ResNets' parameters: their defaults (``--quick``: fewer epochs, narrower)."""
    return {**split.settings.resnet, "random_state": 0}


def scene(split):
    return SceneContextEncoder(columns=split.train.context_names)


def gait_model(split):
    """Leg geometry and ``GaitClassifier`` learning from both legs' order, or box features."""
    if split.has_pose:
        return make_pipeline(LegGeometry(), TemporalImputer(),
                             GaitClassifier(**net_params(split), mirror=LegGeometry.LEG_SWAP))
    return make_pipeline(BoxFeatures(), GaitClassifier(**net_params(split)))


def attention_model(split):
    features = (make_pipeline(HeadKeypoints(), TemporalImputer()) if split.has_pose
                else BoxFeatures())
    return make_pipeline(features, AttentionOrientationClassifier(**net_params(split)))


def distraction_model(split):
    return make_pipeline(ArmAngles(), TemporalImputer(), DistractionSVC(class_weight="balanced"))


def feature_inputs(split):
    return "pose" if split.has_pose else "box (BoxFeatures)"


def fit_task(estimator, split, task):
    """Fit on the train windows whose ``task`` label is known (any of a tuple's tasks).

    A multi-task model (``task`` a tuple) gets the whole label mapping. A network's
    early stopping holds out whole train videos (``groups``).
    """
    train = known_labels(split.train, task, how="any" if isinstance(task, tuple) else "all")
    last = estimator.steps[-1][0]
    groups = ({f"{last}__groups": train.groups}
              if isinstance(final(estimator), (GaitClassifier, AttentionOrientationClassifier))
              else {})
    return estimator.fit(train.X, train.y if isinstance(task, tuple) else train.y[task],
                         **groups)


def test_cell(split, task, proba, inputs):
    """The test AP of ``proba`` for ``task``; for XNG also on windows not yet crossing at t.

    The crossing state at t is used to split the evaluation only: it is never an input.
    """
    y = split.test.y[task]
    cell = Cell(task_average_precision(task, y, proba), inputs, curve=pr_curve(task, y, proba))
    if task == "crossing":
        later = split.crossing_now == 0
        cell.extra = {"ap_not_crossing_at_t": task_average_precision(task, y[later],
                                                                     proba[later]),
                      "n_not_crossing_at_t": int(later.sum()),
                      "positives_not_crossing_at_t": float((y[later] == 1).mean())}
    return cell


def pr_curve(task, y, proba):
    """``(recall, precision, positive rate)`` on the known labels.

    ORNT pools its four one-vs-rest problems (so its positive rate is 1/4).
    """
    known = y >= 0
    y, proba = y[known], np.asarray(proba)[known]
    if task == "orientation":
        y, score = (y[:, None] == np.arange(proba.shape[1])).ravel(), proba.ravel()
    else:
        y, score = y == 1, proba[:, 1]
    precision, recall, _ = precision_recall_curve(y, score)
    return recall, precision, float(np.mean(y))


def predict_task(estimator, X, task):
    proba = estimator.predict_proba(X)
    if isinstance(proba, list):
        proba = proba[list(final(estimator).tasks_).index(task)]
    return proba


def final(estimator):
    return estimator[-1] if hasattr(estimator, "steps") else estimator


def linear_model(split, task):
    """Logistic regression on the pooled, standardised inputs of ``task``'s ResNet."""
    resnet = gait_model(split) if task == "gait" else attention_model(split)
    return make_pipeline(resnet[:-1], TemporalPooling(), StandardScaler(),
                         LogisticRegression(max_iter=1000))


def windows(obs_len, stride):
    return SlidingWindow.paper(obs_len).set_params(stride=stride, attributes=("num_lanes",))


def crossing_at_t(windows, tracks):
    """The crossing state at each window's current frame t (to split the evaluation)."""
    pieces = {}
    for track in tracks:
        pieces.setdefault(track.key, []).append(track)
    now = np.empty(len(windows), dtype=np.int8)
    for i, (video, ped, t) in enumerate(zip(windows.meta["video_id"], windows.meta["ped_id"],
                                            windows.meta["t"])):
        track = next(p for p in pieces[(video, ped)] if p.frames[0] <= t <= p.frames[-1])
        now[i] = track.labels["crossing"][t - track.frames[0]]
    return now


def datasets(settings):
    """``(name, train, val, test)`` tracks of each data set; val is VRUNet's early stopping."""
    s = settings
    synthetic = make_pedestrians(s.synthetic_tracks, random_state=0)
    syn_train, syn_test = synthetic.train_test_split(0.3, random_state=0)
    # VRUNet's early stopping on synthetic data: 20 videos of their own (4 held-out train
    # videos made it stop on noise, at epoch ~9).
    syn_val = make_pedestrians(s.synthetic_val_tracks, random_state=1)
    jaad = [load_jaad(JAAD, subset="beh", split=part) for part in ("train", "val", "test")]
    return [("jaad", *jaad), ("synthetic", syn_train, syn_val, syn_test)]


def splits(settings):
    s = settings
    for data, train, val, test in datasets(settings):
        for obs_len in OBS_LENS:
            test_ws = windows(obs_len, s.test_stride).transform(test)
            val_ws = windows(obs_len, s.train_stride).transform(val)
            yield Split(data, obs_len, windows(obs_len, s.train_stride).transform(train),
                        test_ws, train, test, s, crossing_at_t(test_ws, test), val_ws)
