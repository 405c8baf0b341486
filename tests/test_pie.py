"""load_pie on small annotation sets written in the official PIE format, field by field."""

import zipfile

import joblib
import numpy as np
import pytest

from _pie_files import (OBD_MISSING, PEDESTRIANS, VIDEOS, box_at, obd_at, value_at,
                        write_pie)
from vrufeat.datasets import EGO, load_pie
from vrufeat.datasets import _parallel, _pie
from vrufeat.windows import SlidingWindow

ACTION = {"standing": 0, "walking": 1}
LOOK = {"not-looking": 0, "looking": 1}
CROSS = {"not-crossing": 0, "crossing": 1, "crossing-irrelevant": 2}
GESTURE = {"__undefined__": 0, "hand_ack": 1, "nod": 4}
OCCLUSION = {"none": 0, "part": 1, "full": 2}


@pytest.fixture(scope="module")
def pie_root(tmp_path_factory):
    return write_pie(tmp_path_factory.mktemp("pie"))


@pytest.fixture(scope="module")
def tracks(pie_root):
    return load_pie(pie_root, cache=False)


def _pieces(ped):
    """Contiguous frame runs of a pedestrian: its boxes minus the ``outside`` ones."""
    frames = [f for f in range(ped["first"], ped["last"] + 1)
              if not (ped["outside"] and ped["outside"][0] <= f <= ped["outside"][1])]
    runs, start = [], 0
    for i in range(1, len(frames) + 1):
        if i == len(frames) or frames[i] != frames[i - 1] + 1:
            runs.append(frames[start:i])
            start = i
    return runs


def test_tracks_are_the_pedestrians_split_at_outside_frames(tracks):
    expected = sorted((f"{p['set_id']}/{p['video']}", p["id"], run[0], run[-1])
                      for p in PEDESTRIANS for run in _pieces(p))
    got = sorted((t.video_id, t.ped_id, t.frames[0], t.frames[-1]) for t in tracks)
    assert got == expected
    assert ("set01/video_0001", "1_1_2", 0, 59) in got and ("set01/video_0001", "1_1_2",
                                                            65, 129) in got
    assert sorted(tracks.videos) == sorted(f"{s}/{v}" for s, v in VIDEOS)
    info = tracks.videos["set03/video_0001"]
    assert info == {"set_id": "set03", "video": "video_0001", "n_frames": 150,
                    "image_size": (1920, 1080), "fps": 30.0}


def test_boxes_labels_and_attributes_field_by_field(tracks):
    for i, ped in enumerate(PEDESTRIANS):
        mine = [t for t in tracks if t.ped_id == ped["id"]]
        for t in mine:
            np.testing.assert_allclose(t.box, [box_at(i, f) for f in t.frames], atol=0.006)
            assert t.image_size == (1920, 1080)
            for label, source, table in [("gait", "action", ACTION),
                                         ("attention", "look", LOOK),
                                         ("crossing", "cross", CROSS),
                                         ("gesture", "gesture", GESTURE),
                                         ("occlusion", "occlusion", OCCLUSION)]:
                expected = [table[value_at(ped[source], f)] for f in t.frames]
                assert t.labels[label].tolist() == expected, (ped["id"], label)
            assert (t.labels["orientation"] == -1).all()
            assert (t.labels["distraction"] == -1).all()
            a = ped["attributes"]
            expected = {k: v for k, v in a.items()}
            for k in ("crossing", "crossing_point", "critical_point", "exp_start_point",
                      "num_lanes", "group_size"):
                expected[k] = int(a[k])
            expected["intention_prob"] = float(a["intention_prob"])
            assert t.attributes == expected
    t = next(t for t in tracks if t.ped_id == "1_1_1")
    assert t.labels["crossing"][t.frames == 150].item() == 1
    assert t.labels["gesture"][t.frames == 125].item() == 4
    irrelevant = next(t for t in tracks if t.ped_id == "1_1_2" and t.frames[0] == 65)
    assert irrelevant.labels["crossing"][irrelevant.frames == 105].item() == 2
    assert irrelevant.attributes["crossing"] == -1


