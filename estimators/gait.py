"""The paper's gait model: a 1D ResNet-10 classifying walking vs standing."""

from numbers import Integral, Real

import numpy as np
from sklearn.base import ClassifierMixin
from sklearn.utils.validation import check_consistent_length, column_or_1d

from vrufeat._sklearn import Interval, StrOptions, _fit_context
from vrufeat.windows import record_domain

from ._base import BaseNetClassifier
from ._labels import known_task_labels
from ._resnet_ensemble import LinearMemberMixin
from .nn import MemberCrossEntropy, ResNet1d


class GaitClassifier(LinearMemberMixin, ClassifierMixin, BaseNetClassifier):
    """1D ResNet-10 over ``(n, T, F)`` sequences: walking vs standing (the paper's gait model).

    The paper feeds the leg geometry of ``vrufeat.pose.LegGeometry``
    (``F = 6``) over the last N frames; any per-frame features work (on
    JAAD, without pose, box-derived kinematics). A 2D ``X (n, F)`` is read as
    one frame per window; 4D input ``(n, T, a, b)`` is flattened to
    ``(n, T, a * b)``. Training minimises the cross-entropy with Adam.

    The defaults are not the paper's (width 64, lr 1e-4, 100 epochs): with
    1.75 M weights and a few thousand overlapping windows of a few hundred
    pedestrians with noisy labels, that network overfits (on synthetic pose
    the test AP falls after about 5 epochs), and logistic regression on the
    standardised temporal statistics of the same features
    (``TemporalPooling``) scored a higher test AP. The default network is
    narrower (width 16, 110 k weights; 15 epochs at lr 1e-3, about 3 times
    faster) and its head also sees those statistics (``input_stats``). One
    such network's test AP still varied by several points with its seed and
    lost to the linear model on most seeds, so the default model is an
    ensemble (``ResNet1d(members=3, linear_weight=0.5)``, one forward pass):
    three of these networks, each trained on its own, and that logistic
    regression itself (fitted exactly by scikit-learn before the networks
    train, then frozen); the probability is the mean of the networks' with
    weight 1/2 and the logistic regression's with weight 1/2. On synthetic
    pose (seeds 3-5) it beat the linear model in 8 of 9 task cells, where one
    network beat it in 2. ``n_members=1, linear_weight=0`` is one network
    (about half the training time). Tune ``width`` and ``max_epochs`` (or
    use ``early_stopping`` with ``groups``) on your data; on leg geometry,
    ``mirror=LegGeometry.LEG_SWAP`` also learns from the legs exchanged.

    Parameters
    ----------
    lr : float, default=1e-3
        Adam's learning rate (the paper's 1e-4 needs far more epochs).
    batch_size : int, default=32
        Windows per batch (the paper's).
    max_epochs : int, default=15
        Training epochs at most (the paper's 100 overfit).
    class_weight : dict, "balanced" or None, default=None
        Class weights of the loss.
    early_stopping : bool, default=False
        Stop after ``patience`` epochs without a better validation loss,
        keeping the best weights. The validation windows are ``X_val`` of
        ``fit``, else ``validation_fraction`` of the windows: whole groups
        with ``groups``, else stratified at random.
    validation_fraction : float, default=0.1
        Held-out fraction for early stopping.
    patience : int, default=10
        Epochs without improvement before stopping.
    width : int, default=16
        Channels of the first ResNet stage (then 2x, 4x, 8x; the paper's 64
        overfits).
    dropout : float, default=0.0
        Dropout before the head.
    input_stats : bool, default=True
        Feed the head the batch-normalised mean, standard deviation, minimum,
        maximum and mean first difference over time of every input feature
        beside the convolutions' features (``ResNet1d(stats=True)``).
    n_members : int, default=3
        Networks in the ensemble (grouped convolutions, trained side by side
        from different initial weights; their probabilities are averaged).
    linear_weight : float in [0, 1), default=0.5
        Weight of the ensemble's linear member, logistic regression (L2,
        ``C=1``) on the standardised statistics of ``input_stats``; 0 leaves
        it out. Needs ``input_stats``.
    mirror : sequence of int or None, default=None
        A permutation of the per-frame features that keeps every window's
        label, such as ``vrufeat.pose.LegGeometry.LEG_SWAP`` (the right and
        left leg exchanged). Training then also sees each window with its
        features so permuted (twice the windows per epoch, each copy in the
        same early-stopping group as its window); prediction is unchanged. On
        synthetic pose it changed the default ensemble's gait AP on
        independent videos by -.003 to +.007 at 35 to 267 training videos,
        about as much as two seeds differ (up to .011); with it the margin over the linear
        baseline was -.001 to +.023 (``benchmarks/gait_learning_curve.py``).
    device : str, default="cpu"
        Torch device.
    random_state : int, RandomState instance or None, default=None
        Seeds the weights, the shuffling and the validation split.
    verbose : int, default=0
        1 prints skorch's per-epoch table.

    Attributes
    ----------
    fps_ : float or None
        Frame rate of the training windows (``X["fps"]`` of ``WindowSet.X``);
        None when unknown (array input, or a mapping without that entry).
    image_size_ : tuple of int or None
        Width and height of their images, the pixels of the boxes and
        keypoints (``X["image_size"]``); None when unknown or mixed.
    classes_ : ndarray of shape (n_classes,)
        Class labels.
    n_features_in_ : int
        ``X.shape[1]`` at fit (frames for 3D input, features for 2D).
    input_shape_ : tuple of int
        Shape of one window at fit; checked at predict.
    net_ : skorch.NeuralNet
        The trained net (its ``history`` holds the losses per epoch).
    n_iter_ : int
        Epochs run.

    See Also
    --------
    AttentionOrientationClassifier : the same backbone with two heads.

    Examples
    --------
    >>> import numpy as np
    >>> from estimators import GaitClassifier
    >>> rng = np.random.RandomState(0)
    >>> y = np.arange(40) % 2
    >>> X = rng.normal(size=(40, 15, 6)).astype("float32") + y[:, None, None]
    >>> clf = GaitClassifier(max_epochs=5, width=8, lr=1e-2, random_state=0).fit(X, y)
    >>> clf.predict_proba(X[:2]).shape
    (2, 2)

    On the paper's leg geometry, also learn from the mirrored legs:

    >>> from sklearn.pipeline import make_pipeline
    >>> from vrufeat.datasets import make_pedestrians
    >>> from vrufeat.pose import LegGeometry
    >>> from vrufeat.temporal import TemporalImputer
    >>> from vrufeat.windows import SlidingWindow
    >>> ws = SlidingWindow(obs_len=15, horizon=0, stride=5).transform(
    ...     make_pedestrians(6, random_state=0))
    >>> model = make_pipeline(LegGeometry(), TemporalImputer(), GaitClassifier(
    ...     max_epochs=1, width=4, mirror=LegGeometry.LEG_SWAP, random_state=0))
    >>> model.fit(ws.X, ws.y["gait"]).predict(ws.X[:3]).shape
    (3,)
    """

    _parameter_constraints = {
        **BaseNetClassifier._parameter_constraints,
        "class_weight": [dict, StrOptions({"balanced"}), None],
        "width": [Interval(Integral, 1, None, closed="left")],
        "dropout": [Interval(Real, 0, 1, closed="left")],
        "input_stats": ["boolean"],
        "n_members": [Interval(Integral, 1, None, closed="left")],
        "linear_weight": [Interval(Real, 0, 1, closed="left")],
        "mirror": ["array-like", None],
    }

    def __init__(self, lr=1e-3, batch_size=32, max_epochs=15, class_weight=None,
                 early_stopping=False, validation_fraction=0.1, patience=10, width=16,
                 dropout=0.0, input_stats=True, n_members=3,
                 linear_weight=0.5, mirror=None, device="cpu", random_state=None, verbose=0):
        self.lr = lr
        self.batch_size = batch_size
        self.max_epochs = max_epochs
        self.class_weight = class_weight
        self.early_stopping = early_stopping
        self.validation_fraction = validation_fraction
        self.patience = patience
        self.width = width
        self.dropout = dropout
        self.input_stats = input_stats
        self.n_members = n_members
        self.linear_weight = linear_weight
        self.mirror = mirror
        self.device = device
        self.random_state = random_state
        self.verbose = verbose

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y, groups=None, X_val=None, y_val=None):
        """Train on windows ``X`` and labels ``y``.

        Parameters
        ----------
        X : array-like of shape (n, T, F), (n, F) or (n, T, a, b)
            Per-frame features, finite (impute missing frames first).
        y : array-like of shape (n,) or mapping with ``"gait"``
            Labels (any two or more classes), or a mapping (``WindowSet.y``)
            whose -1 (unknown) windows are left out.
        groups : array-like of shape (n,), default=None
            Group of each window (``WindowSet.groups``): the early-stopping
            windows are held out by whole groups. Routed by ``GridSearchCV``
            after ``set_fit_request(groups=True)`` (metadata routing).
        X_val, y_val : array-like, default=None
            Validation windows and labels for early stopping, as ``X`` and
            ``y`` (nothing is then held out of ``X``).

        Returns
        -------
        self
        """
        record_domain(self, X)
        X = self._validate_X(X, reset=True)
        y, keep = known_task_labels(y, "gait")
        y = column_or_1d(y, warn=True)
        if groups is not None:
            groups = np.asarray(groups)
            check_consistent_length(X, groups)
        if keep is not None:
            X = X[keep]
            groups = None if groups is None else groups[keep]
        check_consistent_length(X, y)
        classes, codes = self._encode_targets(y[:, None], allow_unknown=False)
        self.classes_ = classes[0]
        valid = self._validation_set(X_val, y_val)
        codes = codes[:, 0]
        if self.mirror is not None:
            order = self._check_mirror(X.shape[2])
            if groups is None:
                groups = np.arange(len(X))
            X = np.concatenate([X, X[..., order]])
            codes, groups = np.r_[codes, codes], np.r_[groups, groups]
        return self._fit_net(X, codes, groups, valid)

    def _check_mirror(self, n_features):
        """``mirror`` as an index array, checked to be a permutation of the features."""
        order = np.asarray(self.mirror)
        if (order.ndim != 1 or not np.issubdtype(order.dtype, np.integer)
                or not np.array_equal(np.sort(order), np.arange(n_features))):
            raise ValueError(f"mirror must be a permutation of the {n_features} per-frame "
                             f"feature indices 0..{n_features - 1}, got {self.mirror!r}")
        return order

    def _validation_set(self, X_val, y_val):
        """``(X_val, y_val)`` validated and encoded like the training windows, or None."""
        if (X_val is None) != (y_val is None):
            raise ValueError("give both X_val and y_val, or neither")
        if X_val is None:
            return None
        Xv = self._validate_X(X_val, reset=False)
        yv, keep = known_task_labels(y_val, "gait")
        yv = column_or_1d(yv, warn=True)
        Xv = Xv if keep is None else Xv[keep]
        check_consistent_length(Xv, yv)
        unseen = np.setdiff1d(yv, self.classes_)
        if len(unseen):
            raise ValueError(f"y_val holds classes {unseen.tolist()} not seen in y")
        return Xv, np.searchsorted(self.classes_, yv)

    def _module_params(self, X, y):
        return ResNet1d, {"n_features": X.shape[2], "n_outputs": len(self.classes_),
                          "width": self.width, "dropout": self.dropout,
                          "stats": self.input_stats,
                          "members": self.n_members, "linear_weight": self.linear_weight}

    def _head_class_weights(self, y):
        return [self._loss_weights(self.class_weight, self.classes_, y)]

    def _criterion_params(self, y):
        return MemberCrossEntropy, {"weight": self._head_class_weights(y)[0]}

    def predict_proba(self, X):
        """Class probabilities, shape ``(n, n_classes)`` in the order of ``classes_``."""
        return self._proba_per_head(self._validate_X(X, reset=False))[0]

    def predict(self, X):
        """Predicted class of each window."""
        proba = self.predict_proba(X)
        return self.classes_[np.argmax(proba, axis=1)]
