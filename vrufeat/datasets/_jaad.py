"""Load the official JAAD annotations (folder, tar.xz or zip archive) as a TrackSet."""

import functools
import os
import re
from numbers import Integral
from pathlib import Path


from .._sklearn import Interval, StrOptions, validate_params
from ._archive import AnnotationFiles
from ._cache import cached_parse
from ._jaad_join import TRACK_LABELS, Join
from ._jaad_xml import READERS
from ._parallel import parallel_map
from ._posefiles import attach_jaad_poses
from ._records import make_tracks
from ._track import TrackSet
from ._xml import read_with_fallback

KINDS = ("annotations", "annotations_appearance", "annotations_attributes",
         "annotations_traffic", "annotations_vehicle")
#: Bumped whenever the parsed result changes, so that old cache entries are ignored.
CACHE_VERSION = 1
JAAD_URL = "https://github.com/ykotseruba/JAAD/archive/refs/heads/JAAD_2.0.zip"


@validate_params(
    {"path": [str, os.PathLike], "subset": [StrOptions({"all", "beh"})],
     "split": [StrOptions({"train", "val", "test"}), None], "split_type": [str],
     "cache": ["boolean"], "gaps": [StrOptions({"split", "interpolate"})],
     "n_jobs": [Interval(Integral, None, -1, closed="right"),
                Interval(Integral, 1, None, closed="left"), None],
     "poses": [str, os.PathLike, None],
     "eye_ear_order": [StrOptions({"openpose", "left_first"})]},
    prefer_skip_nested_validation=True)
def load_jaad(path, subset="all", split=None, split_type="default", cache=True,
              gaps="split", n_jobs=None, poses=None, eye_ear_order="openpose"):
    """Load the JAAD annotations as a :class:`TrackSet`.

    Reads the official layout (``annotations/``, ``annotations_appearance/``,
    ``annotations_attributes/``, ``annotations_traffic/``,
    ``annotations_vehicle/``, ``split_ids/``) from a folder, or straight from
    the ``.tar.xz`` archive of it, without extracting it.

    Each pedestrian becomes a :class:`Track` with the boxes, the behaviour
    labels (``gait`` from ``action``, ``attention`` from ``look``,
    ``crossing`` from ``cross``, ``occlusion``), the appearance labels
    (``orientation`` from ``pose_front/back/left/right``, ``distraction``
    from ``phone``), the per-frame traffic and ego-vehicle context and, for
    behaviour pedestrians, the attributes. ``-1`` marks what JAAD does not
    annotate for a frame.

    Pedestrians are joined across the five files by what each file really
    shares: the appearance file's ``id`` is wrong for most non-behaviour
    pedestrians, so appearance records are joined by ``old_id`` (and label),
    and every record must fall on a frame of the pedestrian's boxes.
    Attributes are joined by ``id`` and their ``old_id`` must agree.

    Parameters
    ----------
    path : str or path-like
        The JAAD folder (holding ``annotations/``), a folder holding ``JAAD/``,
        or a tar (``.tar.xz``) or zip archive of either.
    subset : {"all", "beh"}, default="all"
        "all": behaviour and other pedestrians (groups are dropped); "beh":
        behaviour pedestrians only.
    split : {None, "train", "val", "test"}, default=None
        Keep only the videos of this split of ``split_ids/<split_type>``.
    split_type : str, default="default"
        Folder of ``split_ids`` to read (``default``, ``high_visibility`` or
        ``all_videos`` in the official data).
    cache : bool, default=True
        Keep the parsed annotations in ``$VRUFEAT_CACHE`` (default
        ``~/.cache/vrufeat``) with :class:`joblib.Memory`, keyed on a hash of
        the input's content (not its path), so that a repeat load reads one
        file.
    gaps : {"split", "interpolate"}, default="split"
        What to do with the 19 tracks whose frame numbers have gaps: "split"
        makes one track per contiguous run (the pieces share the ``ped_id``);
        "interpolate" fills the missing frames with linearly interpolated
        boxes and ``-1`` labels and context.
    n_jobs : int or None, default=None
        Worker processes that parse the XML while the archive is
        decompressed (at most 4; forked, or those of a
        :func:`joblib.parallel_config` context's backend). None: one per idle
        core (the cores less those other processes keep busy, see
        ``_parallel.busy_elsewhere``; on one, this process parses),
        unless a :func:`joblib.parallel_config` context sets ``n_jobs`` or
        another backend; -1 uses every core. Unused when the cache answers.
    poses : str or path-like, default=None
        The WACV'21 benchmark's OpenPose pickle (or a folder of them) to give
        the tracks COCO-17 pose in pixels (see
        :func:`~vrufeat.datasets.read_jaad_poses`); frames without a pose
        have visibility 0.
    eye_ear_order : {"openpose", "left_first"}, default="openpose"
        Order of the eyes and ears in ``poses`` (OpenPose's r_eye, l_eye,
        r_ear, l_ear by default).

    Returns
    -------
    tracks : TrackSet
        ``tracks.videos`` describes every video of the selection (frames,
        image size, time of day, weather, location, road type).

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist or lacks the annotations.
    ValueError
        For an unknown ``subset``, ``split``, ``split_type`` or ``gaps``, and
        for a truncated or malformed file (the message names the file).

    Examples
    --------
    >>> from vrufeat.datasets import load_jaad, load_sample
    >>> from vrufeat.datasets._sample import SAMPLE_PATH
    >>> tracks = load_jaad(SAMPLE_PATH, subset="beh", split="train")
    >>> all(t.ped_id.endswith("b") for t in tracks)
    True
    """
    source = AnnotationFiles(path, KINDS + ("split_ids",), "JAAD")
    if cache:
        data = cached_parse(functools.partial(_parse, source, n_jobs), "jaad",
                            source.digest(), CACHE_VERSION)
    else:
        data = _parse(source, n_jobs)
    videos = _split_videos(data, split, split_type)
    labels = TRACK_LABELS if subset == "all" else ("pedestrian",)
    tracks = []
    for rec in data["tracks"]:
        if rec["video_id"] in videos and rec["label"] in labels:
            tracks.extend(make_tracks(rec, videos[rec["video_id"]], gaps))
    tracks = TrackSet(tracks, videos=videos)
    if poses is not None:
        tracks = attach_jaad_poses(tracks, poses, eye_ear_order, data["videos"])
    return tracks