def test_traffic_objects_become_per_frame_context(tracks):
    t = next(t for t in tracks if t.ped_id == "1_1_1")  # frames 10..209
    f = t.frames
    c = t.context
    np.testing.assert_array_equal(c["ped_crossing"], (f <= 99).astype(int))
    np.testing.assert_array_equal(c["ped_sign"], ((f >= 50) & (f <= 149)).astype(int))
    np.testing.assert_array_equal(c["stop_sign"], (f >= 200).astype(int))  # bus_stop ignored
    # the largest regular light: red, then green; the small yellow one once it is alone;
    # the pedestrian light is not the traffic light.
    light = np.where(f <= 99, 1, np.where(f <= 199, 2, 3))
    np.testing.assert_array_equal(c["traffic_light"], light)
    assert (c["vehicle"] == -1).all()
    other = next(t for t in tracks if t.ped_id == "1_2_1")
    for name in ("ped_crossing", "ped_sign", "stop_sign", "traffic_light"):
        assert (other.context[name] == 0).all()


def test_obd_is_continuous_ego_state(tracks):
    t = next(t for t in tracks if t.ped_id == "1_1_2" and t.frames[0] == 0)
    assert set(t.ego) == set(EGO) and all(v.dtype == np.float32 for v in t.ego.values())
    fields = {"speed": "OBD_speed", "gps_speed": "GPS_speed", "heading": "heading_angle",
              "acc_x": "accX", "acc_y": "accY", "acc_z": "accZ"}
    for column, field in fields.items():
        expected = [np.nan if f in OBD_MISSING else obd_at(f)[field] for f in t.frames]
        np.testing.assert_allclose(t.ego[column], expected, rtol=1e-6)
    assert np.isnan(t.ego["speed"][5:10]).all() and t.ego["speed"][10] == pytest.approx(1.0)


def test_split_is_by_set(pie_root):
    sets = {split: {t.video_id.split("/")[0] for t in load_pie(pie_root, split=split)}
            for split in ("train", "val", "test")}
    assert sets == {"train": {"set01"}, "val": {"set05"}, "test": {"set03"}}
    assert set(load_pie(pie_root, split="train").videos) == {"set01/video_0001",
                                                              "set01/video_0002"}


def test_zip_files_as_distributed_give_the_same_tracks(tmp_path, tracks):
    root = write_pie(tmp_path, zipped=True)
    assert sorted(p.name for p in root.iterdir()) == [
        "annotations.zip", "annotations_attributes.zip", "annotations_vehicle.zip"]
    assert load_pie(root, cache=False) == tracks


def test_cache_and_parallel_parsing_give_the_same_tracks(pie_root, tracks, monkeypatch,
                                                         tmp_path):
    monkeypatch.setenv("VRUFEAT_CACHE", str(tmp_path))
    with joblib.parallel_config(backend="threading"):  # the joblib path, without process start-up
        first = load_pie(pie_root, n_jobs=2)
    assert first == tracks and len(list(tmp_path.rglob("output.pkl"))) == 1
    monkeypatch.setattr(_pie, "_parse", lambda *args: pytest.fail("parsed a cached copy"))
    assert load_pie(pie_root) == tracks


@pytest.mark.parametrize("zipped", [False, True])
def test_a_few_videos_parse_in_this_process_by_default(tmp_path, monkeypatch, zipped):
    root = write_pie(tmp_path, zipped=zipped)
    assert _pie._Source(root).n_videos() == len(VIDEOS)
    forked = []
    monkeypatch.setattr(_parallel, "idle_cores", lambda: 2)
    monkeypatch.setattr(_parallel, "_forked", lambda func, tasks, n_jobs: forked.append(
        n_jobs) or ((key, func(*args)) for key, args in tasks))
    one = load_pie(root, cache=False)
    assert not forked
    assert load_pie(root, cache=False, n_jobs=2) == one and forked == [2]  # asked for


