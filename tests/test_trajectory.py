"""Tests of the box-trajectory regressors: ConstantVelocity and BoxTrajectoryRegressor."""

import pickle

import numpy as np
import pytest
import torch
from skorch.helper import SliceDict
from sklearn.base import clone, is_regressor
from sklearn.exceptions import NotFittedError
from sklearn.model_selection import GridSearchCV, GroupKFold, cross_val_score
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import FunctionTransformer

from estimators import BoxTrajectoryRegressor, ConstantVelocity
from vrufeat.boxes import mirror_boxes
from estimators.nn.mirror import mirror_box_groups
from vrufeat.metrics import make_task_scorer, trajectory_errors


# -- ConstantVelocity ---------------------------------------------------------

def test_constant_velocity_extrapolates_linear_motion():
    t = np.arange(20, dtype=float)
    box = np.stack([3 * t, 100 - t, 3 * t + 10, 150 - t], axis=1)
    X = SliceDict(box=np.stack([box[:10], box[5:15]]))
    future = np.stack([box[10:15], box[15:20]])
    cv = ConstantVelocity().fit(X, SliceDict(trajectory=future))
    assert cv.horizon_ == 5 and cv.obs_len_ == 10
    assert np.allclose(cv.predict_trajectory(X), future)
    assert np.allclose(cv.predict_trajectory(X["box"]), future)


def test_constant_velocity_uses_the_last_frames():
    box = np.zeros((1, 6, 4))
    box[0, 3:, 0] = [1.0, 2.0, 3.0]  # still, then moving 1 px per frame
    mean_all = ConstantVelocity(horizon=1).fit(box).predict_trajectory(box)[0, 0, 0]
    recent = ConstantVelocity(horizon=1, n_frames=3).fit(box).predict_trajectory(box)[0, 0, 0]
    assert np.isclose(mean_all, 3 + 3 / 5) and np.isclose(recent, 4.0)


def test_constant_velocity_sklearn_basics():
    box = np.random.default_rng(0).uniform(0, 100, (4, 5, 4))
    cv = ConstantVelocity(n_frames=3)
    assert clone(cv).get_params() == {"horizon": None, "n_frames": 3}
    fitted = cv.fit(box)
    assert fitted.horizon_ == 45
    again = pickle.loads(pickle.dumps(fitted))
    assert np.array_equal(again.predict_trajectory(box), fitted.predict_trajectory(box))


@pytest.mark.parametrize("X, params, match", [
    (np.full((2, 5, 4), np.nan), {}, "NaN"),
    (np.zeros((2, 5, 3)), {}, "shape"),
    (np.zeros((2, 5, 4)), {"n_frames": 9}, "n_frames"),
    (np.zeros((2, 5, 4)), {"horizon": 0}, "horizon"),
    (SliceDict(pose=np.zeros((2, 5, 17, 3))), {}, r"needs X\['box'\]"),
])
def test_constant_velocity_bad_input(X, params, match):
    with pytest.raises(ValueError, match=match):
        ConstantVelocity(**params).fit(X)


def test_constant_velocity_checks_frames_at_predict():
    cv = ConstantVelocity().fit(np.zeros((2, 5, 4)))
    with pytest.raises(ValueError, match="fitted with 5"):
        cv.predict_trajectory(np.zeros((2, 4, 4)))
    with pytest.raises(NotFittedError):
        ConstantVelocity().predict_trajectory(np.zeros((2, 4, 4)))


# -- BoxTrajectoryRegressor -----------------------------------------------------

def _moving_boxes(n=96, obs=10, horizon=6, seed=0):
    rng = np.random.default_rng(seed)
    start = np.concatenate([rng.uniform(100, 1700, (n, 1, 1)), rng.uniform(300, 600, (n, 1, 1))],
                           axis=2)
    size = rng.uniform(40, 200, (n, 1, 1)) * np.array([0.4, 1.0])
    speed = rng.normal(0, 4, (n, 1, 2))
    t = np.arange(obs + horizon)[None, :, None]
    corner = start + speed * t
    boxes = np.concatenate([corner, corner + size], axis=2)
    context = np.zeros((n, obs, 5), dtype=np.int8)
    context[..., 4] = rng.integers(0, 5, (n, 1))
    return SliceDict(box=boxes[:, :obs], context=context), SliceDict(trajectory=boxes[:, obs:])


def test_box_trajectory_regressor_learns_motion_and_is_deterministic():
    X, y = _moving_boxes()
    params = dict(hidden=32, max_epochs=40, lr=3e-3, early_stopping=False, random_state=0)
    model = BoxTrajectoryRegressor(**params).fit(X, y)
    pred = model.predict_trajectory(X)
    assert pred.shape == y["trajectory"].shape
    still = np.repeat(X["box"][:, -1:], 6, axis=1)
    err = trajectory_errors(y["trajectory"], pred)["c_mse"]
    assert err < 0.5 * trajectory_errors(y["trajectory"], still)["c_mse"]
    again = BoxTrajectoryRegressor(**params).fit(X, y)
    assert np.array_equal(again.predict_trajectory(X), pred)
    restored = pickle.loads(pickle.dumps(model))
    assert np.array_equal(restored.predict_trajectory(X), pred)


