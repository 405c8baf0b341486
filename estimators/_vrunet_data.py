"""Input data of VRUNetEstimator: box and pose features, its batch dataset, the distinct scenes."""

import hashlib
import warnings

import numpy as np
import torch

from vrufeat.augment import FLIP_KEYPOINTS

from ._base import BatchDataset, _as_tensors


#: Box features whose sign flips in a mirrored window (x of boxes relative to the last box,
#: x of frame differences; and the centre x relative to the image centre, the fourth
#: feature from the end): never mean-centred.
_MIRROR_SIGNED = [0, 2, 4, 6]
#: Pairs that swap in a mirrored window: standardised with one shared scale.
_MIRROR_PAIRS = [(0, 2), (4, 6)]


def box_features(box, image_size, shape=False):
    """VRUNet's 12 (or 14) box features per frame of observed boxes ``(n, T, 4)`` in pixels.

    The boxes relative to the last observed box and their frame-to-frame
    differences, both divided by the last box's height (near and far
    pedestrians look alike); with ``shape``, the box's aspect ratio (width
    over height, which a walker's stride makes oscillate) and the change of
    its log height per frame; then the centre of each box relative to the
    image centre and its size, as fractions of the image. Mirroring a window
    left-right mirrors these features as
    :func:`estimators.nn.mirror.mirror_box_features` does.

    Parameters
    ----------
    box : ndarray of shape (n, T, 4)
        Boxes x1, y1, x2, y2 in pixels.
    image_size : tuple of int, or array-like of shape (n, 2)
        Width and height of the frames, or of each window's frames.
    shape : bool, default=False
        Whether to add the two shape features.

    Returns
    -------
    ndarray of shape (n, T, 12), or (n, T, 14) with ``shape``

    Examples
    --------
    >>> import numpy as np
    >>> from estimators._vrunet_data import box_features
    >>> box = np.array([[[900., 500., 960., 600.], [910., 500., 970., 600.]]])
    >>> box_features(box, (1920, 1080))[0, 0, :4].tolist()  # 0.1 heights left of the last
    [-0.1, 0.0, -0.1, 0.0]
    """
    size = np.broadcast_to(np.asarray(image_size, dtype=np.float64), (len(box), 2))
    width, height = size[:, 0, None], size[:, 1, None]
    last = box[:, -1:]
    h = np.maximum(last[..., 3:] - last[..., 1:2], 1.0)
    rel = (box - last) / h
    vel = np.diff(box, axis=1, prepend=box[:, :1]) / h
    pos = np.stack([(box[..., 0] + box[..., 2]) / (2 * width) - 0.5,
                    (box[..., 1] + box[..., 3]) / (2 * height) - 0.5,
                    (box[..., 2] - box[..., 0]) / width,
                    (box[..., 3] - box[..., 1]) / height], axis=-1)
    if not shape:
        return np.concatenate([rel, vel, pos], axis=2)
    box_w, box_h = box[..., 2] - box[..., 0], np.maximum(box[..., 3] - box[..., 1], 1.0)
    log_h = np.log(box_h)
    growth = np.diff(log_h, axis=1, prepend=log_h[:, :1])
    return np.concatenate([rel, vel, (box_w / box_h)[..., None], growth[..., None], pos], axis=2)


def mirror_standardisation(feats):
    """Mean and scale of :func:`box_features` that commute with mirroring.

    Features whose sign flips in a mirrored window keep mean 0 and take their
    root mean square as scale; x1 and x2 share one scale. Standardised
    features of a mirrored window are then the mirrored standardised ones.

    Examples
    --------
    >>> import numpy as np
    >>> from estimators._vrunet_data import mirror_standardisation
    >>> mean, scale = mirror_standardisation(np.random.default_rng(0).normal(1, 2, (50, 4, 12)))
    >>> float(mean[0]), bool(scale[0] == scale[2]), mean.shape
    (0.0, True, (12,))
    """
    flat = feats.reshape(-1, feats.shape[-1])
    mean = flat.mean(axis=0)
    scale = flat.std(axis=0)
    signed = _MIRROR_SIGNED + [flat.shape[1] - 4]
    mean[signed] = 0.0
    rms = np.sqrt(np.mean(np.square(flat), axis=0))
    scale[signed] = rms[signed]
    for a, b in _MIRROR_PAIRS:
        scale[[a, b]] = np.sqrt((rms[a] ** 2 + rms[b] ** 2) / 2)
    return mean, scale + 1e-6


def pose_features(pose):
    """Keypoints ``(n, T, 17, 3)`` in pixels relative to the pedestrian's body.

    Each frame's visible keypoints relative to their mean, divided by the
    window's body height (the median over frames of the visible keypoints'
    vertical extent): a pose looks the same wherever the pedestrian is in the
    image and however far away. Image coordinates would leave the limbs'
    movements a few thousandths of the input's range, too little for the
    pose encoder to learn distraction at all. Missing keypoints (visibility
    0) are zeros; the visibility is kept as the third value. Mirroring a
    window negates x and swaps left and right keypoints, as
    :func:`estimators.nn.mirror.mirror_pose` does.

    Parameters
    ----------
    pose : ndarray of shape (n, T, 17, 3)
        Keypoints x, y in pixels and visibility (COCO order).

    Returns
    -------
    ndarray of shape (n, T, 17, 3)

    Examples
    --------
    >>> import numpy as np
    >>> from estimators._vrunet_data import pose_features
    >>> pose = np.zeros((1, 1, 17, 3))
    >>> pose[0, 0, :2] = [[500., 300., 1.], [520., 500., 1.]]  # two visible keypoints
    >>> pose_features(pose)[0, 0, :3].tolist()
    [[-0.05, -0.5, 1.0], [0.05, 0.5, 1.0], [0.0, 0.0, 0.0]]
    """
    seen = pose[..., 2:] > 0
    count = seen.sum(axis=2, keepdims=True)
    centre = (pose[..., :2] * seen).sum(axis=2, keepdims=True) / np.maximum(count, 1)
    y = np.where(seen[..., 0], pose[..., 1], np.nan)
    with warnings.catch_warnings():  # frames or windows without two visible keypoints
        warnings.simplefilter("ignore", RuntimeWarning)
        extent = np.nanmax(y, axis=2) - np.nanmin(y, axis=2)
        height = np.nanmedian(np.where(extent > 0, extent, np.nan), axis=1)
    height = np.where(np.isfinite(height), height, 1.0)[:, None, None, None]
    xy = np.where(seen, (pose[..., :2] - centre) / height, 0.0)
    return np.concatenate([xy, seen.astype(xy.dtype)], axis=3)


