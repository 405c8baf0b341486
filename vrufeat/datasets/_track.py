"""Track and TrackSet: one pedestrian followed through one video, and a collection."""

from collections.abc import Sequence

import numpy as np

from ..tasks import LABELS

#: Per-frame context columns of a track (``Track.context``), in this order.
CONTEXT = ("ped_crossing", "ped_sign", "stop_sign", "traffic_light", "vehicle")
#: Continuous ego-vehicle state per frame (``Track.ego``, float32, NaN = not recorded):
#: speeds in km/h, heading in degrees, accelerations as the sensor reports them.
EGO = ("speed", "gps_speed", "heading", "acc_x", "acc_y", "acc_z")
N_KEYPOINTS = 17
#: Names of the COCO-17 keypoints of ``Track.pose``, in COCO order.
KEYPOINTS = (
    "nose", "l_eye", "r_eye", "l_ear", "r_ear", "l_shoulder", "r_shoulder",
    "l_elbow", "r_elbow", "l_wrist", "r_wrist", "l_hip", "r_hip", "l_knee",
    "r_knee", "l_ankle", "r_ankle",
)


class Track:
    """One pedestrian followed through one video over contiguous frames.

    Parameters
    ----------
    video_id : str
        Video the track belongs to, e.g. ``"video_0001"``.
    ped_id : str
        Pedestrian id, unique within the video.
    frames : array-like of int, shape (T,)
        Consecutive frame numbers (no gaps).
    box : array-like of float, shape (T, 4)
        Boxes as x1, y1, x2, y2 in pixels.
    image_size : tuple of int, default=(1920, 1080)
        Width and height of the video frames (the pixels of ``box`` and
        ``pose``: x right, y down, origin at the top-left corner).
    pose : array-like of float, shape (T, 17, 3), default=None
        COCO-17 keypoints (x, y in pixels, visibility in [0, 1]; 0 = missing).
    labels : dict of str to array-like of int, default=None
        Per-frame labels (``LABELS``), ``-1`` = unknown. Missing labels are
        filled with ``-1``.
    context : dict of str to array-like of int, default=None
        Per-frame scene context (``CONTEXT``). Missing entries are ``-1``.
    attributes : dict, default=None
        Per-track attributes (JAAD behaviour pedestrians only).
    scene : array-like of uint8, shape (T, H, W), default=None
        Class-index segmentation masks.
    ego : dict of str to array-like of float, default=None
        Continuous ego-vehicle state per frame (``EGO``; PIE's OBD sensor),
        NaN where not recorded. Kept apart from the int8 ``context``. None:
        the data set has none (JAAD).
    fps : float, default=None
        Frame rate of the video (frames per second); None: unknown (then
        :class:`~vrufeat.windows.SlidingWindow` takes the ``fps`` of the
        video from ``TrackSet.videos``, if any).

    Raises
    ------
    ValueError
        For arrays of the wrong shape, NaN or inf, frames with gaps, and boxes
        that are not boxes (``x2 <= x1`` or ``y2 <= y1``: reversed or of zero
        size).

    Examples
    --------
    >>> import numpy as np
    >>> from vrufeat.datasets import Track
    >>> t = Track("v1", "p1", frames=[3, 4], box=[[0, 0, 10, 30], [1, 0, 11, 30]])
    >>> len(t), t.labels["gait"].tolist()
    (2, [-1, -1])
    """

    def __init__(self, video_id, ped_id, frames, box, image_size=(1920, 1080),
                 pose=None, labels=None, context=None, attributes=None, scene=None,
                 ego=None, fps=None):
        self.video_id = str(video_id)
        self.ped_id = str(ped_id)
        self.image_size = (int(image_size[0]), int(image_size[1]))
        self.frames = np.asarray(frames, dtype=np.int64).reshape(-1)
        n = len(self.frames)
        if n == 0:
            raise ValueError(f"track {self.key}: a track needs at least one frame")
        if n > 1 and (self.frames[1:] - self.frames[:-1] != 1).any():
            raise ValueError(
                f"track {self.key}: frames must be consecutive; split or "
                "interpolate tracks with gaps first")
        self.box = _array(box, np.float32, (n, 4), "box", self.key)
        check_box_order(self.box, f"track {self.key}: box")
        self.fps = check_fps(fps, f"track {self.key}: fps")
        self.pose = None if pose is None else _array(
            pose, np.float32, (n, N_KEYPOINTS, 3), "pose", self.key)
        self.labels = _per_frame(labels, LABELS, n, "labels", self.key)
        self.context = _per_frame(context, CONTEXT, n, "context", self.key)
        self.attributes = dict(attributes or {})
        if scene is not None:
            scene = np.asarray(scene)
            if scene.ndim != 3 or scene.shape[0] != n:
                raise ValueError(
                    f"track {self.key}: scene must have shape ({n}, H, W), "
                    f"got {scene.shape}")
            scene = scene.astype(np.uint8, copy=False)
        self.scene = scene
        self.ego = None if ego is None else _per_frame(ego, EGO, n, "ego", self.key,
                                                         np.float32, np.nan)

    @property
    def key(self):
        """``(video_id, ped_id)``: the pedestrian (the pieces of a track split at gaps share it)."""
        return (self.video_id, self.ped_id)

    def __len__(self):
        return len(self.frames)

    def __repr__(self):
        return (f"Track(video_id={self.video_id!r}, ped_id={self.ped_id!r}, "
                f"frames={self.frames[0]}..{self.frames[-1]}, "
                f"pose={self.pose is not None}, scene={self.scene is not None})")

    def __eq__(self, other):
        if not isinstance(other, Track):
            return NotImplemented
        arrays = ("frames", "box", "pose", "scene")
        return (self.key == other.key and self.image_size == other.image_size
                and self.fps == other.fps
                and self.attributes == other.attributes
                and all(_same(getattr(self, a), getattr(other, a)) for a in arrays)
                and all(_same(self.labels[k], other.labels[k]) for k in LABELS)
                and all(_same(self.context[k], other.context[k]) for k in CONTEXT)
                and (self.ego is None) == (other.ego is None)
                and (self.ego is None or all(np.array_equal(self.ego[k], other.ego[k],
                                                            equal_nan=True) for k in EGO)))

    __hash__ = None

    def slice(self, start, stop):
        """Return the sub-track of positions ``start:stop`` (not frame numbers).

        Examples
        --------
        >>> from vrufeat.datasets import Track
        >>> t = Track("v", "p", frames=range(5), box=[[0, 0, 1, 1]] * 5)
        >>> t.slice(1, 3).frames.tolist()
        [1, 2]
        """
        sl = slice(start, stop)
        return Track(
            self.video_id, self.ped_id, self.frames[sl], self.box[sl],
            image_size=self.image_size,
            pose=None if self.pose is None else self.pose[sl],
            labels={k: v[sl] for k, v in self.labels.items()},
            context={k: v[sl] for k, v in self.context.items()},
            attributes=self.attributes,
            scene=None if self.scene is None else self.scene[sl],
            ego=None if self.ego is None else {k: v[sl] for k, v in self.ego.items()},
            fps=self.fps)