def test_box_trajectory_flip_average_is_mirror_symmetric():
    X, y = _moving_boxes(n=32)
    model = BoxTrajectoryRegressor(hidden=8, max_epochs=1, random_state=0).fit(X, y)
    mirrored = SliceDict(box=mirror_boxes(X["box"], 1920), context=X["context"])
    # Averaging with the mirrored prediction makes the model exactly equivariant.
    assert np.allclose(mirror_boxes(model.predict_trajectory(mirrored), 1920),
                       model.predict_trajectory(X), atol=1e-3)


def test_box_features_of_a_mirrored_window_are_the_mirrored_features():
    X, y = _moving_boxes(n=8)
    model = BoxTrajectoryRegressor(hidden=8, max_epochs=1, random_state=0).fit(X, y)
    a = model._inputs(X, X["box"].astype(float), reset=False)
    b = model._inputs(X, mirror_boxes(X["box"], 1920), reset=False)
    assert np.allclose(mirror_box_groups(torch.from_numpy(a["seq"])).numpy(), b["seq"],
                       atol=1e-5)
    assert np.allclose(a["pos"] * [-1, 1, 1, 1], b["pos"], atol=1e-6)
    seq = torch.from_numpy(a["seq"])
    assert torch.equal(mirror_box_groups(mirror_box_groups(seq)), seq)


@pytest.mark.parametrize("X, params, match", [
    (SliceDict(box=np.zeros((4, 5, 4))), {}, r"needs X\['context'\]"),
    (SliceDict(box=np.zeros((4, 5, 4)), context=np.zeros((4, 5, 3))), {}, "ego_column"),
    (SliceDict(box=np.full((4, 5, 4), np.nan)), {"ego_column": None}, "NaN"),
])
def test_box_trajectory_regressor_bad_input(X, params, match):
    with pytest.raises(ValueError, match=match):
        BoxTrajectoryRegressor(max_epochs=1, **params).fit(X, np.zeros((4, 3, 4)))


# -- the scikit-learn vocabulary ------------------------------------------------

def test_predict_is_the_trajectory_and_score_its_negated_mse():
    X, y = _moving_boxes(n=12)
    for model in (ConstantVelocity(), BoxTrajectoryRegressor(hidden=8, max_epochs=1,
                                                             random_state=0)):
        model.fit(X, y)
        assert is_regressor(model)
        np.testing.assert_array_equal(model.predict(X), model.predict_trajectory(X))
        mse = np.mean((model.predict(X) - y["trajectory"]) ** 2)
        assert model.score(X, y) == pytest.approx(-mse)
        assert model.score(X, y["trajectory"]) == pytest.approx(-mse)
    # Constant motion: the constant-velocity baseline is exact.
    assert ConstantVelocity().fit(X, y).score(X, y) == pytest.approx(0, abs=1e-9)
    weights = np.r_[np.ones(6), np.zeros(6)]
    cv = ConstantVelocity(n_frames=2).fit(X, y)
    noisy = SliceDict(trajectory=y["trajectory"] + np.arange(12)[:, None, None])
    assert cv.score(X, noisy, sample_weight=weights) == pytest.approx(
        -np.mean(np.arange(6) ** 2))


def test_scoring_through_a_pipeline_and_grid_search():
    X, y = _moving_boxes(n=24)
    groups = np.arange(24) // 4
    pipe = make_pipeline(FunctionTransformer(lambda X: X), ConstantVelocity())
    scorer = make_task_scorer("trajectory", "c_mse")
    pipe.fit(X, y)
    expected = -trajectory_errors(y["trajectory"], pipe.predict(X))["c_mse"]
    assert scorer(pipe, X, y) == pytest.approx(expected)
    search = GridSearchCV(pipe, {"constantvelocity__n_frames": [2, 10]}, cv=GroupKFold(3),
                          scoring=scorer).fit(X, y, groups=groups)
    assert search.best_score_ == pytest.approx(0, abs=1e-9)
    # The estimator's own score (negated MSE) drives a plain cross_val_score.
    scores = cross_val_score(ConstantVelocity(n_frames=2), X, y, groups=groups, cv=GroupKFold(3))
    assert np.allclose(scores, 0, atol=1e-9)


def test_explicit_validation_set_and_groups_for_early_stopping():
    X, y = _moving_boxes(n=48)
    params = dict(hidden=8, max_epochs=3, early_stopping=True, patience=5, random_state=0)
    grouped = BoxTrajectoryRegressor(**params).fit(X, y, groups=np.arange(48) // 8)
    valid = sum(b.get("valid_batch_size", 0) for b in grouped.net_.history[0, "batches"])
    assert valid == 8  # 10% of 6 groups of 8: one whole group
    Xv, yv = _moving_boxes(n=16, seed=1)
    explicit = BoxTrajectoryRegressor(**params).fit(X, y, X_val=Xv, y_val=yv)
    valid = sum(b.get("valid_batch_size", 0) for b in explicit.net_.history[0, "batches"])
    assert valid == 16
    with pytest.raises(ValueError, match="future frames"):
        BoxTrajectoryRegressor(**params).fit(X, y, X_val=Xv,
                                             y_val=yv["trajectory"][:, :3])
