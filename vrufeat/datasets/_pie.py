"""Read the official PIE annotations (folders or the distributed zip files) into a TrackSet."""

import functools
import hashlib
import io
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ._archive import AnnotationFiles
from ._cache import cached_parse
from ._parallel import parallel_map
from ._records import make_tracks
from ._track import EGO, TrackSet
from ._xml import Boxes, Fallback, box_run, check_closed, chunks, parse_xml

#: The three annotation kinds and the file name ending of each.
KINDS = {"annotations": "_annt.xml", "annotations_attributes": "_attributes.xml",
         "annotations_vehicle": "_obd.xml"}
_FILE = re.compile(r"^(annotations(?:_attributes|_vehicle)?)/(set\d+)/(video_\d+)"
                   r"(_annt|_attributes|_obd)\.xml$")
#: The standard split of PIE is by set (the authors' ``_get_image_set_ids``).
SPLIT_SETS = {"train": ("set01", "set02", "set04"), "val": ("set05", "set06"),
              "test": ("set03",)}
SPLITS = (None, "train", "val", "test")
GAPS = ("split", "interpolate")
#: Bumped whenever the parsed result changes, so that old cache entries are ignored.
CACHE_VERSION = 1

ACTION = {"standing": 0, "walking": 1}
LOOK = {"not-looking": 0, "looking": 1}
#: ``crossing-irrelevant`` (crossing the road, not the ego-vehicle's path) stays apart.
CROSS = {"not-crossing": 0, "crossing": 1, "crossing-irrelevant": 2}
GESTURE = {"__undefined__": 0, "hand_ack": 1, "hand_yield": 2, "hand_rightofway": 3,
           "nod": 4, "other": 5}
OCCLUSION = {"none": 0, "part": 1, "full": 2, "0": 0, "1": 1, "2": 2}
#: Traffic-light states, as ``Track.context["traffic_light"]`` codes them (yellow is PIE's).
LIGHT_STATE = {"__undefined__": 0, "red": 1, "green": 2, "yellow": 3}
PED_SIGNS = {"ped_blue", "ped_yellow", "ped_white", "ped_text"}
#: OBD attribute of ``<video>_obd.xml`` behind each ``Track.ego`` column.
OBD_FIELDS = {"speed": "OBD_speed", "gps_speed": "GPS_speed", "heading": "heading_angle",
              "acc_x": "accX", "acc_y": "accY", "acc_z": "accZ"}
INT_ATTRIBUTES = ("crossing", "crossing_point", "critical_point", "exp_start_point",
                  "num_lanes", "group_size")
FLOAT_ATTRIBUTES = ("intention_prob",)
_BEHAVIOUR = {"action": ("gait", ACTION), "look": ("attention", LOOK),
              "cross": ("crossing", CROSS), "gesture": ("gesture", GESTURE)}


