"""Tracks from the per-pedestrian records of a loader: sorting, split or interpolated gaps."""

import numpy as np

from ._track import Track


def make_tracks(rec, video, gaps):
    """The :class:`Track` (or, for ``gaps="split"``, tracks) of one pedestrian record.

    ``rec`` holds ``video_id``, ``ped_id``, ``frames``, ``box``, ``labels``
    and ``context`` (dicts of per-frame arrays; a label may be None),
    ``attributes`` and, where the data set has them, ``ego`` (per-frame
    floats); ``video`` the description of its video (``image_size``, and
    ``fps`` where the loader knows it).
    Frames are sorted; gaps in them are split into one track per contiguous
    run, or filled with interpolated boxes, ``-1`` labels and context and
    NaN ``ego`` (``gaps="interpolate"``).
    """
    frames = rec["frames"]
    if np.all(np.diff(frames) == 1):  # sorted, without gaps: most tracks
        runs = [rec]
    else:
        runs = _runs(rec, gaps)
    return [Track(rec["video_id"], rec["ped_id"], r["frames"], r["box"],
                  image_size=video["image_size"], fps=video.get("fps"),
                  labels={k: v for k, v in r["labels"].items() if v is not None},
                  context=r["context"], attributes=rec["attributes"], ego=r.get("ego"))
            for r in runs]


def _runs(rec, gaps):
    """The records of the tracks of ``rec`` sorted, its gaps split or interpolated."""
    frames = rec["frames"]
    order = np.argsort(frames, kind="stable")
    if np.any(order != np.arange(len(frames))):
        rec = _take(rec, order)
        frames = rec["frames"]
    if gaps == "interpolate":
        full = np.arange(frames[0], frames[-1] + 1)
        if len(full) != len(frames):
            rec = _interpolate(rec, full)
        runs = [rec]
    else:
        breaks = np.flatnonzero(np.diff(frames) != 1) + 1
        bounds = np.r_[0, breaks, len(frames)]
        runs = [_take(rec, np.arange(a, b)) for a, b in zip(bounds[:-1], bounds[1:])]
    return runs


def _take(rec, index):
    out = dict(rec, frames=rec["frames"][index], box=rec["box"][index])
    out["labels"] = {k: (None if v is None else v[index]) for k, v in rec["labels"].items()}
    out["context"] = {k: v[index] for k, v in rec["context"].items()}
    if "ego" in rec:
        out["ego"] = {k: v[index] for k, v in rec["ego"].items()}
    return out


def _interpolate(rec, full):
    pos = np.searchsorted(full, rec["frames"])
    box = np.stack([np.interp(full, rec["frames"], rec["box"][:, j]) for j in range(4)], 1)

    def spread(values, missing=-1, dtype=np.int8):
        if values is None:
            return None
        out = np.full(len(full), missing, dtype=dtype)
        out[pos] = values
        return out

    out = dict(rec, frames=full, box=box.astype(np.float32))
    out["labels"] = {k: spread(v) for k, v in rec["labels"].items()}
    out["context"] = {k: spread(v) for k, v in rec["context"].items()}
    if "ego" in rec:
        out["ego"] = {k: spread(v, np.nan, np.float32) for k, v in rec["ego"].items()}
    return out
