"""Tests of the JAAD loader against an independent count of the annotations."""

import collections
import copy
import io
import lzma
import os
import shutil
import subprocess
import sys
import tarfile
import threading
import time
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from joblib import parallel_config

from vrufeat.datasets import fetch_jaad, load_jaad, load_sample
from vrufeat.datasets import _archive, _jaad, _jaad_join, _jaad_xml, _parallel, _xml
from vrufeat.datasets._sample import SAMPLE_PATH

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def sample_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("sample")
    with tarfile.open(SAMPLE_PATH) as archive:
        archive.extractall(out, filter="data")
    return out / "JAAD"


def _beh_frames(tracks):
    return [t for t in tracks if t.ped_id.endswith("b")]


def test_counts_match_the_annotations(jaad_all):
    assert len(jaad_all.videos) == 346
    assert len(jaad_all.video_ids) == 337
    assert sum(v["n_frames"] for v in jaad_all.videos.values()) == 82032
    keys = jaad_all.ped_keys
    assert sum(k[1].endswith("b") for k in keys) == 686
    assert sum(not k[1].endswith("b") for k in keys) == 2017
    assert not any(k[1].endswith("p") for k in keys)  # the 83 groups are dropped
    beh = _beh_frames(jaad_all)

    def count(tracks, label):
        return collections.Counter(np.concatenate([t.labels[label] for t in tracks]).tolist())

    assert count(beh, "gait") == {1: 113284, 0: 19416}
    assert count(beh, "attention") == {1: 23762, 0: 108938}
    assert count(beh, "crossing") == {1: 75047, 0: 57653}
    orientation = count(jaad_all, "orientation")
    # 101 frames are flagged both front and right, 75 have no pose flag: both -1.
    assert orientation[-1] == 176
    assert orientation[0] + 101 == 99012
    assert orientation[3] + 101 == 83261
    assert (orientation[1], orientation[2]) == (109416, 86980)
    assert count(jaad_all, "distraction")[1] == 16313


@pytest.mark.parametrize("split, n_videos, n_beh, n_other", [
    ("train", 177, 324, 1031), ("val", 29, 48, 154), ("test", 117, 276, 747)])
def test_default_split_counts(jaad_path, split, n_videos, n_beh, n_other):
    tracks = load_jaad(jaad_path, split=split)
    keys = tracks.ped_keys
    assert len(tracks.videos) == n_videos
    assert sum(k[1].endswith("b") for k in keys) == n_beh
    assert sum(not k[1].endswith("b") for k in keys) == n_other
    beh = load_jaad(jaad_path, subset="beh", split=split)
    assert len(beh.ped_keys) == n_beh


def test_gaps_are_split_or_interpolated(jaad_path, jaad_all):
    pieces = collections.Counter(t.key for t in jaad_all)
    assert sum(n > 1 for n in pieces.values()) == 19
    assert len(jaad_all) == 2703 + 19
    for track in jaad_all:
        assert np.all(np.diff(track.frames) == 1)
    filled = load_jaad(jaad_path, gaps="interpolate")
    assert len(filled) == 2703
    track = next(t for t in filled if t.key == ("video_0054", "0_54_235"))
    assert track.frames[0] == 0 and track.frames[-1] == 359 and len(track) == 360
    gap = (track.frames > 31) & (track.frames < 253)
    assert np.all(track.labels["occlusion"][gap] == -1)
    box = track.box[gap]
    # linear between the last box before and the first box after the gap
    assert np.allclose(np.diff(box, 2, axis=0), 0, atol=1e-3)


def _independent_join(folder, video):
    """Labels of every track of ``video``, joined with ElementTree by old_id."""
    ann = ET.parse(folder / "annotations" / f"{video}.xml").getroot()
    app = ET.parse(folder / "annotations_appearance" / f"{video}_appearance.xml").getroot()
    flags = {}
    for track in app.iter("track"):
        for box in track.iter("box"):
            flags[(track.get("old_id"), int(box.get("frame")))] = box
    out = {}
    for track in ann.iter("track"):
        if track.get("label") == "people":
            continue
        boxes = list(track.iter("box"))
        pid = boxes[0].find("attribute[@name='id']").text
        old = boxes[0].find("attribute[@name='old_id']").text
        rows = []
        for box in boxes:
            f = flags[(old, int(box.get("frame")))]
            pose = [f.get(k) == "1" for k in ("pose_front", "pose_back", "pose_left",
                                               "pose_right")]
            rows.append((int(box.get("frame")), pose.index(True) if sum(pose) == 1 else -1,
                         int(f.get("phone"))))
        out[pid] = rows
    return out