def _split_videos(data, split, split_type):
    """The videos of parsed ``data`` in ``split_ids/<split_type>/<split>`` (all for None)."""
    splits = data["splits"]
    videos = {v: dict(info, fps=30.0) for v, info in data["videos"].items()}  # all 30 fps
    if split is None:
        return videos
    if split_type not in splits:
        raise ValueError(f"split_type must be one of {sorted(splits)}, got {split_type!r}")
    if split not in splits[split_type]:
        raise ValueError(f"split_ids/{split_type} has no {split!r} list; it has "
                         f"{sorted(splits[split_type])}")
    keep = set(splits[split_type][split])
    return {v: info for v, info in videos.items() if v in keep}


def fetch_jaad(data_home=None):
    """Return the path of a local copy of the JAAD annotations, downloading it if needed.

    Looks in ``data_home``, else ``$VRUFEAT_DATA``, else ``~/vrufeat_data``,
    for ``JAAD-annotations.tar.xz``, a ``JAAD/`` folder or an extracted
    official repository (``JAAD-JAAD_2.0/``). If none is there, downloads the
    official annotation repository archive (``JAAD_URL``) into it.

    Parameters
    ----------
    data_home : str or path-like, default=None
        Folder of the local copy.

    Returns
    -------
    path : pathlib.Path
        Pass it to :func:`load_jaad`.

    Raises
    ------
    OSError
        If no local copy exists and the download fails (e.g. offline); the
        message says where to put the annotations by hand.

    Examples
    --------
    >>> import os
    >>> from vrufeat.datasets import fetch_jaad
    >>> path = fetch_jaad(os.environ.get("VRUFEAT_DATA", "../shared/data"))  # doctest: +SKIP
    """
    home = Path(data_home or os.environ.get("VRUFEAT_DATA") or Path.home() / "vrufeat_data")
    home = home.expanduser()
    for name in ("JAAD-annotations.tar.xz", "JAAD", "JAAD-JAAD_2.0"):
        candidate = home / name
        if candidate.exists():
            return candidate
    import io
    import urllib.request
    import zipfile

    try:
        with urllib.request.urlopen(JAAD_URL, timeout=30) as response:
            payload = response.read()
    except OSError as exc:
        raise OSError(
            f"no JAAD annotations in {home} and the download from {JAAD_URL} failed "
            f"({exc}). Put JAAD-annotations.tar.xz or the JAAD/ folder in {home}, or "
            "set VRUFEAT_DATA to the folder that holds them.") from exc
    home.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(io.BytesIO(payload)) as archive:
        archive.extractall(home)
    return home / "JAAD-JAAD_2.0"


def _parse(source, n_jobs):
    """Read and parse every file of ``source``, joining them as they come (:class:`Join`)."""
    join, splits = Join(), {}

    def tasks():
        for name, data in source.files():
            kind, _, rest = name.partition("/")
            if kind == "split_ids":
                split_type, _, file = rest.partition("/")
                if file.endswith(".txt") and "/" not in file:
                    splits.setdefault(split_type, {})[file[:-4]] = data.decode().split()
                continue
            video = re.match(r"(video_\d+)", rest)
            if video is not None and kind in KINDS:
                yield (kind, video.group(1)), (READERS[kind], name, data)

    for (kind, video), parsed in parallel_map(read_with_fallback, tasks(), n_jobs):
        join.add(kind, video, parsed)
    data = join.result(splits)
    if not data["videos"]:
        raise FileNotFoundError(f"no annotations/video_*.xml files in {source.path}")
    return data
