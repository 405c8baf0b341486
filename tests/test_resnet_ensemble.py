"""Tests of the ResNet ensembles' linear member: scikit-learn's logistic regression, frozen."""

import numpy as np
import pytest
import torch
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from estimators import AttentionOrientationClassifier, GaitClassifier
from estimators._resnet_ensemble import fit_linear_member
from estimators.nn import ResNet1d


def _windows(n=120, T=10, F=3, n_classes=2, seed=0):
    rng = np.random.RandomState(seed)
    y = rng.permutation(np.arange(n) % n_classes)
    X = rng.normal(size=(n, T, F)) + 0.5 * y[:, None, None] * rng.normal(size=F)
    return X.astype(np.float32), y


def _member_proba(module, X, head=0):
    with torch.no_grad():
        return torch.softmax(module.linear[head](module.pooled_stats(torch.from_numpy(X))),
                             dim=1).numpy()


def _sklearn_proba(module, X, y, **kwargs):
    with torch.no_grad():
        stats = module.pooled_stats(torch.from_numpy(X)).double().numpy()
    lr = make_pipeline(StandardScaler(), LogisticRegression(max_iter=1000, **kwargs))
    return lr.fit(stats, y).predict_proba(stats)


@pytest.mark.parametrize("n_classes", [2, 4])
@pytest.mark.parametrize("class_weight", [None, "balanced"])
def test_linear_member_is_the_logistic_regression_and_stays_frozen(n_classes, class_weight):
    X, y = _windows(n_classes=n_classes)
    if class_weight:
        X, y = X[y != 0][20:].copy(), y[y != 0][20:].copy()  # unbalanced classes
        X, y = np.concatenate([X, _windows(seed=1)[0][:10]]), np.r_[y, np.zeros(10, int)]
    clf = GaitClassifier(max_epochs=3, width=4, lr=1e-2, class_weight=class_weight,
                         random_state=0).fit(X, y)
    module = clf.net_.module_
    assert not any(p.requires_grad for p in module.linear.parameters())
    expected = _sklearn_proba(module, X, np.searchsorted(clf.classes_, y),
                              class_weight=class_weight)
    np.testing.assert_allclose(_member_proba(module, X), expected, atol=1e-5)


def test_unknown_labels_are_left_out_per_task_and_a_zero_weight_task_is_not_fitted():
    X, y = _windows(n=160, n_classes=4)
    Y = np.stack([y % 2, y], axis=1)
    Y[:40, 0] = -1
    clf = AttentionOrientationClassifier(max_epochs=2, width=4, random_state=0)
    module = clf.fit(X, {"attention": Y[:, 0], "orientation": Y[:, 1]}).net_.module_
    known = Y[:, 0] >= 0
    np.testing.assert_allclose(_member_proba(module, X[known], 0),
                               _sklearn_proba(module, X[known], Y[known, 0]), atol=1e-5)
    np.testing.assert_allclose(_member_proba(module, X, 1),
                               _sklearn_proba(module, X, Y[:, 1]), atol=1e-5)
    zero = AttentionOrientationClassifier(max_epochs=1, width=4, task_weights=(1.0, 0.0),
                                          random_state=0).fit(X, Y)
    torch.manual_seed(0)
    fresh = ResNet1d(3, [2, 4], width=4, stats=True, members=3, linear_weight=0.5)
    layer = zero.net_.module_.linear[1]
    assert not layer.weight.requires_grad
    # Untrained: still at a Linear layer's initial scale, not the regression's.
    assert layer.weight.abs().max() <= 1 / np.sqrt(fresh.linear[1].in_features) + 1e-6


def test_a_class_missing_from_the_fitted_windows_is_an_error():
    X, y = _windows()
    module = ResNet1d(3, 2, width=4, stats=True, linear_weight=0.5)
    with pytest.raises(ValueError, match="at least 2 classes"):
        fit_linear_member(module, X, np.zeros((len(X), 1), dtype=int), [None])