def test_appearance_lands_on_the_pedestrian_it_describes(sample_folder):
    tracks = load_jaad(sample_folder, cache=False)
    checked = 0
    for video in tracks.video_ids:
        expected = _independent_join(sample_folder, video)
        got = collections.defaultdict(list)
        for t in tracks.select_videos([video]):
            got[t.ped_id].extend(zip(t.frames.tolist(), t.labels["orientation"].tolist(),
                                     t.labels["distraction"].tolist()))
        assert dict(got) == expected
        checked += len(expected)
    assert checked > 150


def test_attributes_and_context(jaad_all):
    track = next(t for t in jaad_all if t.key == ("video_0001", "0_1_3b"))
    assert track.attributes["decision_point"] == 363
    assert track.attributes["crossing"] == -1
    assert track.attributes["motion_direction"] == "LONG"
    others = [t for t in jaad_all if not t.ped_id.endswith("b")]
    assert all(t.attributes == {} for t in others)
    assert all(np.all(t.labels["gait"] == -1) for t in others)
    context = np.concatenate([t.context["vehicle"] for t in jaad_all])
    assert set(np.unique(context)) <= {0, 1, 2, 3, 4}
    light = np.concatenate([t.context["traffic_light"] for t in jaad_all])
    assert set(np.unique(light)) == {0, 1, 2}
    small = [t for t in jaad_all if t.video_id == "video_0061"]
    assert small and all(t.image_size == (1280, 720) for t in small)


def test_folder_and_archive_agree(sample_folder):
    assert load_jaad(sample_folder, cache=False) == load_sample(cache=False)
    assert load_jaad(sample_folder.parent, cache=False) == load_sample(cache=False)


def test_fast_reader_agrees_with_elementtree(sample_folder):
    for kind, reader in _jaad_xml.READERS.items():
        for file in sorted((sample_folder / kind).glob("*.xml"))[:6]:
            data = file.read_bytes()
            fast = reader(data)
            slow = reader(data, tree=ET.fromstring(data))
            assert _plain(fast) == _plain(slow), file


def _plain(obj):
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return str(obj.dtype), obj.tolist()
    return obj


def _tree_only(reader, name, data):
    """:func:`_xml.read_with_fallback` that always takes the ElementTree path."""
    return reader(data, tree=ET.fromstring(data))


def test_fast_path_gives_the_tracks_of_elementtree(sample_folder, monkeypatch):
    fast = load_jaad(sample_folder, cache=False, n_jobs=1)
    monkeypatch.setattr(_jaad, "read_with_fallback", _tree_only)
    assert load_jaad(sample_folder, cache=False, n_jobs=1) == fast


def test_fast_readers_agree_with_elementtree_on_the_full_archive(jaad_path):
    checked = collections.Counter()
    for name, data in _archive.AnnotationFiles(jaad_path, _jaad.KINDS, "JAAD").files():
        kind = name.split("/")[0]
        if name.endswith(".xml") and int(name.split("_")[-1 if kind == "annotations"
                                                        else -2][:4]) % 25 == 0:
            fast = _xml.read_with_fallback(_jaad_xml.READERS[kind], name, data)
            assert _plain(fast) == _plain(_tree_only(_jaad_xml.READERS[kind], name, data)), name
            checked[kind] += 1
    assert len(checked) == 5 and min(checked.values()) >= 10


def test_reordered_xml_falls_back_to_elementtree(tmp_path, sample_folder):
    folder = tmp_path / "JAAD"
    shutil.copytree(sample_folder, folder)
    file = folder / "annotations" / "video_0001.xml"
    text = file.read_text()
    # Same XML with another attribute order: the fast reader must not misread it.
    file.write_text(text.replace('keyframe="1" occluded="0"', 'occluded="0" keyframe="1"'))
    assert load_jaad(folder, cache=False) == load_jaad(sample_folder, cache=False)


def test_cache_is_keyed_on_content(tmp_path, sample_folder, monkeypatch):
    monkeypatch.setenv("VRUFEAT_CACHE", str(tmp_path / "cache"))
    folder = tmp_path / "JAAD"
    shutil.copytree(sample_folder, folder)
    first = load_jaad(folder)
    entries = lambda: sorted((tmp_path / "cache").rglob("output.pkl"))  # noqa: E731
    assert len(entries()) == 1
    moved = tmp_path / "moved" / "JAAD"
    shutil.copytree(folder, moved)
    assert load_jaad(moved) == first
    assert len(entries()) == 1  # same content, same entry
    file = folder / "annotations" / "video_0001.xml"
    file.write_text(file.read_text().replace('xtl="465.0"', 'xtl="466.0"', 1))
    changed = load_jaad(folder)
    assert changed != first
    assert len(entries()) == 2
    for entry in entries():
        entry.write_bytes(b"junk")
    assert load_jaad(folder) == changed  # a damaged entry is rebuilt (joblib logs it)
    assert load_jaad(folder) == changed


