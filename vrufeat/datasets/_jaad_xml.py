"""Readers of the five JAAD annotation files: fast regular expressions, ElementTree fallback."""

import functools
import re

import numpy as np

from ._xml import (Boxes, Fallback, as_bytes, box_run, by_frame, check_closed, chunks,
                   choices, codes, decimals, parse_xml)

ACTION = {b"standing": 0, b"walking": 1}
LOOK = {b"not-looking": 0, b"looking": 1}
CROSS = {b"not-crossing": 0, b"crossing": 1, b"crossing-irrelevant": -1}
OCCLUSION = {b"none": 0, b"part": 1, b"full": 2}
TRAFFIC_LIGHT = {b"n/a": 0, b"red": 1, b"green": 2}
VEHICLE = {b"stopped": 0, b"moving_slow": 1, b"moving_fast": 2, b"decelerating": 3,
           b"accelerating": 4}
INT_ATTRIBUTES = ("crossing", "crossing_point", "decision_point", "group_size", "num_lanes")

_TRACK = b'<track label="'
_ATTRIBUTE_NAME = re.compile(rb'<attribute name="([^"]*)">')
_SIZE = re.compile(rb"<original_size><width>(\d+)</width><height>(\d+)</height>")
_APP_TRACK = re.compile(rb'id="([^"]*)" label="([^"]*)" old_id="([^"]*)">')
_APP_BOX = re.compile(rb'frame="(\d+" hood="\d" object="\d" phone="[01]" pose_back="[01]" '
                      rb'pose_front="[01]" pose_left="[01]" pose_right="[01])"')
#: What an ``_APP_BOX`` match holds after the frame number, and where its five flags
#: (phone, pose_back, pose_front, pose_left, pose_right) sit, counted from its end.
_APP_TAIL = (b'" hood="0" object="0" phone="0" pose_back="0" pose_front="0" pose_left="0" '
             b'pose_right="0')
_FLAG_FROM_END = len(_APP_TAIL) - np.array([m.start() + 2 for m in re.finditer(
    rb'="', _APP_TAIL)][2:])


#: Order of the attributes the reader keeps inside a JAAD box element.
_BEH_ATTRIBUTES = ("id", "old_id", "look", "action", "cross", "occlusion")
_ATTRIBUTES = ("id", "old_id", "occlusion")
_BEH_NAMES, _NAMES = (tuple(n.encode() for n in names) for names in (_BEH_ATTRIBUTES,
                                                                      _ATTRIBUTES))
_FRAME_TRAFFIC = re.compile(rb'<frame id="(\d+)" ped_crossing="(\d+)" ped_sign="(\d+)" '
                            rb'stop_sign="(\d+)" traffic_light="([^"]*)" />')
_FRAME_VEHICLE = re.compile(rb'<frame action="([^"]*)" id="(\d+)" />')
_LABEL_CODES = {"action": ACTION, "look": LOOK, "cross": CROSS, "occlusion": OCCLUSION}


def read_annotations(data, tree=None):
    """Per-video dict: ``size`` (w, h), ``meta`` and a list of track records.

    The fast path matches each track's boxes with one regular expression
    made for the attribute names of its first box (every box must have
    them, in that order, with the same ``id`` and ``old_id`` and known
    labels), then reads the numbers and labels of all the boxes of the file
    at once, from where their quotes and tags are.
    """
    if tree is not None:
        return _annotations_from_tree(tree)
    check_closed(data, b"annotations")
    start = data.find(_TRACK)
    size = _SIZE.search(data, 0, start if start >= 0 else len(data))
    if size is None or start < 0 or b"&" in data:  # ElementTree decodes entities
        raise Fallback
    meta = _video_meta(data[:start].decode("utf-8", "replace"))
    tracks = []
    while start >= 0:
        start += len(_TRACK)
        label = data[start:data.index(b'"', start)].decode()
        first = data.index(b">", start) + 1
        if not data.startswith(b"<box ", first):
            raise Fallback
        names = tuple(_ATTRIBUTE_NAME.findall(data, first, data.find(b"</box>", first)))
        keep = _BEH_NAMES if label == "pedestrian" else _NAMES
        # The boxes run up to the track's end (no need to look for it first).
        match = (None if any(names.count(name) != 1 for name in keep)
                 else _box_run(names, keep).match(data, first))
        if match is None or not data.startswith(b"</track>", match.end()):
            raise Fallback
        tracks.append({"label": label, "ped_id": match["id"].decode(),
                       "old_id": match["old_id"].decode(), "span": match.span(),
                       "names": names, "keep": keep})
        start = data.find(_TRACK, match.end())
    _box_columns(np.frombuffer(data, dtype=np.uint8), tracks)
    return {"size": (int(size.group(1)), int(size.group(2))), "meta": meta,
            "tracks": tracks}


