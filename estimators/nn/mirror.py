"""Left-right mirroring of prepared network inputs and outputs (flip augmentation)."""

import torch

from vrufeat.augment import FLIP_KEYPOINTS


def _permuted(t, order, sign):
    """``t[..., order] * sign``; indexing, not reshaping, keeps an exported graph's batch free."""
    return t[..., order] * t.new_tensor(sign)


def mirror_box_groups(t):
    """Mirror box values ``(..., 4k)``, each group of 4 being x1, y1, x2, y2.

    Values measured from a box's own frame (offsets, differences, boxes
    relative to another box) mirror to ``x1' = -x2, x2' = -x1``; y is kept.

    Examples
    --------
    >>> import torch
    >>> from estimators.nn.mirror import mirror_box_groups
    >>> mirror_box_groups(torch.tensor([1., 2., 3., 4.])).tolist()
    [-3.0, 2.0, -1.0, 4.0]
    """
    starts = range(0, t.shape[-1], 4)
    order = [i + j for i in starts for j in (2, 1, 0, 3)]
    return _permuted(t, order, [-1.0, 1.0, -1.0, 1.0] * len(starts))


def mirror_box_features(t):
    """Mirror VRUNet's box features per frame (see ``estimators._vrunet_data.box_features``).

    The first 8 (box relative to the last one and frame differences, over
    its height) mirror as box groups; the shape features after them, if any,
    stay; of the last 4 (centre x, centre y, width, height as fractions of
    the image, the centre relative to the image centre) the centre x changes
    sign.

    Examples
    --------
    >>> import torch
    >>> from estimators.nn.mirror import mirror_box_features
    >>> mirror_box_features(torch.arange(12.)).tolist()
    [-2.0, 1.0, -0.0, 3.0, -6.0, 5.0, -4.0, 7.0, -8.0, 9.0, 10.0, 11.0]
    """
    n_shape = t.shape[-1] - 12
    order = [2, 1, 0, 3, 6, 5, 4, 7, *range(8, t.shape[-1])]
    return _permuted(t, order, [-1.0, 1.0] * 4 + [1.0] * n_shape + [-1.0, 1.0, 1.0, 1.0])


def mirror_pose(pose):
    """Mirror VRUNet's keypoint input ``(B, T, 17, 3)``: body-relative x, y and visibility.

    Left and right keypoints swap (COCO order) and x changes sign (see
    ``estimators._vrunet_data.pose_features``; its standardisation keeps
    this true); missing keypoints stay zeros.

    Examples
    --------
    >>> import torch
    >>> from estimators.nn.mirror import mirror_pose
    >>> pose = torch.zeros(1, 1, 17, 3)
    >>> pose[0, 0, 9] = torch.tensor([-0.2, 0.5, 1.0])  # the left wrist
    >>> mirror_pose(pose)[0, 0, 10].tolist()  # becomes the right wrist
    [0.20000000298023224, 0.5, 1.0]
    """
    swapped = pose[:, :, torch.as_tensor(FLIP_KEYPOINTS, device=pose.device)]
    return swapped * swapped.new_tensor([-1.0, 1.0, 1.0])


def mirror_trajectory(t):
    """Mirror predicted offsets ``(..., 4)`` (boxes) or ``(..., 2)`` (centres).

    Examples
    --------
    >>> import torch
    >>> from estimators.nn.mirror import mirror_trajectory
    >>> mirror_trajectory(torch.tensor([[3., 1.]])).tolist()
    [[-3.0, 1.0]]
    """
    if t.shape[-1] == 2:
        return _permuted(t, [0, 1], [-1.0, 1.0])
    return mirror_box_groups(t)
