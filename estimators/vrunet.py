"""VRUNetEstimator: the paper's multi-task network (actions, crossing intent, trajectory)."""

import os
import warnings
from functools import lru_cache
from numbers import Integral, Real
from pathlib import Path

import numpy as np
import torch
from torch import nn
from skorch.callbacks import LRScheduler, ProgressBar
from sklearn.base import BaseEstimator
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted

from vrufeat._sklearn import Interval, StrOptions, _fit_context
from vrufeat.augment import FLIP_ORIENTATION
from vrufeat.boxes import box_centres
from vrufeat.metrics import task_average_precision
from vrufeat.scene import SceneMaskEncoder
from vrufeat.tasks import N_CLASSES, TASKS, check_labels
from vrufeat.windows import check_domain, record_domain

from ._base import BaseNetEstimator
from ._checkpoint import checkpoint_callbacks, fit_key, train_resuming
from ._ego import ego_speed
from ._onnx_graph import write_onnx
from ._validation import check_boxes, check_future, get_entry
from ._vrunet_data import (VRUNetDataset, _distinct_windows, box_features,
                           mirror_standardisation, pose_features, pose_standardisation,
                           standardise_pose)
from .trajectory import one_hot, poly3_smooth
from .nn.vrunet import MODALITIES, VRUNetLoss, VRUNetModule

#: Parameters that do not change what a fit learns (left out of the checkpoint key).
_NOT_IN_KEY = ("verbose", "checkpoint_dir", "device", "inference_dtype")


@lru_cache
def bfloat16_runs_on(device_type):
    """Whether an LSTM and a convolution run under a bfloat16 autocast on ``device_type``.

    Tried once per device type: torch reports no such capability itself
    (oneDNN on a CPU without AVX-512 BF16 or AMX fails only when the LSTM
    runs).

    Examples
    --------
    >>> from estimators.vrunet import bfloat16_runs_on
    >>> bfloat16_runs_on("cpu") in (True, False)
    True
    """
    lstm, conv = nn.LSTM(2, 2, batch_first=True), nn.Conv2d(1, 1, 1)
    try:
        with torch.no_grad(), torch.autocast(device_type, dtype=torch.bfloat16):
            lstm.to(device_type)(torch.zeros(1, 2, 2, device=device_type))
            conv.to(device_type)(torch.zeros(1, 1, 2, 2, device=device_type))
    except RuntimeError:
        return False
    return True