def load_pie(path, split=None, cache=True, gaps="split", n_jobs=None):
    """Load the PIE annotations as a :class:`TrackSet`.

    Reads the official layout of the Pedestrian Intention Estimation data set
    (Rasouli et al., ICCV 2019): ``annotations/<set>/<video>_annt.xml``,
    ``annotations_attributes/<set>/<video>_attributes.xml`` and
    ``annotations_vehicle/<set>/<video>_obd.xml``, each kind from its folder
    or straight from the zip file the authors distribute
    (``annotations.zip``, ``annotations_attributes.zip``,
    ``annotations_vehicle.zip``).

    Every pedestrian becomes a :class:`Track` (boxes marked ``outside`` are
    left out, as the authors' interface does) with

    - ``labels``: ``occlusion`` (0 none, 1 partial, 2 full), ``gait`` from
      ``action``, ``attention`` from ``look``, ``crossing`` from ``cross``
      (0 not crossing, 1 crossing, **2** ``crossing-irrelevant``: crossing
      the road but not the ego-vehicle's path) and ``gesture`` (0 none,
      1 hand_ack, 2 hand_yield, 3 hand_rightofway, 4 nod, 5 other);
    - ``context`` (int8), from the traffic objects visible in each frame:
      ``ped_crossing`` (a crosswalk), ``ped_sign`` (a ``ped_*`` sign),
      ``stop_sign``, ``traffic_light`` (state of the largest visible
      ``regular`` light: 0 none, 1 red, 2 green, 3 yellow); ``vehicle`` is
      -1 (PIE has no categorical ego action);
    - ``ego`` (float32, ``EGO``): the vehicle's OBD speed, GPS speed
      (km/h), heading angle and accelerations ``accX/Y/Z`` per frame. They
      are continuous, so they do not go into the int8 ``context``; windows
      carry them as ``X["ego"]``;
    - ``attributes``: the pedestrian's attributes file entry (``crossing``
      1/0/-1, ``crossing_point``, ``critical_point``, ``exp_start_point``,
      ``intention_prob``, ``intersection``, ``signalized``, ``num_lanes``,
      ``traffic_direction``, ``age``, ``gender``, ...), numbers as int or
      float, categories as the file's strings.

    Parameters
    ----------
    path : str or path-like
        The PIE folder holding the three annotation folders or zip files
        (or a ``PIE/`` folder that does), or one zip or tar archive of the
        three folders.
    split : {None, "train", "val", "test"}, default=None
        Keep the videos of these sets: train set01, set02, set04; val set05,
        set06; test set03 (the authors' default split).
    cache : bool, default=True
        Keep the parsed annotations in ``$VRUFEAT_CACHE`` (default
        ``~/.cache/vrufeat``), keyed on a hash of the files' content.
    gaps : {"split", "interpolate"}, default="split"
        Tracks whose frames have gaps (boxes ``outside`` the image): one
        track per contiguous run, or interpolated boxes with ``-1`` labels
        and context and NaN ``ego`` in the gaps.
    n_jobs : int or None, default=None
        Processes parsing the videos, as in :func:`load_jaad`: None one per
        idle core (at most 4), and from folders or zip files at most one per
        4 videos (fewer parse faster in this process); -1 every core. Unused
        when the cache answers.

    Returns
    -------
    tracks : TrackSet
        Video ids are ``"<set>/<video>"`` (video names repeat across sets);
        ``tracks.videos`` gives ``set_id``, ``n_frames`` and ``image_size``.

    Raises
    ------
    FileNotFoundError
        If ``path`` or an annotation kind is missing, or a video lacks its
        attributes or OBD file (the message names the file).
    ValueError
        For an unknown ``split`` or ``gaps``, and for a malformed file (the
        message names the file).

    Examples
    --------
    One video of set01 with one pedestrian seen in two frames:

    >>> import pathlib, tempfile
    >>> from vrufeat.datasets import load_pie
    >>> root = pathlib.Path(tempfile.mkdtemp())
    >>> box = ('<box frame="{}" outside="0" xtl="10" ytl="20" xbr="50" ybr="120">'
    ...        '<attribute name="id">1_1_1</attribute><attribute name="action">walking'
    ...        '</attribute><attribute name="occlusion">none</attribute></box>')
    >>> files = {
    ...     "annotations/set01/video_0001_annt.xml":
    ...         '<annotations><meta><task><size>2</size><original_size><width>1920'
    ...         '</width><height>1080</height></original_size></task></meta><track '
    ...         f'label="pedestrian">{box.format(0)}{box.format(1)}</track></annotations>',
    ...     "annotations_attributes/set01/video_0001_attributes.xml":
    ...         '<ped_attributes><pedestrian id="1_1_1" crossing="0" crossing_point="1" '
    ...         'intention_prob="0.3" /></ped_attributes>',
    ...     "annotations_vehicle/set01/video_0001_obd.xml":
    ...         '<vehicle_info><frame id="0" OBD_speed="12.5" /><frame id="1" '
    ...         'OBD_speed="13.0" /></vehicle_info>'}
    >>> for name, text in files.items():
    ...     (root / name).parent.mkdir(parents=True)
    ...     _ = (root / name).write_text(text)
    >>> track = load_pie(root, split="train", cache=False)[0]
    >>> track.video_id, track.labels["gait"].tolist(), track.ego["speed"].tolist()
    ('set01/video_0001', [1, 1], [12.5, 13.0])
    """
    if split not in SPLITS:
        raise ValueError(f"split must be one of {list(SPLITS)}, got {split!r}")
    if gaps not in GAPS:
        raise ValueError(f"gaps must be one of {list(GAPS)}, got {gaps!r}")
    source = _Source(path)
    parse = functools.partial(_parse, source, n_jobs)
    data = cached_parse(parse, "pie", source.digest(), CACHE_VERSION) if cache else parse()
    return _track_set(data, split, gaps)


