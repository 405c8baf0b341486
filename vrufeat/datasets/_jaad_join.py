"""Join the five JAAD files of a video into one record per pedestrian, as they are parsed."""

import numpy as np

TRACK_LABELS = ("pedestrian", "ped")  # "people" (groups) is never loaded
#: Orientation code (front 0, back 1, left 2, right 3) of pose_back/front/left/right.
_ORIENTATION = np.array([1, 0, 2, 3])


class Join:
    """The per-video results of the five readers, joined into per-pedestrian records.

    Pedestrians are joined by what each file really shares: appearance records
    by ``(label, old_id)`` (their ``id`` is wrong for most non-behaviour
    pedestrians) and only on frames of the pedestrian's boxes; attributes by
    ``id``, with an agreeing ``old_id``. A record that matches no track is a
    ``ValueError`` naming the video.

    A video's appearance and attributes are joined as soon as its annotations
    are in (:meth:`add`): the archive holds every annotation file, then every
    appearance file, and so on, so that this work is done while the rest is
    read and only the small traffic and vehicle files are joined after the
    last file (:meth:`result`).

    Examples
    --------
    >>> import numpy as np
    >>> from vrufeat.datasets._jaad_join import Join
    >>> join = Join()
    >>> join.add("annotations", "video_0001", {
    ...     "size": (1920, 1080), "meta": {}, "tracks": [{
    ...         "label": "ped", "ped_id": "0_1_2", "old_id": "ped1",
    ...         "frames": np.arange(3), "box": np.ones((3, 4)), "occlusion": np.zeros(3)}]})
    >>> [rec["ped_id"] for rec in join.result({})["tracks"]]
    ['0_1_2']
    """

    def __init__(self):
        self._videos, self._early, self._context = {}, {}, {}

    def add(self, kind, video, parsed):
        """Take the result ``parsed`` of the reader of ``kind`` for ``video``."""
        if kind == "annotations":
            self._videos[video] = _Video(video, parsed)
            for early_kind, early in self._early.pop(video, {}).items():
                self._videos[video].add(early_kind, early)
        elif kind in ("annotations_appearance", "annotations_attributes"):
            if video in self._videos:
                self._videos[video].add(kind, parsed)
            else:
                self._early.setdefault(video, {})[kind] = parsed
        else:
            self._context.setdefault(video, {})[kind] = parsed

    def result(self, splits):
        """``{"videos", "tracks", "splits"}``: each video's description and the records of
        its pedestrians (video by video, in name order). Appearance and attributes of
        a video without annotations are ignored."""
        videos, records = {}, []
        for name in sorted(self._videos):
            context = self._context.get(name, {})
            traffic = context.get("annotations_traffic", {})
            videos[name], tracks = self._videos[name].records(
                traffic, context.get("annotations_vehicle"))
            records += tracks
        return {"videos": videos, "tracks": records, "splits": splits}


class _Video:
    """The tracks of one video's annotations, with its appearance and attributes joined."""

    def __init__(self, video, annotations):
        self.video, self.annotations = video, annotations
        self.tracks = {t["ped_id"]: t for t in annotations["tracks"]
                       if t["label"] in TRACK_LABELS}

    def add(self, kind, parsed):
        if kind == "annotations_appearance":
            by_old = {(t["label"], t["old_id"]): t for t in self.tracks.values()}
            for key, (frames, table) in parsed.items():
                if key not in by_old:
                    raise ValueError(f"{self.video}: appearance record for {key[0]} "
                                     f"{key[1]!r} has no matching track in the annotations")
                _add_appearance(self.video, by_old[key], frames, table)
            return
        for ped_id, attrs in parsed.items():
            track = self.tracks.get(ped_id)
            if track is None or track["old_id"] != attrs.get("old_id", track["old_id"]):
                raise ValueError(f"{self.video}: attributes of {ped_id!r} match no track "
                                 "with the same old_id")
            track["attributes"] = {k: v for k, v in attrs.items() if k != "old_id"}

    def records(self, traffic, vehicle):
        """The video's description and its pedestrians' records, with their context."""
        ann = self.annotations
        info = dict(ann["meta"], image_size=ann["size"],
                    road_type=traffic.get("road_type", ""))
        records = []
        for track in self.tracks.values():
            frames = track["frames"]
            context = {key: _at(traffic.get(key), frames)
                       for key in ("ped_crossing", "ped_sign", "stop_sign", "traffic_light")}
            context["vehicle"] = _at(vehicle, frames)
            records.append({
                "video_id": self.video, "label": track["label"], "ped_id": track["ped_id"],
                "frames": frames, "box": track["box"], "context": context,
                "labels": {
                    "gait": track.get("action"), "attention": track.get("look"),
                    "crossing": track.get("cross"), "occlusion": track["occlusion"],
                    "orientation": track.get("orientation"),
                    "distraction": track.get("distraction")},
                "attributes": track.get("attributes", {})})
        return info, records


def _add_appearance(video, track, frames, table):
    pos = np.minimum(np.searchsorted(track["frames"], frames), len(track["frames"]) - 1)
    if not np.array_equal(track["frames"][pos], frames):
        raise ValueError(f"{video}: appearance frames of {track['ped_id']} fall outside "
                         "its box frames")
    n = len(track["frames"])
    distraction = np.full(n, -1, dtype=np.int8)
    distraction[pos] = table[:, 0]
    poses = table[:, 1:]  # back, front, left, right
    code = _ORIENTATION[np.argmax(poses, axis=1)]
    code[poses.sum(axis=1) != 1] = -1
    orientation = np.full(n, -1, dtype=np.int8)
    orientation[pos] = code
    track["distraction"], track["orientation"] = distraction, orientation


def _at(column, frames):
    if column is not None and len(frames) and frames.max() < len(column):
        return column[frames]
    out = np.full(len(frames), -1, dtype=np.int8)
    if column is not None:
        inside = frames < len(column)
        out[inside] = column[frames[inside]]
    return out
