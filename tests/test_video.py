"""Tests of vrufeat.video: frames, detectors, the tracker, pose and track_video on a real clip."""

import pickle
import sys

import cv2
import numpy as np
import pytest

from vrufeat.datasets import load_sample_video
from vrufeat.video import (ByteTracker, HOGDetector, MediaPipePose, MOTDetections,
                           read_frames, read_mot_detections, track_video, video_info)
from vrufeat.video._pose import square_crops

CLIP, SAMPLE_DETECTIONS_PATH = load_sample_video(return_detections=True)
L_SHOULDER, R_SHOULDER, L_HIP, R_HIP, L_ANKLE, R_ANKLE = 5, 6, 11, 12, 15, 16


@pytest.fixture(scope="module")
def mediapipe_pose():
    pytest.importorskip("mediapipe")
    return MediaPipePose()


@pytest.fixture(scope="module")
def posed(mediapipe_pose):
    """The first 12 frames of the clip with detections from its det.txt and mediapipe pose."""
    return track_video(CLIP, MOTDetections(SAMPLE_DETECTIONS_PATH), tracker=ByteTracker(),
                       pose_estimator=mediapipe_pose, stop=12, min_length=3, progress=False)


def test_track_video_pose_lies_in_boxes_and_stands_upright(posed):
    assert len(posed) >= 2
    n_visible = 0
    for track in posed:
        assert track.video_id == "vtest_clip" and track.image_size == (768, 576)
        x, y, v = np.moveaxis(track.pose, -1, 0)
        seen = v >= 0.5
        n_visible += seen.sum()
        x0, y0, side = square_crops(track.box, 0.25).T
        assert np.all((x >= x0[:, None]) & (x <= (x0 + side)[:, None])
                      & (y >= y0[:, None]) & (y <= (y0 + side)[:, None]) | ~seen)
        box = track.box[:, None]
        pad = 0.1 * (box[..., 3] - box[..., 1])
        inside = ((x >= box[..., 0] - pad) & (x <= box[..., 2] + pad)
                  & (y >= box[..., 1] - pad) & (y <= box[..., 3] + pad))
        assert inside[seen].mean() > 0.8
        for upper, lower in ((L_HIP, L_ANKLE), (R_HIP, R_ANKLE),
                             (L_SHOULDER, L_HIP), (R_SHOULDER, R_HIP)):
            both = seen[:, upper] & seen[:, lower]
            assert np.all(y[both, upper] < y[both, lower])
        assert not track.attributes["likely_false"]
    assert n_visible > 100


def test_track_video_frames_are_the_videos_own():
    tracks = track_video(CLIP, MOTDetections(SAMPLE_DETECTIONS_PATH), pose_estimator=None,
                         start=20, stop=30, min_length=2, progress=False)
    assert len(tracks) > 0
    detections = read_mot_detections(SAMPLE_DETECTIONS_PATH)
    for track in tracks:
        assert track.pose is None and 20 <= track.frames[0] <= track.frames[-1] <= 29
        # the boxes are the detector's own on the frames they were detected
        for frame, box in zip(track.frames, track.box):
            assert np.any(np.all(np.isclose(detections[frame][0], box), axis=1))
    assert tracks.videos["vtest_clip"]["n_frames"] == 40


def test_track_video_step_fills_skipped_frames():
    tracks = track_video(CLIP, MOTDetections(SAMPLE_DETECTIONS_PATH), pose_estimator=None,
                         step=2, min_length=2, gaps="interpolate", progress=False)
    longest = max(tracks, key=len)
    assert longest.attributes["n_detections"] <= len(longest) // 2 + 1
    assert np.all(longest.frames[::2] % 2 == longest.frames[0] % 2)
    mid = (longest.box[0] + longest.box[2]) / 2
    np.testing.assert_allclose(longest.box[1], mid, rtol=1e-5)


def test_gaps_split_or_interpolate():
    class Blinking:  # one person, missing at frames 5-7
        def detect(self, image, frame):
            if 5 <= frame <= 7:
                return np.zeros((0, 4)), np.zeros(0)
            return np.array([[100 + frame, 100, 150 + frame, 200]]), np.array([0.9])

    split = track_video(CLIP, Blinking(), pose_estimator=None, stop=15, min_length=2,
                        progress=False)
    assert [t.frames.tolist() for t in split] == [list(range(5)), list(range(8, 15))]
    assert split[0].ped_id == split[1].ped_id
    filled = track_video(CLIP, Blinking(), pose_estimator=None, stop=15, gaps="interpolate",
                         progress=False)
    assert [t.frames.tolist() for t in filled] == [list(range(15))]
    np.testing.assert_allclose(filled[0].box[6], [106, 100, 156, 200])


