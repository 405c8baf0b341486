"""Shared assertions of the estimator tests: round-trips, determinism, bad input, search."""

import pickle

import joblib
import numpy as np
import pytest
import torch
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.model_selection import GridSearchCV, GroupKFold

torch.set_num_threads(1)  # tiny nets on shared cores: a second thread only adds contention


def outputs(est, X):
    """Every prediction method's output, as a list of arrays."""
    out = [np.asarray(est.predict(X))]
    proba = est.predict_proba(X)
    out += [np.asarray(p) for p in (proba if isinstance(proba, list) else [proba])]
    if hasattr(est, "decision_function"):
        out.append(np.asarray(est.decision_function(X)))
    return out


def assert_same_outputs(a, b, X):
    for pa, pb in zip(outputs(a, X), outputs(b, X), strict=True):
        np.testing.assert_array_equal(pa, pb)


def assert_clone_and_params(est):
    params = est.get_params(deep=False)
    copy = clone(est)
    assert copy is not est and copy.get_params(deep=False).keys() == params.keys()
    for name, value in copy.get_params(deep=False).items():
        if hasattr(value, "get_params"):  # nested estimators are cloned, not shared
            assert value is not params[name]
            assert value.get_params().keys() == params[name].get_params().keys()
        else:
            assert value == params[name]
    name = next(iter(params))
    copy.set_params(**{name: params[name]})
    assert copy.get_params()[name] is params[name]


def assert_roundtrips(est, X, y, tmp_path):
    """Pickle and joblib round-trips of a fitted estimator predict the same."""
    est = clone(est).fit(X, y)
    assert_same_outputs(est, pickle.loads(pickle.dumps(est)), X)
    path = tmp_path / "model.joblib"
    joblib.dump(est, path)
    assert_same_outputs(est, joblib.load(path), X)


def assert_deterministic(est, X, y):
    """The same random_state gives the same predictions."""
    a = clone(est).set_params(random_state=0).fit(X, y)
    b = clone(est).set_params(random_state=0).fit(X, y)
    assert_same_outputs(a, b, X)


def assert_not_fitted(est, X):
    for method in ("predict", "predict_proba"):
        with pytest.raises(NotFittedError):
            getattr(clone(est), method)(X)


def assert_shape_errors(est, X, y):
    """A window shape that differs from fit raises a ValueError naming the expected shape."""
    est = clone(est).fit(X, y)
    if X.ndim == 2:
        with pytest.raises(ValueError, match=f"expecting {X.shape[1]} features"):
            est.predict(X[:, :-1])
        return
    expected = "(n_samples, " + ", ".join(map(str, X.shape[1:])) + ")"
    for Xb in (X[:, :-1], X[..., :-1], X[:, 0]):
        with pytest.raises(ValueError) as info:
            est.predict(Xb)
        assert expected in str(info.value)


def assert_nan_points_to_imputer(est, X, y):
    Xn = X.copy()
    Xn.flat[0] = np.nan
    with pytest.raises(ValueError, match="NaN.*TemporalImputer"):
        clone(est).fit(Xn, y)
    fitted = clone(est).fit(X, y)
    with pytest.raises(ValueError, match="NaN.*TemporalImputer"):
        fitted.predict(Xn)
    assert np.isnan(Xn.flat[0]) and np.isnan(Xn).sum() == 1  # the input is not modified


def assert_grid_search(pipe, grid, X, y, groups, scoring=None):
    """GridSearchCV with two workers and GroupKFold over a Pipeline holding the estimator."""
    search = GridSearchCV(pipe, grid, cv=GroupKFold(n_splits=2), n_jobs=2, scoring=scoring,
                          error_score="raise")
    search.fit(X, y, groups=groups)
    scores = search.cv_results_["mean_test_score"]
    assert len(scores) == len(list(search.cv_results_["params"])) and np.all(np.isfinite(scores))
    return search


def pose_windows(n_tracks, seed, obs_len=15):
    """Train and test windows of synthetic pedestrians, split 70/30 by video (not by window)."""
    from vrufeat.datasets import make_pedestrians
    from vrufeat.windows import SlidingWindow

    train, test = make_pedestrians(n_tracks, random_state=seed).train_test_split(
        0.3, random_state=seed)
    windows = SlidingWindow.paper(obs_len).set_params(stride=10)
    return windows.transform(train), windows.transform(test)


def pooled_linear_ap(features, task, train, test):
    """Test AP of logistic regression on the standardised ``TemporalPooling`` of ``features``."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    from vrufeat.metrics import task_average_precision
    from vrufeat.temporal import TemporalPooling

    linear = make_pipeline(clone(features), TemporalPooling(), StandardScaler(),
                           LogisticRegression(max_iter=1000)).fit(train.X, train.y[task])
    return task_average_precision(task, test.y[task], linear.predict_proba(test.X))