def _track_set(data, split, gaps):
    """The :class:`TrackSet` of the videos of ``split``'s sets (all for None) in ``data``."""
    videos = {v: dict(info, fps=30.0) for v, info in data["videos"].items()}  # all 30 fps
    if split is not None:
        keep = SPLIT_SETS[split]
        videos = {v: info for v, info in videos.items() if info["set_id"] in keep}
    tracks = []
    for rec in data["tracks"]:
        if rec["video_id"] in videos:
            tracks.extend(make_tracks(rec, videos[rec["video_id"]], gaps))
    return TrackSet(tracks, videos=videos)


# --------------------------------------------------------------------- input files

class _Source:
    """The PIE annotation files: per kind a folder or its zip file, or one archive of all."""

    def __init__(self, path):
        path = Path(path).expanduser()
        if not path.exists():
            raise FileNotFoundError(f"PIE annotations not found: {path}")
        self.path = path
        if path.is_file():
            self.parts = [AnnotationFiles(path, tuple(KINDS), "PIE", (".xml",))]
            return
        self.parts = []
        # The small attributes and OBD files first: see _parse.
        for kind in ("annotations_attributes", "annotations_vehicle", "annotations"):
            if (path / kind).is_dir() or (path / "PIE" / kind).is_dir():
                self.parts.append(AnnotationFiles(path, (kind,), "PIE", (".xml",)))
            elif (path / f"{kind}.zip").is_file():
                self.parts.append(AnnotationFiles(path / f"{kind}.zip", (kind,), "PIE",
                                                  (".xml",)))
            else:
                raise FileNotFoundError(f"no {kind}/ folder nor {kind}.zip in {path}")

    def digest(self):
        """Hash of the content of every annotation file (or archive)."""
        h = hashlib.blake2b(digest_size=16)
        for part in self.parts:
            h.update(part.digest().encode())
        return h.hexdigest()

    def n_videos(self):
        """The number of annotation files, where it is known before reading (folders and zip
        files); None for a tar archive."""
        count = 0
        for part in self.parts:
            names = part.names()
            if names is None:
                return None
            count += sum(1 for name in names
                         if (m := _FILE.match(name)) and m.group(1) == "annotations")
        return count

    def files(self):
        """Yield ``(kind, (set_id, video), name for messages, bytes)`` of every video file."""
        for part in self.parts:
            for relative, data in part.files():
                m = _FILE.match(relative)
                if m and KINDS[m.group(1)] == m.group(4) + ".xml":
                    name = str(part.root / relative) if part.root is not None \
                        else f"{part.path}:{relative}"
                    yield m.group(1), m.group(2, 3), name, data


# ------------------------------------------------------------------------ parsing