def pose_standardisation(feats):
    """Mean and scale per keypoint and coordinate of :func:`pose_features` (visible only).

    Mirror partners (left and right keypoints) share their scale, their y
    mean and opposite x means, so standardised features of a mirrored window
    are the mirrored standardised ones.

    Examples
    --------
    >>> import numpy as np
    >>> from estimators._vrunet_data import pose_standardisation
    >>> feats = np.random.default_rng(0).normal(0, 1, (20, 5, 17, 3))
    >>> feats[..., 2] = 1.0
    >>> mean, scale = pose_standardisation(feats)
    >>> mean.shape, bool(mean[5, 0] == -mean[6, 0]), bool(scale[5, 1] == scale[6, 1])
    ((17, 2), True, True)
    """
    seen = feats[..., 2:] > 0
    xy = np.where(seen, feats[..., :2], np.nan).reshape(-1, 17, 2)
    with warnings.catch_warnings():  # keypoints never seen in training: mean 0, scale 1
        warnings.simplefilter("ignore", RuntimeWarning)
        mean, var = np.nanmean(xy, axis=0), np.nanvar(xy, axis=0)
    mean, var = np.nan_to_num(mean), np.nan_to_num(var, nan=1.0)
    mean[:, 0] = (mean[:, 0] - mean[FLIP_KEYPOINTS, 0]) / 2
    mean[:, 1] = (mean[:, 1] + mean[FLIP_KEYPOINTS, 1]) / 2
    return mean, np.sqrt((var + var[FLIP_KEYPOINTS]) / 2) + 1e-3


def standardise_pose(feats, mean, scale):
    """:func:`pose_features` standardised by :func:`pose_standardisation`'s ``mean, scale``.

    Missing keypoints stay zeros; the visibility is kept.

    Examples
    --------
    >>> import numpy as np
    >>> from estimators._vrunet_data import standardise_pose
    >>> feats = np.zeros((1, 1, 17, 3))
    >>> feats[0, 0, 0] = [0.5, -0.5, 1.0]
    >>> standardise_pose(feats, np.full((17, 2), 0.25), np.full((17, 2), 0.5))[0, 0, :2].tolist()
    [[0.5, -1.5, 1.0], [0.0, 0.0, 0.0]]
    """
    xy = np.where(feats[..., 2:] > 0, (feats[..., :2] - mean) / scale, 0.0)
    return np.concatenate([xy, feats[..., 2:]], axis=3)


class VRUNetDataset(BatchDataset):
    """:class:`BatchDataset` for VRUNet: ``y`` is a mapping, scenes come from a table.

    ``X["scene_table"]`` (the distinct mean masks, any length) is taken out of
    ``X``; each batch gets ``scene = scene_table[scene_id]``, so a mask shared
    by the pedestrians of one frame is stored once.
    """

    def __init__(self, X, y=None):
        X = dict(X)
        table = X.pop("scene_table", None)
        super().__init__(X, y)
        self.scene_table = None if table is None else _as_tensors(table)

    def __getitems__(self, indices):
        idx = torch.as_tensor(indices, dtype=torch.long)
        Xb = {k: v[idx] for k, v in self.X.items()}
        if self.scene_table is not None:
            Xb["scene"] = self.scene_table[Xb["scene_id"]]
        yb = (torch.zeros(len(idx)) if self.y is None
              else {k: v[idx] for k, v in self.y.items()})
        return Xb, yb


def _distinct_windows(masks):
    """Indices of the distinct windows of ``masks (n, ...)`` and each window's group.

    Windows are grouped on a digest of a strided sample and then compared in
    full, so the result is exact and costs about one read of the input. A
    window broadcast to every pedestrian of a frame (``np.broadcast_to``,
    stride 0 along axis 0) is recognised without reading it.

    Not ``np.unique(masks.reshape(n, -1), axis=0, return_inverse=True)``: that
    makes a contiguous copy of all the masks (a broadcast window becomes n
    real ones: 30 frames at 512x1024 are 15 MB per pedestrian) and sorts the
    full rows, where this reads each window once and copies nothing.
    """
    if masks.strides[0] == 0:
        return np.zeros(1, dtype=np.int64), np.zeros(len(masks), dtype=np.int64)
    flat = masks.reshape(len(masks), -1)
    step = max(1, flat.shape[1] // 4096)
    first, inverse, groups = [], np.empty(len(masks), dtype=np.int64), {}
    for i in range(len(masks)):
        key = hashlib.blake2b(flat[i, ::step].tobytes(), digest_size=16).digest()
        for j in groups.setdefault(key, []):
            if np.array_equal(flat[first[j]], flat[i]):
                inverse[i] = j
                break
        else:
            groups[key].append(len(first))
            inverse[i] = len(first)
            first.append(i)
    return np.asarray(first), inverse
