"""Join the five JAAD files of a video into one record per pedestrian."""

import numpy as np

TRACK_LABELS = ("pedestrian", "ped")  # "people" (groups) is never loaded
#: Orientation code (front 0, back 1, left 2, right 3) of pose_back/front/left/right.
_ORIENTATION = np.array([1, 0, 2, 3])


def join(annotations, appearance, attributes, traffic, vehicle, splits):
    """``{"videos", "tracks", "splits"}`` from the per-video results of the five readers.

    Pedestrians are joined by what each file really shares: appearance records
    by ``(label, old_id)`` (their ``id`` is wrong for most non-behaviour
    pedestrians) and only on frames of the pedestrian's boxes; attributes by
    ``id``, with an agreeing ``old_id``. A record that matches no track is a
    ``ValueError`` naming the video.
    """
    videos, records = {}, []
    for video in sorted(annotations):
        ann = annotations[video]
        info = dict(ann["meta"], image_size=ann["size"],
                    road_type=traffic.get(video, {}).get("road_type", ""))
        videos[video] = info
        app = appearance.get(video, {})
        att = attributes.get(video, {})
        tracks = {t["ped_id"]: t for t in ann["tracks"] if t["label"] in TRACK_LABELS}
        by_old = {(t["label"], t["old_id"]): t for t in tracks.values()}
        for key, (frames, table) in app.items():
            if key not in by_old:
                raise ValueError(f"{video}: appearance record for {key[0]} {key[1]!r} has "
                                 "no matching track in the annotations")
            _add_appearance(video, by_old[key], frames, table)
        for ped_id, attrs in att.items():
            track = tracks.get(ped_id)
            if track is None or track["old_id"] != attrs.get("old_id", track["old_id"]):
                raise ValueError(f"{video}: attributes of {ped_id!r} match no track "
                                 "with the same old_id")
            track["attributes"] = {k: v for k, v in attrs.items() if k != "old_id"}
        for track in tracks.values():
            frames = track["frames"]
            context = {}
            for key in ("ped_crossing", "ped_sign", "stop_sign", "traffic_light"):
                context[key] = _at(traffic.get(video, {}).get(key), frames)
            context["vehicle"] = _at(vehicle.get(video), frames)
            records.append({
                "video_id": video, "label": track["label"], "ped_id": track["ped_id"],
                "frames": frames, "box": track["box"], "context": context,
                "labels": {
                    "gait": track.get("action"), "attention": track.get("look"),
                    "crossing": track.get("cross"), "occlusion": track["occlusion"],
                    "orientation": track.get("orientation"),
                    "distraction": track.get("distraction")},
                "attributes": track.get("attributes", {})})
    return {"videos": videos, "tracks": records, "splits": splits}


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