def _parse(source, n_jobs):
    """Each video parsed (in parallel) once its attributes and OBD files are read.

    The small attributes and OBD files are read first, so that the large
    annotation files stream through the workers without piling up in memory.
    """
    side = {"annotations_attributes": {}, "annotations_vehicle": {}}
    readers = {"annotations_attributes": _attributes, "annotations_vehicle": _obd}
    waiting = {}

    def tasks():
        for kind, key, name, data in source.files():
            if kind == "annotations":
                waiting[key] = (name, data)
            else:
                side[kind][key] = (name, _read_file(name, data, readers[kind]))
            for ready in [k for k in waiting if all(k in files for files in side.values())]:
                yield ready, (ready, *waiting.pop(ready), *(side[k][ready] for k in side))
        for key, (name, _) in sorted(waiting.items()):
            kind = next(k for k in side if key not in side[k])
            raise FileNotFoundError(f"{name} has no {kind} file: expected {kind}/{key[0]}/"
                                    f"{key[1]}{KINDS[kind]} in {source.path}")

    parsed = sorted((result for _, result in parallel_map(_parse_video, tasks(), n_jobs,
                                                          source.n_videos())),
                    key=lambda p: p["video_id"])
    if not parsed:
        raise FileNotFoundError(f"no annotations/<set>/video_*_annt.xml files in {source.path}")
    return {"videos": {p["video_id"]: p["info"] for p in parsed},
            "tracks": [rec for p in parsed for rec in p["tracks"]]}


def _parse_video(key, name, data, attributes, vehicle):
    """The track records and the description of one video from its annotation file
    and the parsed ``(file name, content)`` of its attributes and OBD files."""
    set_id, video = key
    video_id = f"{set_id}/{video}"
    try:
        n_frames, size, peds, context = _read_annotations(data)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"malformed PIE file {name}: {exc}") from None
    atts, ego = attributes[1], vehicle[1]
    tracks = []
    for ped_id, rec in peds.items():
        if ped_id not in atts:
            raise ValueError(f"pedestrian {ped_id} of {name} has no entry in {attributes[0]}")
        frames = rec.pop("frames")
        inside = (frames >= 0) & (frames < n_frames)
        if not inside.all():
            raise ValueError(f"malformed PIE file {name}: pedestrian {ped_id} has frames "
                             f"outside 0..{n_frames - 1}")
        tracks.append({
            "video_id": video_id, "ped_id": ped_id, "frames": frames, "box": rec.pop("box"),
            "labels": rec, "attributes": atts[ped_id],
            "context": {k: v[frames] for k, v in context.items()},
            "ego": {k: _at(v, frames) for k, v in ego.items()}})
    info = {"set_id": set_id, "video": video, "n_frames": n_frames, "image_size": size}
    return {"video_id": video_id, "info": info, "tracks": tracks}


def _read_annotations(data):
    """``n_frames, (width, height), pedestrians, context`` of an ``_annt.xml`` file.

    The regular expressions of :func:`_fast_tracks` read the CVAT layout the
    authors' files have; any other layout is parsed with ElementTree, one
    track at a time (each is dropped once read), so that a video's whole
    element tree never sits in memory.
    """
    try:
        n_frames, size, tracks = _fast_tracks(data)
    except Fallback:
        n_frames, size, tracks = _tree_tracks(data)
    context, light_area = _empty_context(n_frames)
    peds = {}
    for track in tracks:
        if track["label"] == "pedestrian":
            _add_pedestrian(peds, track)
        else:
            _add_traffic_object(context, light_area, track, n_frames)
    return n_frames, size, peds, context


_TASK = re.compile(rb"<task>.*?<size>\s*(\d+)\s*</size>.*?<original_size>\s*<width>\s*(\d+)"
                   rb"\s*</width>\s*<height>\s*(\d+)\s*</height>", re.S)
#: Possessive repeats (Python 3.11+) never give back what they matched. Each repeat below
#: stops at a quote, a ``<`` or a non-blank that must follow it, so no match needs one
#: back; on the scaled PIE files of ``benchmarks/bench_loading.py`` the boxes were
#: checked in 30-45% less time.
_ONCE = b"+" if sys.version_info >= (3, 11) else b""
#: The tag of a PIE box: integer frames, ``outside`` one digit (1: outside the image).
_PIE_BOX_TAG = (rb'<box frame="-?\d+%b" keyframe="\d+%b" occluded="\d+%b" outside="\d" '
                rb'xbr="[^"<]*%b" xtl="[^"<]*%b" ybr="[^"<]*%b" ytl="[^"<]*%b">') % ((_ONCE,) * 7)