def test_read_frames_matches_opencv():
    capture = cv2.VideoCapture(str(CLIP))
    images = [capture.read()[1] for _ in range(6)]
    got = list(read_frames(CLIP, start=1, stop=6, step=2))
    assert [n for n, _ in got] == [1, 3, 5]
    for n, image in got:
        np.testing.assert_array_equal(image, images[n])
    assert video_info(CLIP) == {"n_frames": 40, "fps": 10.0, "image_size": (768, 576)}


def test_hog_detector_finds_the_recorded_hog_detections(hog_detections):
    if not hasattr(cv2, "HOGDescriptor"):
        with pytest.raises(ImportError, match=r'vrufeat\[video\]'):
            HOGDetector().detect(np.zeros((128, 64, 3), np.uint8))
        pytest.skip(f"OpenCV {cv2.__version__} has no HOGDescriptor")
    _, image = next(read_frames(CLIP))
    boxes, scores = HOGDetector().detect(image)
    expected, expected_scores = read_mot_detections(hog_detections)[0]
    np.testing.assert_allclose(np.sort(boxes, axis=0), np.sort(expected, axis=0), atol=1)
    np.testing.assert_allclose(np.sort(scores), np.sort(expected_scores), atol=1e-3)


def test_mot_detections(tmp_path):
    path = tmp_path / "det.txt"
    path.write_text("1,-1,10,20,30,60,0.9,-1,-1,-1\n1,-1,0,0,5,5,0.1,-1,-1,-1\n"
                    "3,-1,1,2,3,4,0.5,-1,-1,-1\n")
    det = MOTDetections(path, min_score=0.2)
    boxes, scores = det.detect(None, 0)
    np.testing.assert_allclose(boxes, [[10, 20, 40, 80]])
    np.testing.assert_allclose(scores, [0.9])
    np.testing.assert_allclose(det.detect(None, 2)[0], [[1, 2, 4, 6]])
    assert det.detect(None, 1)[0].shape == (0, 4)
    assert sorted(read_mot_detections(path, first_frame=0)) == [1, 3]


@pytest.mark.parametrize("line, message", [
    ("1,-1,nan,20,30,60,0.9\n", "NaN"),
    ("1,-1,10,20\n", "expected frame,id"),
    ("1,-1,a,20,30,60,0.9\n", "not numbers"),
    ("1,-1,10,20,0,60,0.9\n", "width and height"),
])
def test_mot_detections_bad_lines(tmp_path, line, message):
    path = tmp_path / "det.txt"
    path.write_text("1,-1,0,0,5,5,0.5\n" + line)
    with pytest.raises(ValueError, match=f"det.txt, line 2: .*{message}"):
        read_mot_detections(path)
    with pytest.raises(FileNotFoundError, match="nothere.txt"):
        read_mot_detections(tmp_path / "nothere.txt")


def _walk(t):
    """Two people walking towards each other, 5 pixels a frame."""
    return [[10 + 5 * t, 0, 40 + 5 * t, 90], [300 - 5 * t, 0, 330 - 5 * t, 90]]


def test_tracker_two_stages_and_reidentification():
    tracker = ByteTracker(max_age=3)
    walk = _walk
    assert tracker.update(walk(0), [0.9, 0.9]).tolist() == [0, 1]
    assert tracker.update(walk(1), [0.9, 0.9]).tolist() == [0, 1]
    # a low-score box keeps track 1; a low-score box elsewhere starts nothing
    assert tracker.update(walk(2) + [[600, 0, 630, 90]], [0.9, 0.3, 0.3]).tolist() == [0, 1, -1]
    assert tracker.update([walk(3)[0]], [0.9]).tolist() == [0]        # 1 is lost
    assert tracker.update([walk(4)[0]], [0.9]).tolist() == [0]
    assert tracker.update(walk(5)[::-1], [0.9, 0.9]).tolist() == [1, 0]  # found again
    tracker.reset()
    assert tracker.update(walk(0), [0.9, 0.9]).tolist() == [0, 1]


def test_tracker_drops_unconfirmed_and_old_tracks():
    tracker = ByteTracker(max_age=2)
    assert tracker.update([[0, 0, 10, 30]], [0.9]).tolist() == [0]
    tracker.update(np.zeros((0, 4)), [])   # a one-frame track ends at once
    assert tracker.update([[0, 0, 10, 30]], [0.9]).tolist() == [1]
    assert tracker.update([[0, 0, 10, 30]], [0.9]).tolist() == [1]
    for _ in range(3):
        tracker.update(np.zeros((0, 4)), [])
    assert tracker.update([[0, 0, 10, 30]], [0.9]).tolist() == [2]


