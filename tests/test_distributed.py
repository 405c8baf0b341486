"""Searches, cross-validation and video batches on a real 2-process LocalCluster."""

import os
import signal
import socket
import threading
import time

import joblib
import numpy as np
import pytest
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import GridSearchCV, GroupKFold, RandomizedSearchCV, cross_validate
from sklearn.pipeline import make_pipeline

from estimators import VRUNetEstimator
from vrufeat.boxes import BoxFeatures
from vrufeat.datasets import Track, TrackSet, make_pedestrians
from vrufeat.distributed import (TorchThreads, WorkerLostError, connect, dask_backend,
                                 track_videos)
from vrufeat.metrics import make_task_scorer
from vrufeat.temporal import TemporalPooling
from vrufeat.windows import LastFrames, SlidingWindow

distributed = pytest.importorskip("distributed")

TINY_NET = dict(modalities=("box",), filters=4, hidden=4, head_hidden=4, lstm_layers=1,
                lr=1e-2, max_epochs=1, batch_size=32, random_state=0)


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", dashboard_address="127.0.0.1:0")
    client = connect(cluster, torch_threads=1)
    yield client
    client.close()
    cluster.close()


@pytest.fixture(scope="module")
def windows():
    tracks = make_pedestrians(12, n_videos=6, random_state=0)
    return SlidingWindow(10, 8, stride=6).transform(tracks)


@pytest.fixture(scope="module")
def gait(windows):
    keep = windows.y["gait"] >= 0
    return windows.X[keep], windows.y["gait"][keep], windows.groups[keep]


def _modular(classifier=None):
    return make_pipeline(LastFrames(8), BoxFeatures(), TemporalPooling(),
                         classifier or LogisticRegression(max_iter=300))


def _on_cluster(client, make_search, *args, **kwargs):
    with joblib.parallel_backend("dask", client=client):
        return make_search(-1).fit(*args, **kwargs)


def _same_results(a, b, keys):
    for key in keys:
        assert np.array_equal(a.cv_results_[key], b.cv_results_[key]), key


def test_grid_and_randomized_search_equal_n_jobs_1(client, gait):
    X, y, groups = gait
    grid = {"logisticregression__C": [0.01, 0.1, 1.0, 10.0]}

    def gs(n_jobs):
        return GridSearchCV(_modular(), grid, cv=GroupKFold(3), n_jobs=n_jobs)

    def rs(n_jobs):
        return RandomizedSearchCV(_modular(), {"logisticregression__C": np.logspace(-3, 2, 20),
                                               "temporalpooling__stats": [("mean",),
                                                                          ("mean", "std")]},
                                  n_iter=4, cv=GroupKFold(3), random_state=0, n_jobs=n_jobs)

    for make in (gs, rs):
        local = make(1).fit(X, y, groups=groups)
        remote = _on_cluster(client, make, X, y, groups=groups)
        _same_results(local, remote, ["params", "mean_test_score", "split0_test_score",
                                      "rank_test_score"])
        assert remote.best_params_ == local.best_params_


def test_cross_validate_equals_n_jobs_1(client, gait):
    X, y, groups = gait
    local = cross_validate(_modular(), X, y, groups=groups, cv=GroupKFold(3),
                           scoring="average_precision", n_jobs=1)
    with joblib.parallel_backend("dask", client=client):
        remote = cross_validate(_modular(), X, y, groups=groups, cv=GroupKFold(3),
                                scoring="average_precision", n_jobs=-1)
    assert np.array_equal(local["test_score"], remote["test_score"])


@pytest.fixture(scope="module")
def few_windows():
    return SlidingWindow(10, 8, stride=12).transform(make_pedestrians(6, n_videos=4,
                                                                      random_state=0))