def check_box_order(box, what):
    """Raise a ``ValueError`` unless every box ``(..., 4)`` has ``x2 > x1`` and ``y2 > y1``.

    ``what`` names the boxes in the message, which gives the first bad box's
    index and values.

    Examples
    --------
    >>> import numpy as np
    >>> from vrufeat.datasets._track import check_box_order
    >>> check_box_order(np.array([[0., 0., 10., 30.]]), "box")
    >>> check_box_order(np.array([[10., 0., 0., 30.]]), "box")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: box 0 is [10.0, 0.0, 0.0, 30.0]: boxes are x1, y1, x2, y2 with x2 > x1 ...
    """
    box = np.asarray(box)
    bad = (box[..., 2] <= box[..., 0]) | (box[..., 3] <= box[..., 1])
    if bad.any():
        index = np.argwhere(bad)[0]
        where = ", ".join(map(str, index.tolist()))
        raise ValueError(f"{what} {where} is {box[tuple(index)].tolist()}: boxes are x1, y1, "
                         "x2, y2 with x2 > x1 and y2 > y1 (reversed or zero-size boxes are "
                         "not boxes)")


def check_fps(fps, what):
    """``fps`` as a positive float, or None (unknown); a ``ValueError`` otherwise.

    Examples
    --------
    >>> from vrufeat.datasets._track import check_fps
    >>> check_fps(30, "fps"), check_fps(None, "fps")
    (30.0, None)
    """
    if fps is None:
        return None
    try:
        value = float(fps)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a positive number or None, got {fps!r}") from None
    if not np.isfinite(value) or value <= 0:
        raise ValueError(f"{what} must be a positive number or None, got {fps!r}")
    return value


def _same(a, b):
    if a is None or b is None:
        return a is None and b is None
    return a.shape == b.shape and np.array_equal(a, b)