_ATTRIBUTE_NAME = re.compile(rb'<attribute name="([^"]*)">')
_BLANKS = np.frombuffer(b" \t\n\r\f\v", dtype=np.uint8)


@functools.lru_cache(maxsize=None)
def _box_run(names):
    """:func:`~._xml.box_run` of the boxes of a PIE track, blanks between the elements."""
    return box_run(names, lambda name, first: rb'[^<"]*' + _ONCE, _PIE_BOX_TAG,
                   rb"\s*" + _ONCE)


def _fast_tracks(data):
    """``n_frames, size, tracks`` (see :func:`_columns`) by regular expressions, or
    :class:`Fallback` where the file departs from the CVAT layout they expect.

    Every box of a track must have the attributes of its first, in order; the
    numbers and texts of all the boxes of the file are read at once from the
    places of their quotes and tags (:class:`~._xml.Boxes`).
    """
    check_closed(data, b"annotations")
    bounds = chunks(data, b"<track ", b"</track>")
    head = _TASK.search(data, 0, bounds[0][0] if bounds else len(data))
    if head is None or b"&" in data:
        raise Fallback
    n_frames, width, height = map(int, head.groups())
    labels, names, spans = [], [], []
    for start, end in bounds:
        label = re.match(rb'[^>]*?label="([^"]*)"', data[start:data.find(b">", start)])
        first = data.find(b"<box ", start, end)
        if label is None or first < 0:
            raise Fallback
        names.append(tuple(_ATTRIBUTE_NAME.findall(data, first,
                                                   data.find(b"</box>", first, end))))
        if _box_run(names[-1]).fullmatch(data, first, end) is None:
            raise Fallback
        labels.append(label.group(1).decode())
        spans.append((first, end))
    if not spans:
        return n_frames, (width, height), []
    buf = np.frombuffer(data, dtype=np.uint8)
    boxes = Boxes(buf, np.array(spans), np.array([len(n) for n in names]))
    frames = boxes.numbers(("frame",))[:, 0].astype(np.int64)
    box = boxes.numbers(("xtl", "ytl", "xbr", "ybr"))
    outside = buf[boxes.field("outside")[0]] == ord("1")
    texts = {}  # (names, j) -> texts of attribute j of the boxes of tracks with those names
    for track_names in set(names):
        rows = np.flatnonzero(np.array([n == track_names for n in names])[boxes.of_box])
        for j, name in enumerate(track_names):
            texts[track_names, j] = _strings(buf, *boxes.text(rows, j, name))
    tracks, seen = [], {}
    for t, (label, track_names) in enumerate(zip(labels, names)):
        a, b = boxes.bounds[t], boxes.bounds[t + 1]
        done = seen.get(track_names, 0)
        seen[track_names] = done + b - a
        tracks.append(_columns(label, frames[a:b], outside[a:b], box[a:b],
                               {name.decode(): texts[track_names, j][done:done + b - a]
                                for j, name in enumerate(track_names)}))
    return n_frames, (width, height), tracks


def _strings(buf, start, end):
    """The UTF-8 texts ``buf[start:end]`` as an object array of str; a text with blanks
    at either end is a :class:`Fallback` (ElementTree's reader strips them)."""
    filled = end > start
    if np.isin(buf[start[filled]], _BLANKS).any() or np.isin(buf[end[filled] - 1],
                                                             _BLANKS).any():
        raise Fallback
    if not len(start):
        return np.empty(0, dtype=object)
    column = np.arange(max(int((end - start).max()), 1))
    inside = column < (end - start)[:, None]
    chars = np.where(inside, buf[np.where(inside, start[:, None] + column, 0)], 0)
    # Decoded once per run of equal texts: a box mostly repeats the one before.
    runs = np.flatnonzero(np.r_[True, np.any(chars[1:] != chars[:-1], axis=1)])
    texts = np.ascontiguousarray(chars[runs]).view(f"S{len(column)}").ravel()
    return np.repeat(np.array([text.decode() for text in texts], dtype=object),
                     np.diff(np.r_[runs, len(chars)]))