@functools.lru_cache(maxsize=None)
def _box_run(names, keep):
    """:func:`~._xml.box_run` of a track's boxes: the first names its ``id`` and
    ``old_id``, the others repeat them; the labels of ``keep`` must be known values."""
    def value(name, first):
        if name in (b"id", b"old_id"):
            return (f"(?P<{name.decode()}>" + '[^<"]*)' if first
                    else f"(?P={name.decode()})").encode()
        if name in keep:
            return b"(?:" + b"|".join(map(re.escape, _LABEL_CODES[name.decode()])) + b")"
        return rb'[^<"]*'

    return box_run(names, value)


def _box_columns(buf, tracks):
    """Add ``frames``, ``box`` and the labels to ``tracks``, read from the places of
    their quotes and tags (:class:`~._xml.Boxes`) all at once."""
    boxes = Boxes(buf, np.array([track.pop("span") for track in tracks]),
                  np.array([len(track["names"]) for track in tracks]))
    values = boxes.numbers(("frame", "xtl", "ytl", "xbr", "ybr"))
    frames, box = values[:, 0].astype(np.int64), values[:, 1:].astype(np.float32)
    bounds = boxes.bounds
    for track, a, b in zip(tracks, bounds[:-1], bounds[1:]):
        track["frames"], track["box"] = frames[a:b], box[a:b]
    for name in _BEH_NAMES[2:]:
        column = np.array([track["names"].index(name) if name in track["keep"] else -1
                           for track in tracks])[boxes.of_box]
        rows = np.flatnonzero(column >= 0)
        labels = choices(buf, *boxes.text(rows, column[rows], name),
                         _LABEL_CODES[name.decode()])
        a = 0
        for track, n in zip(tracks, np.diff(bounds)):
            if name in track["keep"]:
                track[name.decode()], a = labels[a:a + n], a + n
    for track in tracks:
        del track["names"], track["keep"]


def _video_meta(head_text):
    meta = {}
    for key in ("time_of_day", "weather", "location"):
        m = re.search(f"<{key}>([^<]*)</{key}>", head_text)
        meta[key] = m.group(1) if m else ""
    m = re.search(r"<size>(\d+)</size>", head_text)
    meta["n_frames"] = int(m.group(1)) if m else -1
    return meta


def _annotations_from_tree(root):
    size = root.find("meta/task/original_size")
    if size is None:
        raise ValueError("no meta/task/original_size")
    task = root.find("meta/task")
    meta = {key: (task.findtext(f"video_attributes/{key}") or "")
            for key in ("time_of_day", "weather", "location")}
    meta["n_frames"] = int(task.findtext("size") or -1)
    tracks = []
    for track in root.iter("track"):
        label = track.get("label")
        boxes = list(track.iter("box"))
        if not boxes:
            raise ValueError(f"a {label} track has no boxes")
        rows, attrs = [], {}
        for box in boxes:
            rows.append([float(box.get(k)) for k in ("frame", "xtl", "ytl", "xbr", "ybr")])
            for a in box.iter("attribute"):
                attrs.setdefault(a.get("name"), []).append((a.text or "").encode())
        rows = np.array(rows)
        ids, old_ids = set(attrs.get("id", ())), set(attrs.get("old_id", ()))
        if len(ids) != 1 or len(old_ids) != 1:
            raise ValueError(f"a {label} track has ids {sorted(ids)}: one expected")
        n = len(boxes)
        rec = {"label": label, "ped_id": ids.pop().decode(), "old_id": old_ids.pop().decode(),
               "frames": rows[:, 0].astype(np.int64), "box": rows[:, 1:].astype(np.float32)}
        for name in _BEH_ATTRIBUTES[2:] if label == "pedestrian" else ("occlusion",):
            values = attrs.get(name, [])
            if len(values) != n:
                raise ValueError(f"track {rec['ped_id']}: {len(values)} of {n} boxes "
                                 f"have a {name} attribute")
            rec[name] = codes(values, _LABEL_CODES[name], name)
        tracks.append(rec)
    return {"size": (int(size.findtext("width")), int(size.findtext("height"))),
            "meta": meta, "tracks": tracks}