class VRUNetEstimator(BaseNetEstimator):
    """The VRUNet multi-task network as a scikit-learn estimator (skorch by composition).

    One network encodes the observed window of each pedestrian (pose, box,
    mean scene mask and, beyond the paper, the JAAD scene context and the
    vehicle's action), fuses the encodings channel-wise and predicts gait,
    attention, orientation, distraction, crossing intent at ``t + horizon``
    and the future boxes (or centres). It is trained on the paper's loss
    ``sum_i w_i CE_i + w_traj (MSE + lambda L2)`` (unknown labels are left out
    of their task's cross-entropy). See :class:`~estimators.nn.vrunet.VRUNetModule`
    for the layers.

    Input preparation: each frame's box becomes 12 features
    (``estimators._vrunet_data.box_features``: the box relative to the
    last observed one and its frame-to-frame difference, in units of the last
    box's height, and its place and size in the image), standardised with
    statistics of the training windows in a way that commutes with mirroring;
    keypoints are taken relative to the body
    (``estimators._vrunet_data.pose_features``: each frame's keypoints
    relative to their mean, in units of the window's body height) and
    standardised per keypoint in the same mirror-commuting way (missing ones,
    visibility 0, become zeros); scene masks ``(n, T, H, W)`` become their mean one-hot
    mask at ``scene_size`` with ``vrufeat.scene.SceneMaskEncoder``, computed
    once per distinct window (the pedestrians of one frame share it) and
    encoded once per distinct mask in every batch; every context column read
    (``context_columns``) is one-hot encoded with the known codes seen in
    ``fit`` (-1, unknown, and codes unseen in fit encode as zeros: absent,
    never a value): the information of ``vrufeat.scene.SceneContextEncoder``
    with the vehicle's action. A ``context_dropout`` fraction of the
    training windows have their whole context blanked, so that the network
    learns to predict without it (a video stream has none); a model that
    never saw a window without context refuses one at prediction.
    Box places and sizes are fractions of each window's image
    (``X["image_size"]``, else ``image_size``), so the boxes' pixels may
    come from any image size. Trajectory targets are the pixel offsets of the future boxes from
    the last observed box, divided by their root mean square in training; the
    network predicts them in units of the last box's height.

    Training mirrors a random half of every batch left-right (``flip``:
    boxes, keypoints, scene masks, orientation's left and right, the future
    boxes); with ``flip_average=True`` prediction averages each window's
    outputs with the mirrored-back outputs of its mirror (what
    :class:`~estimators.BoxTrajectoryRegressor` does by default), at twice the cost.

    Parameters
    ----------
    modalities : tuple of str, default=("pose", "box", "scene")
        Inputs, a non-empty subset of ``("pose", "box", "scene", "context")``
        taken from ``X``. The paper's model uses pose, box and scene; JAAD
        (no pose, no masks) runs on ``("box", "context")``.
    tasks : tuple of str, default=TASKS
        Classification tasks, a subset of ``vrufeat.metrics.TASKS``; ``()``
        trains the trajectory head only.
    traj_target : {"box", "centre"}, default="box"
        Predict the four box coordinates or the box centre (the paper).
    lr : float, default=1e-5
        Adam's initial learning rate (the paper's).
    batch_size : int, default=32
        Windows per batch (the paper's).
    max_epochs : int, default=500
        Epochs at most (the paper's).
    lr_schedule : {"plateau", "step", "cosine"} or None, default="plateau"
        The paper's "adaptive step change": multiply the learning rate by
        ``lr_gamma`` when the loss (validation loss with early stopping) has
        not improved for ``lr_step`` epochs (``"plateau"``), or every
        ``lr_step`` epochs (``"step"``); or anneal it to 0 over
        ``max_epochs`` on a cosine (``"cosine"``).
    lr_step : int, default=20
        Epochs of the schedule (patience or period).
    lr_gamma : float, default=0.5
        Factor of each learning-rate step.
    task_weights : dict of str to float, default=None
        ``w_i`` per task (missing tasks: 1.0).
    class_weight : "balanced", dict or None, default=None
        Class weights of the cross-entropies: "balanced" for every task, or a
        dict from task to "balanced" or to a sequence of weights per class.
    traj_weight : float, default=1.0
        ``w_traj``; 0 trains no trajectory.
    traj_l2 : float, default=3e-4
        ``lambda``, the paper's L2 penalty on the trajectory head's weights
        (applied as the optimiser's weight decay ``2 w_traj lambda``).
    filters : int, default=256
        Filters of the pose and box embeddings (the paper's 256).
    stride : int, default=2
        Stride of those embeddings.
    hidden : int, default=256
        Stacked-LSTM units and FC widths of the pose, box and trajectory
        branches (the paper's 256).
    lstm_layers : int, default=2
        Layers of each stacked LSTM.
    scene_size : tuple of int, default=(90, 160)
        Height and width of the mean scene mask. The paper uses (360, 640);
        (90, 160) keeps predicting real time on a 2-core CPU.
    scene_filters : tuple of 4 int, default=(256, 256, 512, 512)
        Filters of the scene convolutions (the paper's).
    scene_fc : tuple of int, default=(1024, 1024, 256, 256)
        FC widths of the scene branch (the paper's).
    scene_label_map : str or dict, default="cityscapes"
        Class ids of the masks, passed to ``SceneMaskEncoder``.
    context_columns : sequence of int or None, default=None
        Columns of ``X["context"]`` the context branch reads (None: every
        one). JAAD's scene columns are nearly constant within a video, and on
        its trajectory benchmark the vehicle's action alone (``(4,)``)
        predicts better than every column (val MSE_1.5 750 against 809).
    context_hidden : int, default=64
        Units of the context LSTM.
    ego_speed : bool, default=False
        Also feed the ego-vehicle's speed per frame (``X["ego"]``, PIE's OBD
        speed, standardised on the training windows) to the context branch;
        needs "context" in ``modalities``.
    head_hidden : int, default=128
        Hidden width of each task head.
    traj_decoder : {"lstm", "mlp"}, default="lstm"
        The paper's LSTM trajectory decoder (one displacement per step), or
        two fully connected layers over the fused encoding, the window's box
        motion and context features and the last box's place in the image
        that predict every future offset at once (as
        :class:`~estimators.BoxTrajectoryRegressor` does; several times
        faster to train on a CPU).
    traj_hidden : int, default=256
        Width of the ``"mlp"`` decoder's layers.
    box_place : {"every", "last"}, default="every"
        Frames whose place in the image (the box's centre and size) the box
        encoder reads: every frame, as in the paper, or the last only (its
        motion features at every frame either way). Every frame's places
        generalised worse to unseen videos on JAAD's trajectory protocol
        (``"mlp"`` decoder, box + ego action): grouped 5-fold CV over the
        train videos gave an MSE_1.5 of 842 with the last frame's place and
        881 with every frame's (``benchmarks/jaad_trajectory_cv.py``, seed 0;
        seed 1: 845 and 856).
    box_stats : bool, default=False
        Also feed the task heads and the trajectory decoder the batch-normalised
        mean, standard deviation, minimum, maximum and mean first difference
        over the window of every standardised box feature, beside the box
        encoder's output (as :class:`~estimators.GaitClassifier`'s
        ``input_stats``). On the JAAD sample's boxes the spread over time of
        the frame differences (the box edges' jitter of a walking person)
        tells walking and crossing pedestrians apart, and a small network
        trained on a few videos learns it more reliably from these statistics
        than through its LSTM (the demo's settings,
        ``benchmarks/demo_vrunet_cv.py``).
    box_shape : bool, default=False
        Add two features per frame to the box input: the box's aspect ratio
        (width over height, which a walker's stride makes oscillate) and the
        change of its log height per frame.
    dropout : float, default=0.0
        Dropout in the fully connected layers.
    image_size : tuple of int, default=(1920, 1080)
        Width and height of the frames, to normalise the boxes' place and
        size, for windows without ``X["image_size"]``.
    context_dropout : float in [0, 1), default=0.1
        Fraction of the training windows (drawn once per fit from
        ``random_state``) whose context is read as absent, so that windows
        without context (all -1, e.g. from ``vrufeat.stream.StreamPredictor``
        without ``context``) get predictions learned for unknown context.
        0: every training window keeps its context, and windows without any
        raise a ``ValueError`` at prediction.
    flip : bool, default=True
        Horizontal-flip augmentation of the training batches.
    flip_average : bool, default=False
        Average predictions over each window and its mirror, so that a
        mirrored scene gets exactly the mirrored answer; without it, the
        mirrored answer is learned from ``flip`` and holds roughly (the
        sane-answer tests, ``tests/test_sanity.py``, hold it to a tenth of a
        box height and 0.1 in probability). Twice the forward work for about
        1% of trajectory error (``benchmarks/bench_vrunet.py``: one frame of
        10 pedestrians at the paper's widths took 1.9-2.0x the time, one
        torch thread; on JAAD's test windows MSE_1.5 922 against 931, the APs
        within 0.005). Read at prediction: ``set_params(flip_average=True)``
        on a fitted estimator needs no refit.
    early_stopping : bool, default=False
        Hold out ``validation_fraction`` of the windows; stop after
        ``patience`` epochs without a better validation loss and restore the
        best weights.
    validation_fraction : float, default=0.1
        Held-out fraction for early stopping.
    patience : int, default=10
        Epochs without improvement before stopping.
    checkpoint_dir : str or None, default=None
        Folder for checkpoints after every epoch (skorch's ``Checkpoint``;
        ``LoadInitState`` resumes from one). Each fit writes to its own
        sub-folder, named by a digest of the parameters and the training data
        (parallel grid-search fits never share one); a fit that finds a
        checkpoint of the same parameters and data (an earlier fit was
        interrupted) resumes from it. The sub-folder is removed when the fit
        completes. A resumed fit restarts early stopping's patience and the
        plateau schedule's counter.
    inference_dtype : {"float32", "bfloat16"}, default="float32"
        Precision of prediction: "bfloat16" runs the forward pass under
        ``torch.autocast`` in bfloat16 (about twice as fast on CPUs with AMX
        or AVX-512 BF16; trajectories differ by about a pixel). Where the
        device cannot run the network in bfloat16 (oneDNN has no bfloat16
        LSTM on CPUs without those instructions), prediction warns and runs in
        float32. Training is always float32.
    device : str, default="cpu"
        Torch device ("cpu", "cuda").
    random_state : int, RandomState instance or None, default=None
        Seeds the weights, the shuffling and the validation split.
    verbose : int, default=0
        0 silent; 1 the per-epoch table; 2 also a progress bar over batches.

    Attributes
    ----------
    tasks_ : tuple of str
        Tasks in the order of the columns of ``predict`` and of the list
        ``predict_proba`` returns.
    classes_ : list of ndarray
        Classes of each task (``0 .. k-1``).
    horizon_ : int
        Predicted frames (0 when ``y`` had no ``"trajectory"``).
    obs_len_ : int
        Observed frames per window.
    input_shapes_ : dict of str to tuple
        Per-window shape of each input used, checked at predict.
    box_mean_, box_std_ : ndarray of shape (12,)
        Standardisation of the box features.
    pose_mean_, pose_std_ : ndarray of shape (17, 2)
        Standardisation of the body-relative keypoints (with pose).
    speed_mean_, speed_std_ : float
        Standardisation of the ego speed (with ``ego_speed``).
    context_categories_ : list of ndarray
        Known codes (>= 0) of each context column read (with context).
    fps_ : float or None
        Frame rate of the training windows (``X["fps"]``; None: unknown).
    image_size_ : tuple of int or None
        Width and height of their images (``X["image_size"]``, else
        ``image_size``; None when the windows mix image sizes).
    net_ : skorch.NeuralNet
        The trained net; ``net_.history`` holds the losses.
    n_iter_ : int
        Epochs run.
    checkpoint_path_ : pathlib.Path or None
        This fit's checkpoint folder (removed after a completed fit).

    See Also
    --------
    estimators.ConstantVelocity : the constant-velocity trajectory baseline.
    vrufeat.metrics.make_task_scorer : scorers per task for ``GridSearchCV``.

    Notes
    -----
    The paper's settings (the defaults: lr 1e-5, 500 epochs, widths 256 and
    512) take hours on a CPU. For CPU runs use, e.g., ``lr=1e-3,
    max_epochs=30, early_stopping=True, filters=64, hidden=64,
    scene_filters=(32, 32, 64, 64), scene_fc=(256, 128)``.

    Examples
    --------
    >>> from vrufeat.datasets import make_pedestrians
    >>> from vrufeat.windows import SlidingWindow
    >>> from estimators import VRUNetEstimator
    >>> ws = SlidingWindow(15, 10, stride=10).transform(make_pedestrians(4, random_state=0))
    >>> net = VRUNetEstimator(modalities=("pose", "box"), filters=8, hidden=8, head_hidden=8,
    ...                       lr=1e-3, max_epochs=2, random_state=0).fit(ws.X, ws.y)
    >>> net.predict(ws.X[:3]).shape, net.predict_trajectory(ws.X[:3]).shape
    ((3, 5), (3, 10, 4))
    """

    _parameter_constraints = {
        **BaseNetEstimator._parameter_constraints,
        "modalities": [tuple, list],
        "tasks": [tuple, list],
        "traj_target": [StrOptions({"box", "centre"})],
        "lr_schedule": [StrOptions({"plateau", "step", "cosine"}), None],
        "lr_step": [Interval(Integral, 1, None, closed="left")],
        "lr_gamma": [Interval(Real, 0, 1, closed="right")],
        "task_weights": [dict, None],
        "class_weight": [dict, StrOptions({"balanced"}), None],
        "traj_weight": [Interval(Real, 0, None, closed="left")],
        "traj_l2": [Interval(Real, 0, None, closed="left")],
        "filters": [Interval(Integral, 1, None, closed="left")],
        "stride": [Interval(Integral, 1, None, closed="left")],
        "hidden": [Interval(Integral, 1, None, closed="left")],
        "lstm_layers": [Interval(Integral, 1, None, closed="left")],
        "scene_size": [tuple, list],
        "scene_filters": [tuple, list],
        "scene_fc": [tuple, list],
        "scene_label_map": [str, dict],
        "context_columns": ["array-like", None],
        "context_hidden": [Interval(Integral, 1, None, closed="left")],
        "ego_speed": ["boolean"],
        "head_hidden": [Interval(Integral, 1, None, closed="left")],
        "traj_decoder": [StrOptions({"lstm", "mlp"})],
        "traj_hidden": [Interval(Integral, 1, None, closed="left")],
        "box_place": [StrOptions({"every", "last"})],
        "box_stats": ["boolean"],
        "box_shape": ["boolean"],
        "dropout": [Interval(Real, 0, 1, closed="left")],
        "image_size": [tuple, list],
        "context_dropout": [Interval(Real, 0, 1, closed="left")],
        "flip": ["boolean"],
        "flip_average": ["boolean"],
        "checkpoint_dir": [str, os.PathLike, None],
        "inference_dtype": [StrOptions({"float32", "bfloat16"})],
    }
    _stratify = False

    def __init__(self, modalities=("pose", "box", "scene"), tasks=TASKS, traj_target="box",
                 lr=1e-5, batch_size=32, max_epochs=500, lr_schedule="plateau", lr_step=20,
                 lr_gamma=0.5, task_weights=None, class_weight=None, traj_weight=1.0,
                 traj_l2=3e-4, filters=256, stride=2, hidden=256, lstm_layers=2,
                 scene_size=(90, 160), scene_filters=(256, 256, 512, 512),
                 scene_fc=(1024, 1024, 256, 256), scene_label_map="cityscapes",
                 context_columns=None, context_hidden=64, ego_speed=False, head_hidden=128,
                 traj_decoder="lstm", traj_hidden=256, box_place="every", box_stats=False,
                 box_shape=False, dropout=0.0,
                 image_size=(1920, 1080), context_dropout=0.1, flip=True, flip_average=False,
                 early_stopping=False, validation_fraction=0.1, patience=10,
                 checkpoint_dir=None, inference_dtype="float32", device="cpu",
                 random_state=None, verbose=0):
        self.modalities = modalities
        self.tasks = tasks
        self.traj_target = traj_target
        self.lr = lr
        self.batch_size = batch_size
        self.max_epochs = max_epochs
        self.lr_schedule = lr_schedule
        self.lr_step = lr_step
        self.lr_gamma = lr_gamma
        self.task_weights = task_weights
        self.class_weight = class_weight
        self.traj_weight = traj_weight
        self.traj_l2 = traj_l2
        self.filters = filters
        self.stride = stride
        self.hidden = hidden
        self.lstm_layers = lstm_layers
        self.scene_size = scene_size
        self.scene_filters = scene_filters
        self.scene_fc = scene_fc
        self.scene_label_map = scene_label_map
        self.context_columns = context_columns
        self.context_hidden = context_hidden
        self.ego_speed = ego_speed
        self.head_hidden = head_hidden
        self.traj_decoder = traj_decoder
        self.traj_hidden = traj_hidden
        self.box_place = box_place
        self.box_stats = box_stats
        self.box_shape = box_shape
        self.dropout = dropout
        self.image_size = image_size
        self.context_dropout = context_dropout
        self.flip = flip
        self.flip_average = flip_average
        self.early_stopping = early_stopping
        self.validation_fraction = validation_fraction
        self.patience = patience
        self.checkpoint_dir = checkpoint_dir
        self.inference_dtype = inference_dtype
        self.device = device
        self.random_state = random_state
        self.verbose = verbose

    # -- validation and input preparation ---------------------------------
    def _check_settings(self):
        mods = tuple(self.modalities)
        if not mods or not set(mods) <= set(MODALITIES) or len(set(mods)) != len(mods):
            raise ValueError(f"modalities must be a non-empty subset of {MODALITIES}, "
                             f"got {self.modalities!r}")
        tasks = tuple(self.tasks)
        if not set(tasks) <= set(TASKS) or len(set(tasks)) != len(tasks):
            raise ValueError(f"tasks must be a subset of {TASKS}, got {self.tasks!r}")
        unknown = set(self.task_weights or {}) - set(tasks)
        if unknown:
            raise ValueError(f"task_weights names tasks {sorted(unknown)} that are not in "
                             f"tasks={tasks}")
        if isinstance(self.class_weight, dict) and set(self.class_weight) - set(tasks):
            raise ValueError(f"class_weight names tasks "
                             f"{sorted(set(self.class_weight) - set(tasks))} that are not "
                             f"in tasks={tasks}")
        for name, length in (("image_size", 2), ("scene_size", 2), ("scene_filters", 4)):
            value = getattr(self, name)
            if len(value) != length or any(not isinstance(v, Integral) or v < 1
                                           for v in value):
                raise ValueError(f"{name} must hold {length} positive ints, got {value!r}")
        if self.ego_speed and "context" not in mods:
            raise ValueError("ego_speed=True feeds the context branch: add 'context' to "
                             f"modalities={self.modalities!r}")
        if not self.scene_fc or any(not isinstance(v, Integral) or v < 1
                                    for v in self.scene_fc):
            raise ValueError(f"scene_fc must hold positive ints, got {self.scene_fc!r}")
        return tuple(m for m in MODALITIES if m in mods), tasks

    def _entry(self, X, key, reset, ndim):
        value = np.asarray(get_entry(X, key, self))
        if value.ndim != ndim or len(value) == 0:
            raise ValueError(f"X[{key!r}] must have {ndim} axes (n, T, ...) with n >= 1, "
                             f"got shape {value.shape}")
        if not (np.issubdtype(value.dtype, np.number) or value.dtype == bool):
            raise ValueError(f"X[{key!r}] must be numeric, got dtype {value.dtype}")
        if reset:
            self.input_shapes_[key] = value.shape[1:]
        elif value.shape[1:] != self.input_shapes_[key]:
            raise ValueError(f"X[{key!r}] has windows of shape {value.shape[1:]}, but "
                             f"{type(self).__name__} was fitted on "
                             f"{self.input_shapes_[key]}")
        return value

    def _prepare(self, X, reset, need_box):
        """Module inputs (a dict of arrays) and the last observed boxes in pixels."""
        if not isinstance(X, dict):
            raise TypeError(f"{type(self).__name__} takes X as a SliceDict (WindowSet.X) "
                            f"with the entries {self.modalities_}, got {type(X).__name__}")
        keys = list(self.modalities_) + (["box"] if need_box else [])
        for key in keys:
            get_entry(X, key, self)
        if reset:
            self.input_shapes_ = {}
        inputs, last_box = {}, None
        n_frames = set()
        if need_box:
            box = check_boxes(X, self)
            self._entry(X, "box", reset, 3)
            last_box = box[:, -1]
            # After fit, the fitted statistics say which features the network reads.
            shape = self.box_shape if reset else len(self.box_mean_) > 12
            feats = box_features(box, self._window_sizes(X, len(box)), shape)
            if reset:
                self.box_mean_, self.box_std_ = mirror_standardisation(feats)
            inputs["box"] = ((feats - self.box_mean_) / self.box_std_).astype(np.float32)
            n_frames.add(box.shape[1])
        if "pose" in self.modalities_:
            pose = self._entry(X, "pose", reset, 4).astype(np.float32)
            if pose.shape[2:] != (17, 3):
                raise ValueError(f"X['pose'] must have shape (n, T, 17, 3), got {pose.shape}")
            if not np.isfinite(pose).all():
                raise ValueError("X['pose'] contains NaN or inf; mark missing keypoints "
                                 "with visibility 0 instead")
            feats = pose_features(pose)
            if reset:
                self.pose_mean_, self.pose_std_ = pose_standardisation(feats)
            inputs["pose"] = standardise_pose(feats, self.pose_mean_,
                                              self.pose_std_).astype(np.float32)
            n_frames.add(pose.shape[1])
        if "scene" in self.modalities_:
            masks = self._entry(X, "scene", reset, 4)
            first, inverse = _distinct_windows(masks)
            # A list of views: the distinct windows are not copied.
            inputs["scene_table"] = self._scene_encoder().fit_transform(
                [masks[i] for i in first])
            inputs["scene_id"] = inverse
            n_frames.add(masks.shape[1])
        if "context" in self.modalities_:
            context = self._context_columns(self._entry(X, "context", reset, 3))
            if reset:
                self.context_categories_ = [np.unique(c[c >= 0]) for c in
                                            np.moveaxis(context, 2, 0)]
                unknown = [j for j, c in enumerate(self.context_categories_) if not len(c)]
                if unknown:
                    raise ValueError(f"the context columns {unknown} (of those read) are "
                                     "unknown (-1) in every training window: choose "
                                     "context_columns or leave 'context' out of modalities")
                context = self._drop_context(context)
            else:
                self._check_absent_context(context)
            parts = [one_hot(context[..., j], cats)
                     for j, cats in enumerate(self.context_categories_)]
            if self.ego_speed:
                parts.append(ego_speed(self, X, context.shape[:2], reset))
            inputs["context"] = np.concatenate(parts, axis=2)
            n_frames.add(context.shape[1])
        lengths = {len(v) for k, v in inputs.items() if k != "scene_table"}
        if len(lengths) > 1 or len(n_frames) > 1:
            raise ValueError("the entries of X disagree on the number of windows or frames")
        if reset:
            self.obs_len_ = n_frames.pop()
        else:  # fit adds it once the targets have set the scale
            self._add_traj_scale(inputs, last_box)
        return inputs, last_box

    def _window_sizes(self, X, n):
        """Width and height of every window's image ``(n, 2)``: ``X["image_size"]`` or the param."""
        if "image_size" not in X:
            return np.tile(np.asarray(self.image_size, dtype=np.float64), (n, 1))
        sizes = np.asarray(X["image_size"], dtype=np.float64)
        if sizes.shape != (n, 2) or not np.all(sizes > 0):
            raise ValueError(f"X['image_size'] must hold a positive width and height per "
                             f"window, shape ({n}, 2), got {sizes.shape}")
        return sizes

    def _drop_context(self, context):
        """Training context with ``context_dropout`` of the windows blanked (-1, absent)."""
        rng = np.random.default_rng(check_random_state(self.random_state).randint(2**31))
        blank = rng.random(len(context)) < self.context_dropout
        self.context_absent_seen_ = bool(blank.any() or np.all(context < 0, axis=(1, 2)).any())
        if not blank.any():
            return context
        context = context.copy()
        context[blank] = -1
        return context

    def _check_absent_context(self, context):
        absent = np.all(context < 0, axis=(1, 2))
        # Models pickled before this check (and ONNX files, which do not store it) skip it.
        if absent.any() and not getattr(self, "context_absent_seen_", True):
            raise ValueError(
                f"{int(absent.sum())} window(s) have no context (every value -1, unknown), "
                "but this model was trained with context in every window and cannot read "
                "it as absent: give the context, or refit with context_dropout > 0")

    def _context_columns(self, context):
        """The columns ``context_columns`` of ``X["context"]`` (all with None)."""
        if self.context_columns is None:
            return context
        cols = np.asarray(self.context_columns)
        k = context.shape[2]
        if cols.ndim != 1 or len(cols) == 0 or not np.issubdtype(cols.dtype, np.integer) \
                or len(set(cols.tolist())) != len(cols) or cols.min() < 0 or cols.max() >= k:
            raise ValueError(f"context_columns must be distinct column indices of "
                             f"X['context'] (0 to {k - 1}), got {self.context_columns!r}")
        return context[..., cols]

    def _scene_encoder(self):
        return SceneMaskEncoder(label_map=self.scene_label_map, size=tuple(self.scene_size))

    def _targets(self, y, n, last_box, reset=True):
        """Encoded labels and scaled trajectory offsets; ``reset`` records the horizon."""
        if not isinstance(y, dict):
            raise TypeError(f"{type(self).__name__} takes y as a SliceDict (WindowSet.y) "
                            f"with the labels {self.tasks_} and 'trajectory', got "
                            f"{type(y).__name__}")
        labels = []
        for task in self.tasks_:
            codes, known = check_labels(task, np.asarray(get_entry(y, task, self)))
            if len(codes) != n:
                raise ValueError(f"y[{task!r}] has {len(codes)} labels for {n} windows")
            if not known.any():
                raise ValueError(f"y[{task!r}] has no known label (all -1); leave the task "
                                 f"out with tasks=")
            labels.append(codes)
        targets = {"labels": np.stack(labels, axis=1).astype(np.int64) if labels
                   else np.zeros((n, 0), dtype=np.int64)}
        if reset:
            self.horizon_ = 0
        if self.traj_weight > 0 and ("trajectory" in y if reset else self.horizon_):
            future = check_future(y, self, n)
            offsets = self._offsets(future, last_box)
            if reset:
                self.horizon_ = future.shape[1]
                self.traj_scale_ = float(np.sqrt(np.mean(offsets ** 2))) or 1.0
            elif future.shape[1] != self.horizon_:
                raise ValueError(f"y_val['trajectory'] has {future.shape[1]} future frames, "
                                 f"y['trajectory'] has {self.horizon_}")
            targets["trajectory"] = (offsets / self.traj_scale_).astype(np.float32)
        return targets

    def _add_traj_scale(self, inputs, last_box):
        """Add the last box heights in units of the trajectory targets (trajectory head only)."""
        if self.horizon_:
            height = np.maximum(last_box[:, 3] - last_box[:, 1], 1.0)
            inputs["traj_scale"] = (height / self.traj_scale_).astype(np.float32)

    def _offsets(self, future, last_box):
        if self.traj_target == "centre":
            return box_centres(future) - box_centres(last_box)[:, None]
        return future - last_box[:, None]

    # -- fit ----------------------------------------------------------------
    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y, groups=None, X_val=None, y_val=None):
        """Train on windows ``X`` and their labels and future boxes ``y``.

        Parameters
        ----------
        X : SliceDict
            ``WindowSet.X``: ``box (n, T, 4)`` pixels, ``pose (n, T, 17, 3)``,
            ``scene (n, T, H, W)`` class masks, ``context (n, T, k)`` int; the
            entries named by ``modalities`` (and ``box`` for the trajectory).
        y : SliceDict
            ``WindowSet.y``: one int array per task of ``tasks`` (-1 unknown)
            and, to train the trajectory head, ``trajectory (n, horizon, 4)``.
        groups : array-like of shape (n,), default=None
            Group of each window (``WindowSet.groups``): with early stopping
            the validation windows are held out by whole groups. Routed by
            ``GridSearchCV`` after ``set_fit_request(groups=True)``.
        X_val, y_val : SliceDict, default=None
            Validation windows for early stopping (e.g. the JAAD val split),
            as ``X`` and ``y``; nothing is then held out of ``X``.

        Returns
        -------
        self
        """
        if (X_val is None) != (y_val is None):
            raise ValueError("give both X_val and y_val, or neither")
        self.modalities_, self.tasks_ = self._check_settings()
        record_domain(self, X)
        if self.image_size_ is None and "image_size" not in X:
            self.image_size_ = tuple(self.image_size)
        wants_traj = isinstance(y, dict) and "trajectory" in y and self.traj_weight > 0
        inputs, last_box = self._prepare(X, reset=True,
                                         need_box="box" in self.modalities_ or wants_traj)
        n = len(inputs["scene_id" if "scene_id" in inputs else next(iter(inputs))])
        targets = self._targets(y, n, last_box)
        self._add_traj_scale(inputs, last_box)
        if not self.tasks_ and not self.horizon_:
            raise ValueError("nothing to learn: tasks=() and no y['trajectory'] "
                             "(or traj_weight=0)")
        self.classes_ = [np.arange(N_CLASSES[t]) for t in self.tasks_]
        valid = None
        if X_val is not None:
            inputs_val, last_val = self._prepare(X_val, reset=False, need_box="box" in inputs)
            n_val = len(inputs_val["scene_id" if "scene_id" in inputs_val
                                   else next(iter(inputs_val))])
            valid = (inputs_val, self._targets(y_val, n_val, last_val, reset=False))
        return self._fit_net(inputs, targets, groups, valid)

    def _subset(self, X, idx):
        """Windows ``idx`` of a module input; the scene table is shared, not per window."""
        if isinstance(X, dict) and "scene_table" in X:
            return {k: v if k == "scene_table" else v[idx] for k, v in X.items()}
        return super()._subset(X, idx)

    def _module_params(self, X, y):
        return VRUNetModule, dict(
            modalities=self.modalities_, box_features=X["box"].shape[2] if "box" in X else 12,
            context_features=X["context"].shape[2] if "context" in X else 0,
            n_classes=tuple(N_CLASSES[t] for t in self.tasks_), horizon=self.horizon_,
            traj_dim=2 if self.traj_target == "centre" else 4, filters=self.filters,
            stride=self.stride, hidden=self.hidden, lstm_layers=self.lstm_layers,
            scene_size=tuple(self.scene_size), scene_filters=tuple(self.scene_filters),
            scene_fc=tuple(self.scene_fc), context_hidden=self.context_hidden,
            head_hidden=self.head_hidden, traj_decoder=self.traj_decoder,
            traj_hidden=self.traj_hidden, obs_len=self.obs_len_, dropout=self.dropout,
            flip=self.flip, flip_average=self.flip_average, box_place=self.box_place,
            box_stats=self.box_stats,
            mirror_classes=tuple(tuple(FLIP_ORIENTATION.tolist()) if t == "orientation"
                                 else None for t in self.tasks_))

    def _criterion_params(self, y):
        weights = [float((self.task_weights or {}).get(t, 1.0)) for t in self.tasks_]
        return VRUNetLoss, {"task_weights": weights,
                            "class_weights": [self._class_weights(t, y["labels"][:, i])
                                              for i, t in enumerate(self.tasks_)],
                            "traj_weight": self.traj_weight}

    def _class_weights(self, task, codes):
        spec = (self.class_weight.get(task) if isinstance(self.class_weight, dict)
                else self.class_weight)
        k = N_CLASSES[task]
        if spec is None:
            return None
        if isinstance(spec, str):
            if spec != "balanced":
                raise ValueError(f"class_weight[{task!r}] must be 'balanced' or a sequence, "
                                 f"got {spec!r}")
            counts = np.bincount(codes[codes >= 0], minlength=k).astype(np.float64)
            weights = np.where(counts > 0, counts.sum() / (k * np.maximum(counts, 1)), 0.0)
        else:
            weights = np.asarray(spec, dtype=np.float64)
            if weights.shape != (k,) or np.any(weights < 0):
                raise ValueError(f"class_weight[{task!r}] must hold {k} non-negative "
                                 f"weights, got {spec!r}")
        return torch.as_tensor(weights, dtype=torch.float32)

    def _configure_net(self, X, y):
        callbacks = list(self.net_.callbacks)
        monitor = "valid_loss" if self.early_stopping else "train_loss"
        if self.lr_schedule == "plateau":
            callbacks.append(("lr_scheduler", LRScheduler(
                "ReduceLROnPlateau", monitor=monitor, factor=self.lr_gamma,
                patience=self.lr_step)))
        elif self.lr_schedule == "step":
            callbacks.append(("lr_scheduler", LRScheduler(
                "StepLR", step_size=self.lr_step, gamma=self.lr_gamma)))
        elif self.lr_schedule == "cosine":
            callbacks.append(("lr_scheduler", LRScheduler(
                "CosineAnnealingLR", T_max=self.max_epochs)))
        if self.verbose >= 2:
            callbacks.append(("progress", ProgressBar()))
        self.checkpoint_path_ = None
        if self.checkpoint_dir is not None:
            params = {k: v for k, v in self.get_params(deep=False).items()
                      if k not in _NOT_IN_KEY}
            self.checkpoint_path_ = Path(self.checkpoint_dir) / f"vrunet-{fit_key(params, X, y)}"
            callbacks += checkpoint_callbacks(self.checkpoint_path_)
        decay = 2 * self.traj_weight * self.traj_l2
        self.net_.set_params(
            dataset=VRUNetDataset, callbacks=callbacks,
            optimizer__param_groups=[("traj_*", {"weight_decay": decay})])

    def _train_net(self, X, y):
        train_resuming(self.net_, self.checkpoint_path_, self.max_epochs, X, y)

    # -- prediction -----------------------------------------------------------
    def _forward(self, inputs):
        """The module's outputs on prepared ``inputs``, as numpy arrays, batch by batch.

        The module is called under :func:`torch.inference_mode` here rather than
        through skorch's ``forward``, whose Dataset, DataLoader and switch of
        every submodule to evaluation mode on each call cost about a tenth of a
        frame's 33 ms for 10 pedestrians. ``flip_average`` is read here, at
        prediction time.
        """
        module = getattr(self.net_, "module_", None)
        if module is None:  # a stand-in for the skorch net (estimators.onnx): its forward
            return super()._forward(inputs)
        if module.training:
            module.eval()
        # The net's device, not self.device: unpickled without a GPU it is the CPU.
        device = torch.device(self.net_.device)
        inputs = dict(inputs)
        table = inputs.pop("scene_table", None)
        n = len(next(iter(inputs.values())))
        parts = []
        with torch.inference_mode():
            if table is not None:
                table = torch.as_tensor(table, device=device)
            for start in range(0, n, self.batch_size):
                batch = {k: torch.as_tensor(v[start:start + self.batch_size], device=device)
                         for k, v in inputs.items()}
                if table is not None:
                    batch["scene"] = table[batch["scene_id"]]
                parts.append(module(**batch, flip_average=self.flip_average))
        return [torch.cat(out).cpu().numpy() for out in zip(*parts)]

    def predict_all(self, X, smooth=None):
        """Every output of one forward pass.

        Parameters
        ----------
        X : SliceDict
            Windows as in ``fit``.
        smooth : {None, "poly3"}, default=None
            Smooth the trajectory with a third-order polynomial fit over time.

        Returns
        -------
        dict
            ``"labels"`` ``(n, len(tasks_))`` predicted classes,
            ``"proba"`` a list of ``(n, k)`` probabilities per task and
            ``"trajectory"`` ``(n, horizon_, 4 or 2)`` pixels (None without a
            trajectory head).
        """
        check_is_fitted(self, "net_")
        if smooth not in (None, "poly3"):
            raise ValueError(f"smooth must be None or 'poly3', got {smooth!r}")
        check_domain(self, X)
        inputs, last_box = self._prepare(
            X, reset=False, need_box="box" in self.modalities_ or self.horizon_ > 0)
        # The net's device, not self.device: unpickled without a GPU it is the CPU.
        device = torch.device(self.net_.device).type
        bf16 = self.inference_dtype == "bfloat16"
        if bf16 and not bfloat16_runs_on(device):
            warnings.warn(f"inference_dtype='bfloat16': this {device} cannot run an LSTM "
                          f"in bfloat16; predicting in float32", UserWarning, stacklevel=2)
            bf16 = False
        with torch.autocast(device, dtype=torch.bfloat16, enabled=bf16):
            *logits, offsets = self._forward(inputs)
        proba = [torch.softmax(torch.from_numpy(z), dim=1).numpy() for z in logits]
        labels = (np.stack([p.argmax(axis=1) for p in proba], axis=1) if proba
                  else np.zeros((len(offsets), 0), dtype=np.int64))
        trajectory = None
        if self.horizon_:
            origin = box_centres(last_box) if self.traj_target == "centre" else last_box
            trajectory = origin[:, None] + offsets.astype(np.float64) * self.traj_scale_
            if smooth == "poly3":
                trajectory = poly3_smooth(trajectory)
        return {"labels": labels, "proba": proba, "trajectory": trajectory}

    def predict_stream(self, X):
        """``predict_proba`` and ``predict_trajectory`` (or None) from one forward pass.

        The protocol of ``vrufeat.stream.StreamPredictor`` for models that
        compute both at once.
        """
        outputs = self.predict_all(X)
        return {"proba": outputs["proba"], "trajectory": outputs["trajectory"]}

    def predict_proba(self, X):
        """Class probabilities: a list of ``(n, k)`` arrays in the order of ``tasks_``."""
        return self.predict_all(X)["proba"]

    def predict(self, X):
        """Predicted classes ``(n, len(tasks_))``, columns in the order of ``tasks_``."""
        return self.predict_all(X)["labels"]

    def predict_trajectory(self, X, smooth=None):
        """Future boxes ``(n, horizon_, 4)`` (or centres ``(n, horizon_, 2)``) in pixels.

        ``smooth="poly3"`` applies the paper's third-order polynomial fit.
        """
        check_is_fitted(self, "net_")
        if not self.horizon_:
            raise ValueError("this VRUNetEstimator has no trajectory head: fit it with "
                             "y['trajectory'] and traj_weight > 0")
        return self.predict_all(X, smooth=smooth)["trajectory"]

    def export_onnx(self, path, opset=17):
        """Write the fitted network to an ONNX file; see :func:`estimators.onnx.export_onnx`.

        ``estimators.onnx.OnnxVRUNet(path)`` predicts from that file with
        onnxruntime (the ``onnx`` extra).
        """
        return write_onnx(self, path, opset=opset)

    def score(self, X, y):
        """Mean average precision over ``tasks_`` (windows with label -1 left out).

        For one task or trajectory errors use ``vrufeat.metrics.make_task_scorer``.
        """
        proba = self.predict_proba(X)
        if not proba:
            raise ValueError("score needs classification tasks; for the trajectory use "
                             "vrufeat.metrics.make_task_scorer('trajectory', 'mse_1.5')")
        aps = [task_average_precision(t, get_entry(y, t, self), p)
               for t, p in zip(self.tasks_, proba)]
        return float(np.nanmean(aps))

    def __sklearn_tags__(self):
        tags = BaseEstimator.__sklearn_tags__(self)
        tags.input_tags.two_d_array = False
        tags.input_tags.dict = True
        tags.target_tags.multi_output = True
        tags.non_deterministic = self.device != "cpu"
        return tags