def _tree_tracks(data):
    """``n_frames, size, tracks`` (see :func:`_columns`) by ElementTree."""
    n_frames = size = None
    tracks = []
    try:
        for _, elem in ET.iterparse(io.BytesIO(data)):
            if elem.tag == "task":
                try:
                    n_frames = int(elem.findtext("size"))
                    size = (int(elem.findtext("original_size/width")),
                            int(elem.findtext("original_size/height")))
                except (TypeError, ValueError):
                    raise ValueError("no meta/task/size and original_size") from None
            elif elem.tag == "track":
                if n_frames is None:
                    raise ValueError("a track comes before meta/task")
                tracks.append(_tree_columns(elem))
                elem.clear()
    except ET.ParseError as exc:
        raise ValueError(f"not well-formed or truncated XML ({exc})") from None
    if n_frames is None:
        raise ValueError("no meta/task/size and original_size")
    return n_frames, size, tracks


def _tree_columns(track):
    """:func:`_columns` of a ``track`` element; ``None`` for attributes a box lacks."""
    boxes = list(track.iter("box"))
    attrs = [{a.get("name"): (a.text or "").strip() for a in box} for box in boxes]
    names = dict.fromkeys(name for a in attrs for name in a)
    return _columns(track.get("label"), [int(b.get("frame")) for b in boxes],
                    [b.get("outside", "0") == "1" for b in boxes],
                    [[float(b.get(k, "nan")) for k in ("xtl", "ytl", "xbr", "ybr")]
                     for b in boxes],
                    {name: [a.get(name) for a in attrs] for name in names})


def _columns(label, frames, outside, box, attrs):
    """One track as columns, its boxes marked ``outside`` left out, in frame order.

    ``label``; ``frames`` (n,) int64; ``box`` (n, 4) xtl, ytl, xbr, ybr;
    ``attrs`` name -> (n,) object array of the boxes' attribute texts.
    """
    frames = np.asarray(frames, dtype=np.int64)
    keep = np.flatnonzero(~np.asarray(outside, dtype=bool))
    keep = keep[np.argsort(frames[keep], kind="stable")]
    return {"label": label, "frames": frames[keep],
            "box": np.asarray(box, dtype=np.float64).reshape(-1, 4)[keep],
            "attrs": {k: np.array(v, dtype=object)[keep] for k, v in attrs.items()}}


def _read_file(name, data, reader):
    try:
        return reader(data)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"malformed PIE file {name}: {exc}") from None


def _codes(attrs, name, table, obj_id, missing):
    """int8 codes of attribute ``name`` of every box (``missing`` where absent)."""
    values = attrs.get(name)
    if values is None:
        values = np.full(len(next(iter(attrs.values()), ())), None, dtype=object)
    if missing is not None:
        table = {**table, None: missing}
    try:
        return np.fromiter(map(table.__getitem__, values), dtype=np.int8, count=len(values))
    except KeyError as exc:
        return _code(table, exc.args[0], name, obj_id)


def _code(table, value, what, obj_id):
    if value not in table:
        raise ValueError(f"{obj_id}: unknown {what} value {value!r}; known values are "
                         f"{list(table)}")
    return table[value]


def _add_pedestrian(peds, track):
    """Add ``ped_id -> {frames, box, occlusion, gait, attention, crossing, gesture}``."""
    attrs = track["attrs"]
    if len(track["frames"]):
        ids = attrs.get("id")
        ped_id = None if ids is None else ids[0]
        if not ped_id:
            raise ValueError("a pedestrian track has no id attribute")
        if np.isnan(track["box"]).any():
            raise ValueError(f"pedestrian {ped_id}: a box lacks a coordinate")
        rec = {"frames": track["frames"], "box": track["box"].astype(np.float32)}
        rec["occlusion"] = _codes(attrs, "occlusion", OCCLUSION, ped_id, missing=None)
        for source, (label, table) in _BEHAVIOUR.items():
            rec[label] = _codes(attrs, source, table, ped_id, missing=-1)
        if ped_id in peds:
            raise ValueError(f"pedestrian {ped_id} has two tracks")
        peds[ped_id] = rec