def test_vrunet_search_with_checkpoints_equals_n_jobs_1(client, few_windows, tmp_path):
    windows = few_windows
    # Workers write their checkpoints into one shared folder: each fit has its own.
    def make(n_jobs):
        return GridSearchCV(
            VRUNetEstimator(checkpoint_dir=str(tmp_path / f"ckpt-{n_jobs}"), **TINY_NET),
            {"hidden": [2, 4]}, cv=GroupKFold(2), error_score="raise", n_jobs=n_jobs, refit=False,
            scoring=make_task_scorer("trajectory", "c_mse"))

    local = make(1).fit(windows.X, windows.y, groups=windows.groups)
    remote = _on_cluster(client, make, windows.X, windows.y, groups=windows.groups)
    _same_results(local, remote, ["mean_test_score", "split0_test_score", "split1_test_score"])
    assert np.all(np.isfinite(remote.cv_results_["mean_test_score"]))
    # Completed fits remove their checkpoint folders: nothing left over, nothing shared.
    assert list((tmp_path / "ckpt--1").iterdir()) == []


def test_large_inputs_are_scattered_once(client, gait, monkeypatch):
    X, y, groups = gait
    scattered = []
    scatter = client.scatter

    def counting_scatter(data, *args, **kwargs):
        scattered.append(id(data))
        return scatter(data, *args, **kwargs)

    monkeypatch.setattr(client, "scatter", counting_scatter)
    search = _on_cluster(client, lambda n_jobs: GridSearchCV(
        _modular(), {"logisticregression__C": [0.1, 1.0, 10.0]}, cv=GroupKFold(3),
        n_jobs=n_jobs), X, y, groups=groups)
    assert len(search.cv_results_["params"]) == 3
    # 9 fits, but X (and every other large argument) travels to the cluster once.
    assert scattered.count(id(X)) == 1
    assert len(scattered) == len(set(scattered))


def test_torch_threads_are_set_on_every_worker(client):
    def threads():
        import torch

        return torch.get_num_threads()

    try:
        client.register_plugin(TorchThreads(2))
        assert set(client.run(threads).values()) == {2}
    finally:
        client.register_plugin(TorchThreads(1))
    assert set(client.run(threads).values()) == {1}


@pytest.mark.parametrize("n_threads", [0, -1, 1.5, True, "2"])
def test_torch_threads_rejects_bad_counts(n_threads):
    with pytest.raises(ValueError, match="n_threads must be a positive int"):
        TorchThreads(n_threads)


def test_scheduler_that_does_not_answer_is_a_clear_error():
    with socket.socket() as s:  # a loopback port that nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    start = time.perf_counter()
    with pytest.raises(ConnectionError, match=f"no Dask scheduler answered at "
                                              f"'tcp://127.0.0.1:{port}' within 1 s"):
        connect(f"tcp://127.0.0.1:{port}", timeout=1)
    assert time.perf_counter() - start < 10


def test_search_survives_a_killed_worker(client, gait):
    X, y, groups = gait

    def make(n_jobs):
        return GridSearchCV(_modular(HistGradientBoostingClassifier(
            max_iter=30, early_stopping=False, random_state=0)),
            {"histgradientboostingclassifier__learning_rate": [0.05, 0.1, 0.2, 0.4]},
            cv=GroupKFold(3), n_jobs=n_jobs, refit=False)

    local = make(1).fit(X, y, groups=groups)
    pids = client.run(os.getpid)
    outcome = {}

    def search():
        try:
            with dask_backend(client, scatter=[X, y]):
                outcome["search"] = make(-1).fit(X, y, groups=groups)
        except Exception as exc:  # the test checks which error it is
            outcome["error"] = exc

    runner = threading.Thread(target=search)
    runner.start()
    try:
        deadline = time.monotonic() + 30
        while not all(client.processing().values()) and time.monotonic() < deadline:
            time.sleep(0.05)
        victim = next(iter(pids))
        os.kill(pids[victim], signal.SIGKILL)
        runner.join(120)
        assert not runner.is_alive(), "the search hangs after a worker was killed"
    finally:
        client.wait_for_workers(2, timeout=60)
    if "error" in outcome:  # failing is allowed, but loudly and naming the cause
        assert isinstance(outcome["error"], WorkerLostError), outcome["error"]
        assert "a Dask worker died" in str(outcome["error"])
    else:
        remote = outcome["search"]
        assert len(remote.cv_results_["params"]) == 4
        _same_results(local, remote, ["params", "mean_test_score", "rank_test_score"])


