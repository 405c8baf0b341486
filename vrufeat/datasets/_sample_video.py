"""The short real video shipped with vrufeat: 40 frames of OpenCV's sample ``vtest.avi``."""

import os
import shutil
from pathlib import Path

from ._cache import cache_dir

_DATA = Path(__file__).resolve().parent / "data"
#: The bundled clip (mp4v, 768x576, 10 fps; ``vtest_clip.NOTICE`` says where it comes from).
SAMPLE_VIDEO_PATH = _DATA / "vtest_clip.mp4"
#: The default detector's people in the clip (``ForegroundDetector()``), a MOT ``det.txt``.
SAMPLE_DETECTIONS_PATH = _DATA / "vtest_clip_det.txt"
#: Where Debian's ``opencv-doc`` package puts OpenCV's sample video.
DEBIAN_VTEST = Path("/usr/share/doc/opencv-doc/examples/data/vtest.avi")


def load_sample_video(return_detections=False):
    """Return the path of the bundled video clip: people walking, filmed by a fixed camera.

    The clip is frames 0-39 of ``vtest.avi``, the sample video distributed
    with OpenCV's sources (768x576, 10 fps), re-encoded as mp4v. Beside it
    lie the people that the command line's default detector
    (:class:`vrufeat.video.ForegroundDetector`: OpenCV's HOG on the moving
    parts, boxes cut to the person) found in the clip, as a MOT Challenge
    ``det.txt``, so that :func:`vrufeat.video.track_video` runs on it with
    :class:`vrufeat.video.MOTDetections` where the installed OpenCV has no
    HOG detector.

    Parameters
    ----------
    return_detections : bool, default=False
        Also return the path of the ``det.txt``.

    Returns
    -------
    path : pathlib.Path
        The clip; ``(clip, det_txt)`` with ``return_detections=True``.

    Examples
    --------
    >>> from vrufeat.datasets import load_sample_video
    >>> load_sample_video().name
    'vtest_clip.mp4'
    >>> [p.name for p in load_sample_video(return_detections=True)]
    ['vtest_clip.mp4', 'vtest_clip_det.txt']
    """
    if return_detections:
        return SAMPLE_VIDEO_PATH, SAMPLE_DETECTIONS_PATH
    return SAMPLE_VIDEO_PATH


def fetch_vtest(data_home=None):
    """Return a local copy of OpenCV's whole sample video ``vtest.avi`` (795 frames, 8 MB).

    The copy is kept in ``$VRUFEAT_CACHE`` (default ``~/.cache/vrufeat``). It
    is copied there from ``data_home``, else ``$VRUFEAT_DATA``, else the path
    where Debian's ``opencv-doc`` package installs it.

    Parameters
    ----------
    data_home : str or path-like, default=None
        A folder holding ``vtest.avi``.

    Returns
    -------
    path : pathlib.Path

    Raises
    ------
    FileNotFoundError
        If no copy is found; the message says how to get one.

    Examples
    --------
    >>> from vrufeat.datasets import fetch_vtest
    >>> fetch_vtest().name  # doctest: +SKIP
    'vtest.avi'
    """
    cached = cache_dir() / "vtest.avi"
    if cached.is_file():
        return cached
    home = data_home or os.environ.get("VRUFEAT_DATA")
    sources = ([Path(home).expanduser() / "vtest.avi"] if home else []) + [DEBIAN_VTEST]
    for source in sources:
        if source.is_file():
            cached.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(source, cached.with_suffix(".tmp"))
            os.replace(cached.with_suffix(".tmp"), cached)
            return cached
    raise FileNotFoundError(
        f"vtest.avi is in none of {[str(s) for s in sources]}. It is OpenCV's sample "
        "video (samples/data/vtest.avi in its sources); Debian ships it in opencv-doc: "
        "apt-get download opencv-doc && dpkg-deb --fsys-tarfile opencv-doc_*.deb | "
        "tar -x ./usr/share/doc/opencv-doc/examples/data/vtest.avi, then set VRUFEAT_DATA "
        "to the folder that holds it.")