def test_gaps_interpolate_fills_outside_frames(pie_root):
    t = next(t for t in load_pie(pie_root, gaps="interpolate", cache=False)
             if t.ped_id == "1_1_2")
    assert t.frames.tolist() == list(range(130))
    gap = (t.frames >= 60) & (t.frames <= 64)
    assert (t.labels["gait"][gap] == -1).all() and np.isnan(t.ego["speed"][gap]).all()
    np.testing.assert_allclose(t.box[gap], [box_at(1, f) for f in range(60, 65)], atol=0.01)


def test_trajectory_preset_window_counts(tracks):
    # 15 + 45 frames, stride 7, pieces of at least 61 frames: floor((L - 60) / 7) + 1 each.
    lengths = [len(run) for p in PEDESTRIANS for run in _pieces(p)]
    expected = sum((n - 60) // 7 + 1 for n in lengths if n >= 61)
    ws = SlidingWindow.trajectory_benchmark("pie").transform(tracks)
    assert len(ws) == expected == 48
    assert ws.X["ego"].shape == (48, 15, len(EGO)) and ws.y["trajectory"].shape[1:] == (45, 4)
    first = np.flatnonzero((ws.meta["ped_id"] == "1_1_1"))[0]
    assert ws.meta["t"][first] == 10 + 14
    np.testing.assert_allclose(ws.X["ego"][first, :, 0], [0.1 * f for f in range(10, 25)],
                               rtol=1e-6)


def test_crossing_preset_window_counts(tracks):
    # One window per 6 frames whose last observed frame lies 30..60 before the crossing
    # point, on pieces holding that point with at least 76 frames up to it.
    expected, labels = 0, {}
    for p in PEDESTRIANS:
        point = int(p["attributes"]["crossing_point"])
        for run in _pieces(p):
            if point in run and run.index(point) + 1 >= 76:
                ends = [e for e in range(point - 60, point - 29, 6) if e - 15 >= run[0]]
                expected += len(ends)
                labels[p["id"]] = int(int(p["attributes"]["crossing"]) > 0)
    ws = SlidingWindow.crossing_benchmark(dataset="pie").transform(tracks)
    assert len(ws) == expected == 18
    got = {pid: int(ws.y["crossing"][ws.meta["ped_id"] == pid][0])
           for pid in set(ws.meta["ped_id"])}
    assert got == labels == {"1_1_1": 1, "1_2_1": 0, "3_1_1": 1}
    t = ws.meta["t"][ws.meta["ped_id"] == "1_1_1"]
    assert t.tolist() == [90, 96, 102, 108, 114, 120]
    assert SlidingWindow.crossing_benchmark().stride == 3


def test_pie_attributes_are_coded_as_context(tracks):
    ws = SlidingWindow.crossing_benchmark(attributes=("intersection", "signalized"),
                                          dataset="pie").transform(tracks)
    cols = {pid: tuple(ws.X["context"][ws.meta["ped_id"] == pid][0, 0, -2:])
            for pid in ("1_1_1", "1_2_1", "3_1_1")}
    assert cols == {"1_1_1": (0, 0), "1_2_1": (1, 2), "3_1_1": (2, 3)}


def test_bad_input_names_the_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="PIE annotations not found"):
        load_pie(tmp_path / "nowhere")
    root = write_pie(tmp_path / "a")
    with pytest.raises(ValueError, match="split must be"):
        load_pie(root, split="all")
    with pytest.raises(ValueError, match="gaps must be"):
        load_pie(root, gaps="drop")
    obd = root / "annotations_vehicle" / "set03" / "video_0001_obd.xml"
    obd.unlink()
    with pytest.raises(FileNotFoundError, match="video_0001_obd.xml"):
        load_pie(root, cache=False)
    root = write_pie(tmp_path / "b")
    annt = root / "annotations" / "set05" / "video_0001_annt.xml"
    annt.write_text(annt.read_text()[:5000])
    with pytest.raises(ValueError, match=r"malformed PIE file .*set05/video_0001_annt.xml"):
        load_pie(root, cache=False)
    root = write_pie(tmp_path / "c")
    annt = root / "annotations" / "set03" / "video_0001_annt.xml"
    annt.write_text(annt.read_text().replace(">walking<", ">running<", 1))
    with pytest.raises(ValueError, match="set03/video_0001_annt.xml.*'running'"):
        load_pie(root, cache=False)
    att = root / "annotations_attributes" / "set03" / "video_0001_attributes.xml"
    annt.write_text(annt.read_text().replace(">running<", ">walking<"))
    att.write_text(att.read_text().replace('num_lanes="2"', 'num_lanes="two"'))
    with pytest.raises(ValueError, match="video_0001_attributes.xml.*num_lanes"):
        load_pie(root, cache=False)
    root = write_pie(tmp_path / "d", zipped=True)
    (root / "annotations_vehicle.zip").write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(ValueError, match="annotations_vehicle.zip"):
        load_pie(root, cache=False)
    (root / "annotations_vehicle.zip").unlink()
    with pytest.raises(FileNotFoundError, match="annotations_vehicle"):
        load_pie(root, cache=False)