def _empty_context(n_frames):
    """Per-frame int8 ``CONTEXT`` of a video before its traffic objects are read, and
    the area of the traffic light each frame's ``traffic_light`` comes from."""
    context = {k: np.zeros(n_frames, dtype=np.int8)
               for k in ("ped_crossing", "ped_sign", "stop_sign", "traffic_light")}
    context["vehicle"] = np.full(n_frames, -1, dtype=np.int8)
    return context, np.zeros(n_frames)


def _add_traffic_object(context, light_area, track, n_frames):
    """Mark the frames where a crosswalk, sign or regular traffic light is visible."""
    label = track["label"]
    if label not in ("crosswalk", "sign", "traffic_light"):
        return
    inside = np.flatnonzero((track["frames"] >= 0) & (track["frames"] < n_frames))
    if not len(inside):
        return
    frames = track["frames"][inside]
    attrs = {k: v[inside] for k, v in track["attrs"].items()}
    kind = attrs["type"][0] if "type" in attrs else None
    if label == "crosswalk":
        context["ped_crossing"][frames] = 1
    elif label == "sign" and kind in PED_SIGNS:
        context["ped_sign"][frames] = 1
    elif label == "sign" and kind == "stop_sign":
        context["stop_sign"][frames] = 1
    elif label == "traffic_light" and kind == "regular":
        obj_id = attrs["id"][0] if "id" in attrs else None
        x1, y1, x2, y2 = track["box"][inside].T
        states = attrs.get("state", np.full(len(frames), None, dtype=object))
        for f, area, state in zip(frames, (x2 - x1) * (y2 - y1), states):
            if area > light_area[f]:
                light_area[f] = area
                context["traffic_light"][f] = _code(LIGHT_STATE, state or "__undefined__",
                                                    "traffic light state", obj_id)


def _attributes(data):
    """``ped_id -> attributes`` of an attributes file."""
    out = {}
    for ped in parse_xml(data).iter("pedestrian"):
        attrs = dict(ped.attrib)
        ped_id = attrs.pop("id", None)
        if not ped_id:
            raise ValueError("a pedestrian entry has no id")
        for key, kind in [(k, int) for k in INT_ATTRIBUTES] + \
                         [(k, float) for k in FLOAT_ATTRIBUTES]:
            if key in attrs:
                try:
                    attrs[key] = kind(attrs[key])
                except ValueError:
                    raise ValueError(f"attribute {key}={attrs[key]!r} of pedestrian {ped_id} "
                                     f"is not {'an integer' if kind is int else 'a number'}"
                                     ) from None
        out[ped_id] = attrs
    return out


def _obd(data):
    """Float32 columns of ``EGO`` indexed by frame id (NaN where a frame has no record)."""
    frames = list(parse_xml(data).iter("frame"))
    ids = [int(frame.get("id")) for frame in frames]
    if min(ids, default=0) < 0:
        raise ValueError(f"negative frame id {min(ids)}")
    n = max(ids, default=-1) + 1
    out = {k: np.full(n, np.nan, dtype=np.float32) for k in EGO}
    for f, frame in zip(ids, frames):
        for column, field in OBD_FIELDS.items():
            value = frame.get(field)
            if value is not None:
                try:
                    out[column][f] = float(value)
                except ValueError:
                    raise ValueError(f"frame {f}: {field}={value!r} is not a number") from None
    return out


def _at(column, frames):
    """``column[frames]``, NaN for frames beyond it."""
    out = np.full(len(frames), np.nan, dtype=np.float32)
    inside = frames < len(column)
    out[inside] = column[frames[inside]]
    return out
