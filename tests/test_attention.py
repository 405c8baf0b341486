"""Tests of AttentionOrientationClassifier and the masked multi-task loss."""

import numpy as np
import pytest
import torch
from skorch.helper import SliceDict
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import FunctionTransformer

from _estimator_helpers import (assert_clone_and_params, assert_deterministic,
                                assert_grid_search, assert_nan_points_to_imputer,
                                assert_not_fitted, assert_roundtrips, assert_shape_errors,
                                pooled_linear_ap, pose_windows)
from estimators import AttentionOrientationClassifier
from estimators.nn import MultiTaskCrossEntropy
from vrufeat.metrics import make_task_scorer, task_average_precision
from vrufeat.pose import HeadKeypoints
from vrufeat.temporal import TemporalImputer

FAST = dict(max_epochs=15, width=8, lr=1e-2, batch_size=32, random_state=0)


def head_data(n=200, T=10, F=21, seed=0):
    """Attention is the sign of feature 0, orientation the signs of features 1 and 2."""
    rng = np.random.RandomState(seed)
    att = rng.randint(0, 2, size=n)
    ori = rng.randint(0, 4, size=n)
    X = rng.normal(scale=0.5, size=(n, T, F))
    X[:, :, 0] += 2 * att[:, None] - 1
    X[:, :, 1] += 2 * (ori[:, None] % 2) - 1
    X[:, :, 2] += 2 * (ori[:, None] // 2) - 1
    return X.astype(np.float32), np.stack([att, ori], axis=1), np.arange(n) // 10


@pytest.fixture(scope="module")
def data():
    return head_data()


def test_learns_both_tasks_with_unknown_labels(data):
    X, Y, _ = data
    Y = Y.copy()
    Y[:100, 0] = -1  # attention unknown: these windows still train orientation
    Y[100:150, 1] = -1
    clf = AttentionOrientationClassifier(**FAST, dropout=0.3).fit(
        X, {"attention": Y[:, 0], "orientation": Y[:, 1]})
    Xt, Yt, _ = head_data(seed=1)
    pred = clf.predict(Xt)
    assert pred.shape == (len(Xt), 2)
    assert (pred == Yt).mean(axis=0).min() > 0.85
    probas = clf.predict_proba(Xt)
    assert [p.shape for p in probas] == [(len(Xt), 2), (len(Xt), 4)]
    assert clf.tasks_ == ("attention", "orientation")
    assert [c.tolist() for c in clf.classes_] == [[0, 1], [0, 1, 2, 3]]
    assert clf.score(Xt, Yt) == pytest.approx((pred == Yt).mean())
    for task in clf.tasks_:
        ap = make_task_scorer(task)(clf, Xt, {"attention": Yt[:, 0], "orientation": Yt[:, 1]})
        assert ap > 0.9


def test_defaults_beat_a_linear_model_on_pooled_head_keypoints():
    """On synthetic pose split by video, both default heads beat their linear baselines.

    The baselines (benchmarks/paper_table.py's): logistic regression per task
    on the standardised temporal statistics of the same head keypoints. 100
    tracks (about 600 train windows) keep the test under a minute.
    """
    train, test = pose_windows(100, seed=3)
    features = make_pipeline(HeadKeypoints(), TemporalImputer())
    deep = make_pipeline(features, AttentionOrientationClassifier(random_state=0))
    probas = deep.fit(train.X, train.y).predict_proba(test.X)
    for task, proba in zip(deep[-1].tasks_, probas):
        ap = task_average_precision(task, test.y[task], proba)
        assert ap > pooled_linear_ap(features, task, train, test), task


def test_mapping_y_and_1d_y(data):
    X, Y, _ = data
    clf = AttentionOrientationClassifier(**{**FAST, "max_epochs": 1})
    clf.fit(X, {"orientation": Y[:, 1], "attention": Y[:, 0], "gait": Y[:, 0]})
    assert clf.predict(X).shape == (len(X), 2)
    single = AttentionOrientationClassifier(**{**FAST, "max_epochs": 1}, tasks=("attention",))
    single.fit(X, Y[:, 0])
    assert single.predict(X).shape == (len(X),) and single.predict_proba(X).shape == (len(X), 2)
    # In a plain y, -1 is a class like any other.
    plain = AttentionOrientationClassifier(**{**FAST, "max_epochs": 1}).fit(
        X, np.where(Y == 0, -1, Y))
    assert [c.tolist() for c in plain.classes_] == [[-1, 1], [-1, 1, 2, 3]]
    with pytest.raises(ValueError, match=r"shape \(n_samples, 2\)"):
        clf.fit(X, Y[:, 0])
    with pytest.raises(ValueError, match="task_weights"):
        clf.set_params(task_weights=(1.0,)).fit(X, Y)


def test_loss_masks_unknown_labels_and_weighs_tasks():
    torch.manual_seed(0)
    logits = (torch.randn(6, 2), torch.randn(6, 4))
    y = torch.tensor([[0, 1], [1, -1], [-1, 3], [1, 2], [0, -1], [-1, 0]])
    loss = MultiTaskCrossEntropy([1.0, 0.5])(logits, y)
    ce = torch.nn.functional.cross_entropy
    known_a, known_o = y[:, 0] >= 0, y[:, 1] >= 0
    expected = (ce(logits[0][known_a], y[known_a, 0])
                + 0.5 * ce(logits[1][known_o], y[known_o, 1]))
    assert float(loss) == pytest.approx(float(expected), rel=1e-6)
    weight = torch.tensor([1.0, 3.0])
    weighted = MultiTaskCrossEntropy([1.0, 0.0], [weight, None])(logits, y)
    assert float(weighted) == pytest.approx(
        float(ce(logits[0][known_a], y[known_a, 0], weight=weight)), rel=1e-6)


def test_task_weight_zero_leaves_that_head_untrained(data):
    X, Y, _ = data
    clf = AttentionOrientationClassifier(**FAST, task_weights=(1.0, 0.0)).fit(X, Y)
    acc = (clf.predict(X) == Y).mean(axis=0)
    assert acc[0] > 0.9 and acc[1] < 0.6


def test_clone_params_roundtrips_determinism_bad_input(data, tmp_path):
    X, Y, _ = data
    clf = AttentionOrientationClassifier(**{**FAST, "max_epochs": 2})
    assert_clone_and_params(clf)
    assert_roundtrips(clf, X, Y, tmp_path)
    assert_deterministic(clf, X, Y)
    assert_not_fitted(clf, X)
    assert_shape_errors(clf, X, Y)
    assert_nan_points_to_imputer(clf, X, Y)


def test_grid_search_in_pipeline(data):
    X, Y, groups = data
    pipe = make_pipeline(FunctionTransformer(),
                         AttentionOrientationClassifier(**{**FAST, "max_epochs": 2}))
    y = SliceDict(attention=Y[:, 0], orientation=Y[:, 1])
    grid = {"attentionorientationclassifier__task_weights": [(1.0, 1.0), (1.0, 0.5)]}
    assert_grid_search(pipe, grid, X, y, groups)  # scored by the mean per-task accuracy