def test_zip_members_may_sit_under_a_top_folder(tmp_path, tracks):
    root = write_pie(tmp_path / "plain", zipped=True)
    nested = tmp_path / "nested"
    nested.mkdir()
    for archive in root.iterdir():
        with zipfile.ZipFile(archive) as src, \
                zipfile.ZipFile(nested / archive.name, "w") as dst:
            for name in src.namelist():
                dst.writestr(f"PIE-master/{name}", src.read(name))
    assert load_pie(nested, cache=False) == tracks


def test_one_archive_of_the_three_folders(tmp_path, tracks):
    folder = write_pie(tmp_path / "PIE")
    archive = tmp_path / "pie.zip"
    with zipfile.ZipFile(archive, "w") as dst:
        for file in sorted(folder.rglob("*.xml")):
            dst.write(file, f"PIE/{file.relative_to(folder).as_posix()}")
    assert load_pie(archive, cache=False) == tracks
    assert load_pie(tmp_path, cache=False) == tracks  # a folder holding PIE/



def test_fast_reader_reads_what_elementtree_reads(pie_root, tracks):
    for path in sorted(pie_root.glob("annotations/*/*_annt.xml")):
        data = path.read_bytes()
        fast, tree = _pie._fast_tracks(data), _pie._tree_tracks(data)
        assert fast[:2] == tree[:2] and len(fast[2]) == len(tree[2]) > 0
        for a, b in zip(fast[2], tree[2]):
            assert a["label"] == b["label"] and a["attrs"].keys() == b["attrs"].keys()
            np.testing.assert_array_equal(a["frames"], b["frames"])
            np.testing.assert_array_equal(a["box"], b["box"])
            for name in a["attrs"]:
                assert a["attrs"][name].tolist() == b["attrs"][name].tolist()
    # Another layout (attributes before the coordinates) falls back to ElementTree.
    path = pie_root / "annotations" / "set01" / "video_0002_annt.xml"
    moved = path.read_text().replace(' keyframe="1" occluded="0" outside="0"', "")
    with pytest.raises(_pie.Fallback):
        _pie._fast_tracks(moved.encode())
    original, fallback = (_pie._read_annotations(d)[2] for d in (path.read_bytes(),
                                                                  moved.encode()))
    assert original.keys() == fallback.keys() and original
    for ped_id, rec in original.items():
        for key, values in rec.items():
            np.testing.assert_array_equal(fallback[ped_id][key], values)