def _fake_tracker(path, n_peds=2):
    """Tracks of a made-up video; a path containing "broken" fails as a corrupt file would."""
    if "broken" in path:
        raise OSError(f"cannot decode {path}")
    seed = int("".join(c for c in path if c.isdigit()))
    tracks = make_pedestrians(n_peds, n_videos=1, min_len=40, max_len=60, random_state=seed)
    return TrackSet([Track(path, t.ped_id, t.frames, t.box, pose=t.pose, labels=t.labels,
                           context=t.context) for t in tracks], videos={path: {"fps": 30.0}})


@pytest.fixture(scope="module")
def gait_model(windows):
    keep = windows.y["gait"] >= 0
    return _modular().fit(windows.X[keep], windows.y["gait"][keep])


def test_track_videos_reports_a_failed_video_and_keeps_the_others(client, gait_model):
    paths = ["v1.mp4", "broken2.mp4", "v3.mp4", "v4.mp4"]
    with pytest.warns(UserWarning, match=r"1 of 4 videos failed: broken2.mp4: OSError"):
        batch = track_videos(paths, client, track=_fake_tracker, model=gait_model, obs_len=10,
                             tasks=("gait",), n_peds=3)
    assert batch.failed == {"broken2.mp4": "OSError: cannot decode broken2.mp4"}
    assert batch.tracks.video_ids == ["v1.mp4", "v3.mp4", "v4.mp4"]
    assert len(batch.tracks) == 9
    # One prediction per frame of every track, equal to running the model here.
    table = batch.predictions
    assert len(table) == sum(len(t) for t in batch.tracks)
    local = track_videos(["v3.mp4"], track=_fake_tracker, model=gait_model, obs_len=10,
                         tasks=("gait",), n_peds=3).predictions
    remote = table[table.video_id == "v3.mp4"].reset_index(drop=True)
    assert remote.equals(local)
    assert set(table["gait"]) <= {"standing", "walking"}
    assert np.allclose(table["gait_standing"] + table["gait_walking"], 1)


def test_track_videos_names_vrunet_tasks_in_the_table(few_windows):
    net = VRUNetEstimator(tasks=("gait", "crossing"), **TINY_NET).fit(few_windows.X,
                                                                      few_windows.y)
    table = track_videos(["v5.mp4"], track=_fake_tracker, model=net, obs_len=10).predictions
    columns = list(table.columns)
    at = columns.index("gait")
    assert columns[at:at + 6] == ["gait", "gait_standing", "gait_walking", "crossing",
                                  "crossing_not_crossing", "crossing_crossing"]
    assert set(table["gait"]) <= {"standing", "walking"}


@pytest.mark.parametrize("paths, match", [
    ([], "paths is empty"),
    (["a.mp4", "a.mp4"], r"more than once: \['a.mp4'\]"),
])
def test_track_videos_rejects_bad_paths(paths, match):
    with pytest.raises(ValueError, match=match):
        track_videos(paths, track=_fake_tracker)


def test_track_videos_refuses_two_videos_with_one_video_id():
    def same_id(path):
        return _fake_tracker("v7.mp4")

    with pytest.raises(ValueError, match="both give tracks of video_id 'v7.mp4'"):
        track_videos(["a/v7.mp4", "b/v7.mp4"], track=same_id)


def test_track_videos_rejects_a_tracker_that_returns_something_else():
    with pytest.warns(UserWarning, match="TypeError: track must return a TrackSet"):
        batch = track_videos(["v1.mp4"], track=lambda path: [])
    assert batch.failed and len(batch.tracks) == 0


def test_track_videos_on_the_bundled_clip_keeps_it_when_another_file_is_missing(client,
                                                                               tmp_path):
    from vrufeat.datasets import load_sample_video
    from vrufeat.datasets._sample_video import SAMPLE_DETECTIONS_PATH
    from vrufeat.video import MOTDetections, track_video

    clip, missing = load_sample_video(), tmp_path / "missing.mp4"
    settings = dict(detector=MOTDetections(SAMPLE_DETECTIONS_PATH), pose_estimator=None,
                    stop=20, min_length=2, progress=False)
    with pytest.warns(UserWarning, match="1 of 2 videos failed"):
        batch = track_videos([clip, missing], client, **settings)
    assert list(batch.failed) == [str(missing)]
    assert batch.failed[str(missing)].startswith("FileNotFoundError")
    assert len(batch.tracks) > 0
    assert batch.tracks == track_video(clip, **settings)