def read_appearance(data, tree=None):
    """Per-video dict ``(label, old_id) -> (frames, table)``; table columns
    phone, pose_back, pose_front, pose_left, pose_right."""
    out = {}
    if tree is not None:
        keys = ("frame", "phone", "pose_back", "pose_front", "pose_left", "pose_right")
        for track in tree.iter("track"):
            rows = np.array([[int(b.get(k)) for k in keys] for b in track.iter("box")],
                            dtype=np.int64).reshape(-1, 6)
            out[(track.get("label"), track.get("old_id"))] = (rows[:, 0], rows[:, 1:])
        return out
    check_closed(data, b"pedestrian_appearance")
    keys, rows, counts = [], [], []
    for start, end in chunks(data, b"<track ", b"</track>"):
        head = _APP_TRACK.match(data, start)
        if head is None:
            raise Fallback
        keys.append((head.group(2).decode(), head.group(3).decode()))
        found = _APP_BOX.findall(data, start, end)
        if len(found) != data.count(b"<", start, end):  # each box matched, and nothing else
            raise Fallback
        rows += found
        counts.append(len(found))
    frames, flags = _appearance_table(rows)
    bounds = np.cumsum([0] + counts)
    for key, a, b in zip(keys, bounds[:-1], bounds[1:]):
        out[key] = frames[a:b], flags[a:b]
    return out


def _appearance_table(rows):
    """``(frames, flags)`` of the boxes of a file from their ``_APP_BOX`` matches:
    the frame number, then text of a fixed length with the flags at fixed places."""
    lengths = np.fromiter(map(len, rows), dtype=np.int64, count=len(rows))
    ends = np.cumsum(lengths)
    buf = np.frombuffer(b"".join(rows), dtype=np.uint8)
    frames = decimals(buf, ends - lengths, ends - len(_APP_TAIL)).astype(np.int64)
    flags = buf[ends[:, None] - _FLAG_FROM_END].astype(np.int64) - 48
    return frames, flags


def read_attributes(data, tree=None):
    """Per-video dict ``ped_id -> attributes``."""
    root = tree if tree is not None else parse_xml(data)
    out = {}
    for ped in root.iter("pedestrian"):
        attrs = dict(ped.attrib)
        for key in INT_ATTRIBUTES:
            if key in attrs:
                try:
                    attrs[key] = int(attrs[key])
                except ValueError:
                    raise ValueError(f"attribute {key}={attrs[key]!r} of pedestrian "
                                     f"{attrs.get('id')} is not an integer") from None
        out[attrs.pop("id")] = attrs
    return out


def read_traffic(data, tree=None):
    """Per-video dict: ``road_type`` and per-frame arrays indexed by frame id."""
    if tree is None:
        check_closed(data, b"traffic_scene")
        rows = _FRAME_TRAFFIC.findall(data)
        if len(rows) != data.count(b"<frame "):
            raise Fallback
        road = re.search(rb"<road_type>([^<]*)</road_type>", data)
        road = road.group(1).decode() if road else ""
        columns = list(zip(*rows)) or [()] * 5
    else:
        columns = list(zip(*(tuple(f.get(k) for k in ("id", "ped_crossing", "ped_sign",
                                                       "stop_sign", "traffic_light"))
                             for f in tree.iter("frame")))) or [()] * 5
        columns[4] = [as_bytes(value) for value in columns[4]]
        road = tree.findtext("road_type") or ""
    ids = np.array(list(map(int, columns[0])), dtype=np.int64)
    out = {"road_type": road}
    for j, key in enumerate(("ped_crossing", "ped_sign", "stop_sign"), start=1):
        out[key] = by_frame(ids, list(map(int, columns[j])))
    out["traffic_light"] = by_frame(ids, codes(columns[4], TRAFFIC_LIGHT, "traffic_light"))
    return out


def read_vehicle(data, tree=None):
    """Per-video array of the ego-vehicle action indexed by frame id."""
    if tree is None:
        check_closed(data, b"vehicle_info")
        rows = _FRAME_VEHICLE.findall(data)
        if len(rows) != data.count(b"<frame "):
            raise Fallback
        actions, ids = zip(*rows) if rows else ((), ())
    else:
        rows = [(as_bytes(f.get("action")), f.get("id")) for f in tree.iter("frame")]
        actions, ids = zip(*rows) if rows else ((), ())
    ids = np.array(list(map(int, ids)), dtype=np.int64)
    return by_frame(ids, codes(actions, VEHICLE, "vehicle action"))


#: The reader of each annotation folder.
READERS = {"annotations": read_annotations, "annotations_appearance": read_appearance,
           "annotations_attributes": read_attributes, "annotations_traffic": read_traffic,
           "annotations_vehicle": read_vehicle}
