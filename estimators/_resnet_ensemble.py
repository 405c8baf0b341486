"""Training of the ResNet ensembles: the linear member is a logistic regression, fitted first."""

import numpy as np
import torch
from sklearn.linear_model import LogisticRegression
from sklearn.preprocessing import StandardScaler

#: Logit of a class the linear member never saw in training (probability ~1e-13).
_ABSENT_LOGIT = -30.0


def fit_linear_member(module, X, codes, class_weights, heads=None):
    """Set ``module.linear`` to logistic regressions on the standardised statistics; freeze it.

    Each head's layer becomes scikit-learn's ``LogisticRegression()`` (L2,
    ``C=1``) fitted on ``StandardScaler`` of ``module.pooled_stats(X)`` for the
    windows whose code is known, with the scaling folded into the weights:
    the baseline that the convolutional members lost to, fitted exactly
    rather than by a few hundred Adam steps.

    Parameters
    ----------
    module : estimators.nn.ResNet1d
        A module with a linear member (``linear_weight > 0``).
    X : ndarray of shape (n, T, F)
        Training windows.
    codes : ndarray of shape (n, n_heads)
        Class codes ``0..k-1`` per head, -1 unknown.
    class_weights : list of (Tensor or None)
        Per-head class weights (the loss's), as sample weights.
    heads : list of bool, default=None
        Which heads' layers to fit (all by default); the others keep their
        initial weights. Every layer is frozen.

    Examples
    --------
    >>> import numpy as np
    >>> from estimators.nn import ResNet1d
    >>> from estimators._resnet_ensemble import fit_linear_member
    >>> net = ResNet1d(2, 2, width=4, stats=True, linear_weight=0.5)
    >>> X = np.random.RandomState(0).normal(size=(20, 5, 2)).astype("float32")
    >>> fit_linear_member(net, X, (np.arange(20) % 2)[:, None], [None])
    >>> net.linear[0].weight.requires_grad
    False
    """
    with torch.no_grad():
        stats = module.pooled_stats(torch.from_numpy(np.ascontiguousarray(X))).double().numpy()
    heads = [True] * len(module.linear) if heads is None else heads
    for layer, y, weight, fit in zip(module.linear, codes.T, class_weights, heads, strict=True):
        layer.requires_grad_(False)
        if not fit:
            continue
        known = y >= 0
        present = np.unique(y[known])
        if len(present) < 2:
            raise ValueError(f"the linear member needs windows of at least 2 classes, got "
                             f"{len(present)} (codes {present.tolist()})")
        scaler = StandardScaler().fit(stats[known])
        sample_weight = None if weight is None else weight.numpy()[y[known]]
        lr = LogisticRegression(max_iter=1000).fit(scaler.transform(stats[known]), y[known],
                                                   sample_weight=sample_weight)
        coef = lr.coef_ / scaler.scale_
        bias = lr.intercept_ - coef @ scaler.mean_
        if len(present) == 2:  # one logit for the second class: the first's is 0
            coef, bias = np.vstack([np.zeros_like(coef), coef]), np.r_[0.0, bias]
        W = np.zeros((layer.out_features, stats.shape[1]))
        b = np.full(layer.out_features, _ABSENT_LOGIT)
        W[present], b[present] = coef, bias
        with torch.no_grad():
            layer.weight.copy_(torch.as_tensor(W))
            layer.bias.copy_(torch.as_tensor(b))


class LinearMemberMixin:
    """``_train_net`` of the ResNet classifiers: fit the linear member exactly, then the rest.

    The host provides ``_head_class_weights(y)``, the loss's class weights
    per head, and may override ``_trained_heads()`` (heads whose loss weight
    is 0 stay untrained). Without a linear member it trains as ``net_.fit``
    does.
    """

    def _trained_heads(self):
        return None

    def _train_net(self, X, y):
        self.net_.initialize()
        module = self.net_.module_
        if module.linear is not None:
            fit_linear_member(module, X, np.asarray(y).reshape(len(X), -1),
                              self._head_class_weights(y), self._trained_heads())
        self.net_.partial_fit(X, y)