def test_tracker_refuses_nan_boxes():
    with pytest.raises(ValueError, match="tracker input: boxes or scores contain NaN"):
        ByteTracker().update([[0, 0, np.nan, 30]], [0.9])
    with pytest.raises(ValueError, match="2 boxes but 1 scores"):
        ByteTracker().update([[0, 0, 10, 30], [0, 0, 10, 30]], [0.9])


def test_track_video_refuses_nan_from_a_detector():
    class Broken:
        def detect(self, image, frame):
            return np.array([[0, 0, np.nan, 10]]), np.array([0.9])

    with pytest.raises(ValueError, match="detector at frame 0: boxes or scores contain NaN"):
        track_video(CLIP, Broken(), pose_estimator=None, progress=False)
    class Twice:
        def reset(self):
            pass

        def update(self, boxes, scores):
            return np.zeros(len(boxes), dtype=int)

    with pytest.raises(ValueError, match=r"tracker at frame \d+: the same id for two boxes"):
        track_video(CLIP, MOTDetections(SAMPLE_DETECTIONS_PATH), Twice(), None,
                    progress=False)
    with pytest.raises(TypeError, match="detector must have a detect"):
        track_video(CLIP, object(), progress=False)
    with pytest.raises(ValueError, match=r"tracker must be one of \['bytetrack'\]"):
        track_video(CLIP, tracker="sort", progress=False)


def test_bad_videos(tmp_path):
    not_video = tmp_path / "notes.mp4"
    not_video.write_text("not a video\n" * 100)
    with pytest.raises(ValueError, match="notes.mp4: .*not a video|notes.mp4: .*no readable"):
        track_video(not_video, progress=False)
    empty = tmp_path / "empty.avi"
    empty.write_bytes(b"")
    with pytest.raises(ValueError, match="empty.avi"):
        video_info(empty)
    no_frames = tmp_path / "no_frames.avi"  # a valid header, no frame
    cv2.VideoWriter(str(no_frames), cv2.VideoWriter_fourcc(*"MJPG"), 10, (64, 64)).release()
    with pytest.raises(ValueError, match="no_frames.avi: the video has no readable frame"):
        track_video(no_frames, progress=False)
    with pytest.raises(FileNotFoundError, match="missing.mp4"):
        track_video(tmp_path / "missing.mp4", progress=False)
    with pytest.raises(ValueError, match="vtest_clip.mp4: frame range start=40, stop=None.*"
                                         "frames 0 to 39"):
        track_video(CLIP, start=40, progress=False)
    with pytest.raises(ValueError, match="frame range start=0, stop=99"):
        list(read_frames(CLIP, stop=99))
    with pytest.raises(ValueError, match="step must be >= 1"):
        list(read_frames(CLIP, step=0))


def test_missing_mediapipe_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "mediapipe.python.solutions", None)
    monkeypatch.setitem(sys.modules, "mediapipe", None)
    with pytest.raises(ImportError, match=r'pip install "vrufeat\[video\]"'):
        MediaPipePose().estimate(np.zeros((64, 64, 3), np.uint8), [[0, 0, 10, 30]])


def test_stages_pickle_without_their_native_state(mediapipe_pose, posed):
    clone = pickle.loads(pickle.dumps(mediapipe_pose))
    assert clone.margin == 0.25 and getattr(clone, "_pose", None) is None
    hog = pickle.loads(pickle.dumps(HOGDetector(upscale=1.5)))
    assert hog.upscale == 1.5


def test_mediapipe_pose_on_an_empty_crop_is_missing(mediapipe_pose):
    pose = mediapipe_pose.estimate(np.zeros((200, 200, 3), np.uint8),
                                    [[10, 10, 60, 150], [100, 20, 150, 190]])
    assert pose.shape == (2, 17, 3) and np.all(pose == 0)


def test_fetch_vtest_copies_into_the_cache(tmp_path, monkeypatch):
    from vrufeat.datasets import fetch_vtest
    from vrufeat.datasets import _sample_video

    monkeypatch.setenv("VRUFEAT_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(_sample_video, "DEBIAN_VTEST", tmp_path / "no" / "vtest.avi")
    monkeypatch.delenv("VRUFEAT_DATA", raising=False)
    with pytest.raises(FileNotFoundError, match="apt-get download opencv-doc"):
        fetch_vtest()
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "vtest.avi").write_bytes(CLIP.read_bytes())
    path = fetch_vtest(tmp_path / "data")
    assert path == tmp_path / "cache" / "vtest.avi" and path.read_bytes() == CLIP.read_bytes()
    assert fetch_vtest() == path  # from the cache now