def test_missing_path_names_it(tmp_path):
    with pytest.raises(FileNotFoundError, match="nowhere"):
        load_jaad(tmp_path / "nowhere")
    with pytest.raises(FileNotFoundError, match="annotations"):
        load_jaad(tmp_path)


@pytest.mark.parametrize("damage", ["truncate", "garbage", "bad_number", "bad_label"])
def test_malformed_xml_names_the_file(tmp_path, sample_folder, damage):
    folder = tmp_path / "JAAD"
    shutil.copytree(sample_folder, folder)
    file = folder / "annotations" / "video_0003.xml"
    text = file.read_text()
    text = {"truncate": text[:len(text) // 2],
            "garbage": text.replace("<box ", "<box <", 1),
            "bad_number": text.replace('xtl="', 'xtl="x', 1),
            "bad_label": text.replace(">walking<", ">flying<", 1)}[damage]
    file.write_text(text)
    with pytest.raises(ValueError, match="video_0003"):
        load_jaad(folder, cache=False)


def test_zip_archive(tmp_path, sample_folder):
    archive = tmp_path / "jaad.zip"
    with zipfile.ZipFile(archive, "w") as out:
        for file in sorted(sample_folder.rglob("*")):
            if file.is_file():
                out.writestr(file.relative_to(sample_folder.parent).as_posix(),
                             file.read_bytes())
    assert load_jaad(archive, cache=False) == load_sample(cache=False)


def test_corrupt_archive(tmp_path):
    data = SAMPLE_PATH.read_bytes()
    broken = tmp_path / "broken.tar.xz"
    broken.write_bytes(data[:len(data) // 2])
    with pytest.raises(ValueError, match="broken"):
        load_jaad(broken, cache=False)
    plain = tmp_path / "plain.tar"
    plain.write_bytes(lzma.decompress(data))
    assert load_jaad(plain, cache=False) == load_sample(cache=False)


@pytest.mark.parametrize("kwargs, valid", [
    ({"subset": "cyclists"}, "beh"), ({"split": "dev"}, "test"),
    ({"split": "train", "split_type": "nope"}, "default"), ({"gaps": "drop"}, "split")])
def test_unknown_options_list_the_valid_ones(kwargs, valid):
    with pytest.raises(ValueError, match=valid):
        load_sample(**kwargs)


def test_sample_content():
    train, test = load_sample(split="train"), load_sample(split="test")
    assert len(train.videos) == 16 and len(test.videos) == 10
    assert not set(train.video_ids) & set(test.video_ids)
    beh = load_sample(subset="beh")
    crossing = {t.attributes["crossing"] for t in beh}
    assert {0, 1} <= crossing
    names = tarfile.open(SAMPLE_PATH).getnames()
    assert "JAAD/LICENSE" in names


def test_fetch_jaad_local_copy(tmp_path, monkeypatch):
    (tmp_path / "JAAD").mkdir()
    assert fetch_jaad(tmp_path) == tmp_path / "JAAD"
    monkeypatch.setenv("VRUFEAT_DATA", str(tmp_path))
    assert fetch_jaad() == tmp_path / "JAAD"


def test_fetch_jaad_offline(tmp_path, monkeypatch):
    import urllib.request

    def offline(*args, **kwargs):
        raise urllib.error.URLError("network is unreachable")

    monkeypatch.setattr(urllib.request, "urlopen", offline)
    with pytest.raises(OSError, match="VRUFEAT_DATA"):
        fetch_jaad(tmp_path / "empty")


def test_input_archive_is_streamed_not_extracted(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    load_sample(cache=False)
    assert list(tmp_path.iterdir()) == []


def test_loading_without_xz_program(monkeypatch):
    monkeypatch.setattr(_archive.shutil, "which", lambda name: None)
    assert load_sample(cache=False) == load_jaad(SAMPLE_PATH, cache=False)


def test_groups_never_loaded():
    raw = io.BytesIO(SAMPLE_PATH.read_bytes())
    with tarfile.open(fileobj=raw) as archive:
        text = b"".join(archive.extractfile(m).read() for m in archive
                        if m.name.startswith("JAAD/annotations/"))
    assert b'label="people"' in text
    assert not any(t.ped_id.endswith("p") for t in load_sample())


def test_parallel_parsing_gives_the_same_tracks(sample_folder):
    one = load_jaad(sample_folder, cache=False, n_jobs=1)
    assert load_jaad(sample_folder, cache=False, n_jobs=None) == one
    assert load_jaad(sample_folder, cache=False, n_jobs=2) == one
    with parallel_config(backend="threading", n_jobs=2):
        assert load_jaad(sample_folder, cache=False) == one
    with pytest.raises(ValueError, match="n_jobs"):
        load_jaad(sample_folder, n_jobs=0)


@pytest.mark.parametrize("busy, cores, forks", [(0, 2, True), (2, 2, False), (0, 1, False)])
def test_default_n_jobs_forks_only_onto_idle_cores(monkeypatch, busy, cores, forks):
    forked = []
    monkeypatch.setattr(_parallel, "busy_elsewhere", lambda: busy)
    monkeypatch.setattr(_parallel, "cpu_count", lambda: cores)
    monkeypatch.setattr(_parallel, "_forked", lambda *args: forked.append(args) or iter(()))
    out = list(_parallel.parallel_map(divmod, [("a", (7, 2))]))
    assert bool(forked) == forks
    assert out == ([] if forks else [("a", (3, 1))])
    with parallel_config(n_jobs=1):  # a context's n_jobs, as in scikit-learn
        forked.clear()
        assert list(_parallel.parallel_map(divmod, [("a", (7, 2))])) == [("a", (3, 1))]
        assert not forked


@pytest.mark.skipif(not Path("/proc/loadavg").exists(), reason="reads Linux's /proc")
def test_busy_elsewhere_counts_a_busy_process_not_this_ones_threads():
    spinning = threading.Event()

    def spin():  # a busy thread of this process, which busy_elsewhere subtracts
        while not spinning.is_set():
            pass

    thread = threading.Thread(target=spin)
    thread.start()
    try:
        time.sleep(0.05)
        assert _parallel._running_threads() >= 2
    finally:
        spinning.set()
        thread.join()
    child = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.3)
        assert _parallel.busy_elsewhere() >= 1
    finally:
        child.kill()
        child.wait()


def test_busy_elsewhere_falls_back_on_the_load_average(monkeypatch):
    def no_proc():
        raise OSError("no /proc")

    monkeypatch.setattr(_parallel, "_runnable", no_proc)
    monkeypatch.setattr(_parallel.os, "getloadavg", lambda: (1.5, 1.0, 1.0))
    assert _parallel.busy_elsewhere() == 1.5
    assert _parallel.idle_cores() == max(1, _parallel.cpu_count() - 2)


def test_names_list_a_folder_and_a_zip_without_reading_them(tmp_path, sample_folder):
    folder = _archive.AnnotationFiles(sample_folder, _jaad.KINDS, "JAAD")
    names = [name for name, _ in folder.files()]
    assert folder.names() == names and len(names) > 5
    archive = tmp_path / "jaad.zip"
    with zipfile.ZipFile(archive, "w") as z:
        for name in names:
            z.write(sample_folder / name, f"JAAD/{name}")
    assert _archive.AnnotationFiles(archive, _jaad.KINDS, "JAAD").names() == names
    assert _archive.AnnotationFiles(SAMPLE_PATH, _jaad.KINDS, "JAAD").names() is None


def test_join_takes_the_files_in_any_order(sample_folder):
    parsed = []
    for name, data in _archive.AnnotationFiles(sample_folder, _jaad.KINDS, "JAAD").files():
        kind, _, rest = name.partition("/")
        parsed.append((kind, rest[:10], _xml.read_with_fallback(_jaad_xml.READERS[kind],
                                                               name, data)))
    results = []
    for order in (parsed, parsed[::-1]):
        join = _jaad_join.Join()
        for kind, video, result in order:
            join.add(kind, video, copy.deepcopy(result))
        results.append(join.result({}))
    assert [r["ped_id"] for r in results[0]["tracks"]] == [
        r["ped_id"] for r in results[1]["tracks"]]
    for a, b in zip(results[0]["tracks"], results[1]["tracks"]):
        assert a["attributes"] == b["attributes"]
        for group in ("labels", "context"):
            assert all(np.array_equal(a[group][k], b[group][k]) for k in a[group]
                       if a[group][k] is not None)
    assert any(r["labels"]["orientation"] is not None for r in results[1]["tracks"])


def test_malformed_small_file_names_it(tmp_path, sample_folder):
    folder = tmp_path / "JAAD"
    shutil.copytree(sample_folder, folder)
    file = folder / "annotations_attributes" / "video_0003_attributes.xml"
    file.write_bytes(file.read_bytes()[:-20])
    with pytest.raises(ValueError, match="video_0003_attributes"):
        load_jaad(folder, cache=False)


@pytest.mark.slow
def test_missing_archive_fails_in_ci(tmp_path):
    env = dict(os.environ, CI="true", VRUFEAT_JAAD=str(tmp_path / "missing.tar.xz"),
               PYTHONPATH=str(ROOT))
    test = "tests/test_jaad.py::test_attributes_and_context"
    run = subprocess.run([sys.executable, "-m", "pytest", test, "-q", "-p", "no:randomly"],
                         cwd=ROOT, env=env, capture_output=True, text=True)
    assert run.returncode == 1 and "1 error" in run.stdout, run.stdout
    assert "CI=true" in run.stdout