def _array(value, dtype, shape, name, key):
    arr = np.asarray(value, dtype=dtype)
    if arr.shape != shape:
        raise ValueError(f"track {key}: {name} must have shape {shape}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"track {key}: {name} contains NaN or inf")
    return arr


def _per_frame(values, names, n, what, key, dtype=np.int8, missing=-1):
    values = dict(values or {})
    unknown = set(values) - set(names)
    if unknown:
        raise ValueError(f"track {key}: unknown {what} {sorted(unknown)}; "
                         f"valid names are {list(names)}")
    out = {}
    for name in names:
        if name not in values:
            out[name] = np.full(n, missing, dtype=dtype)
            continue
        arr = np.asarray(values[name])
        if arr.shape != (n,):
            raise ValueError(f"track {key}: {what}[{name!r}] must have shape ({n},), "
                             f"got {arr.shape}")
        out[name] = arr.astype(dtype)
    return out


class TrackSet(Sequence):
    """An ordered collection of :class:`Track` with video-level helpers.

    Parameters
    ----------
    tracks : iterable of Track
        The tracks.
    videos : dict, default=None
        Description of the videos the tracks were drawn from (video id to a
        dict, e.g. ``n_frames``, ``image_size`` and ``fps``); by default one empty entry
        per video of ``tracks``. Videos without tracks may be listed.

    Examples
    --------
    >>> from vrufeat.datasets import Track, TrackSet
    >>> ts = TrackSet([Track("v1", "a", [0], [[0, 0, 1, 1]]),
    ...                Track("v2", "b", [0], [[0, 0, 1, 1]])])
    >>> ts.video_ids
    ['v1', 'v2']
    >>> len(ts.select_videos(["v2"]))
    1
    """

    def __init__(self, tracks=(), videos=None):
        self.tracks = list(tracks)
        for t in self.tracks:
            if not isinstance(t, Track):
                raise TypeError(f"TrackSet holds Track objects, got {type(t).__name__}")
        if videos is None:
            videos = {t.video_id: {} for t in self.tracks}
        self.videos = dict(videos)

    def __len__(self):
        return len(self.tracks)

    def __getitem__(self, index):
        if isinstance(index, slice):
            return TrackSet(self.tracks[index], self.videos)
        if isinstance(index, (list, np.ndarray)):
            return TrackSet((self.tracks[i] for i in np.asarray(index, dtype=int)),
                            self.videos)
        return self.tracks[index]

    def __repr__(self):
        return f"TrackSet({len(self)} tracks, {len(self.video_ids)} videos)"

    def __eq__(self, other):
        if not isinstance(other, TrackSet):
            return NotImplemented
        return self.tracks == other.tracks

    __hash__ = None

    @property
    def video_ids(self):
        """Sorted list of the distinct video ids of the tracks."""
        return sorted({t.video_id for t in self.tracks})

    @property
    def ped_keys(self):
        """Sorted list of the distinct ``(video_id, ped_id)`` pairs."""
        return sorted({t.key for t in self.tracks})

    def select_videos(self, video_ids):
        """Return the tracks whose video is in ``video_ids``, in order."""
        keep = set(video_ids)
        return TrackSet((t for t in self.tracks if t.video_id in keep),
                        {v: info for v, info in self.videos.items() if v in keep})

    def filter(self, predicate):
        """Return the tracks for which ``predicate(track)`` is true (videos are kept)."""
        return TrackSet((t for t in self.tracks if predicate(t)), self.videos)

    def train_test_split(self, test_size=0.25, random_state=None):
        """Split by video so that no video is in both parts (``GroupShuffleSplit``).

        Parameters
        ----------
        test_size : float or int, default=0.25
            Fraction (float in (0, 1)) or number (int) of the videos, not
            tracks, that go to the test part; a fraction is rounded up, as in
            :class:`sklearn.model_selection.GroupShuffleSplit`.
        random_state : int, RandomState instance or None
            Seed of the shuffle.

        Returns
        -------
        train, test : TrackSet
            Videos without tracks stay with ``train``.

        Examples
        --------
        >>> from vrufeat.datasets import make_pedestrians
        >>> train, test = make_pedestrians(8, random_state=0).train_test_split(
        ...     0.25, random_state=0)
        >>> set(train.video_ids) & set(test.video_ids)
        set()
        """
        from sklearn.model_selection import GroupShuffleSplit

        groups = np.array([t.video_id for t in self.tracks], dtype=object)
        if len(set(groups)) < 2:
            raise ValueError("train_test_split needs tracks from at least 2 videos")
        splitter = GroupShuffleSplit(n_splits=1, test_size=test_size,
                                     random_state=random_state)
        _, test_index = next(splitter.split(groups, groups=groups))
        test = set(groups[test_index])
        return (self.select_videos(v for v in self.videos if v not in test),
                self.select_videos(test))
