"""The models shipped in estimators/pretrained: they load, know their domain, give sane answers.

The sane-answer probes are those of tests/test_sanity.py that apply to each model
(helpers in tests/_sanity.py): the box models on boxes standing still or walking
sideways, the pose models on synthetic pedestrians of a seed they were not
trained on (pose cannot be drawn by hand), mirrored and at another frame rate.
The crossing model is not probed with mirrored input: in JAAD the side of the
road a pedestrian is on tells whether they cross, so its answer may change.
"""

import hashlib
import shutil
import time

import numpy as np
import pytest

import estimators.pretrained as pretrained
from _sanity import FPS, SIZE, answers, mirror, path_speed, walk
from benchmarks._common import at_fps
from estimators.pretrained import PretrainedModels, available, card, load, load_default
from vrufeat.augment import flip_horizontal
from vrufeat.datasets import make_pedestrians
from vrufeat.stream import StreamPredictor, _model_domain
from vrufeat.windows import SlidingWindow

NAMES = ("attention_orientation", "crossing", "gait", "trajectory")
POSE = ("gait", "attention_orientation")
#: The figure of its benchmark each card's shipped model must reach against its baselines
#: (higher is better unless named in LOWER). On vtest's real people the pose models are
#: only required to beat chance: there logistic regression does as well (see the cards).
HEADLINE = {"crossing": "auc", "trajectory": "mse_1.5", "gait": "synthetic_gait_ap",
            "attention_orientation": "synthetic_orientation_ap"}
LOWER = {"trajectory"}


@pytest.fixture(scope="module")
def models():
    return {name: load(name) for name in NAMES}


def _tasks(name):
    return tuple(t for t in card(name)["tasks"] if t != "trajectory") or None


def test_every_shipped_model_has_a_card():
    assert tuple(available()) == NAMES


def test_shipped_files_fit_the_budget_and_load_fast():
    total = 0
    for name in NAMES:
        path = pretrained.MODELS_DIR / card(name)["file"]
        total += path.stat().st_size
        load(name)  # the libraries are imported once, outside the timing
        start = time.perf_counter()
        load(name)
        assert time.perf_counter() - start < 5.0, name  # about 0.1 s here
    assert total <= 10_000_000


@pytest.mark.parametrize("name", NAMES)
def test_card_is_consistent_with_its_model(models, name):
    c, model = card(name), models[name]
    data = (pretrained.MODELS_DIR / c["file"]).read_bytes()
    assert c["sha256"] == hashlib.sha256(data).hexdigest() and c["size_bytes"] == len(data)
    assert _model_domain(model) == (c["fps"], tuple(c["image_size"])) == (30.0, (1920, 1080))
    stream = StreamPredictor(model, tasks=_tasks(name))
    assert stream.obs_len_ == c["obs_len"] and stream.horizon_ == c["horizon"]
    assert stream.tasks_ == (_tasks(name) or ())
    assert set(c["versions"]) == set(pretrained.VERSIONED) and "MIT" in c["licence"]
    for key in ("training_data", "protocol", "test_data", "estimator"):
        assert c[key]
    shipped, *baselines = c["figures"]
    assert shipped["model"].startswith("shipped") and baselines
    metric = HEADLINE[name]
    for base in baselines:
        if metric in base:
            better = (shipped[metric] <= base[metric] if name in LOWER
                      else shipped[metric] >= base[metric])
            assert better, (name, base["model"])
    if name in POSE:
        task = _tasks(name)[-1]
        chance = next(r for r in baselines if r["model"] == "chance")
        assert shipped[f"vtest_{task}_balanced_acc"] > chance[f"vtest_{task}_balanced_acc"]


# -- sane answers: the box models -----------------------------------------------------------
def test_trajectory_of_a_box_standing_still_stays(models):
    for height, x0 in [(120.0, 400.0), (220.0, 1300.0)]:
        boxes = walk(0.0, 0.5, height=height, x0=x0)
        moved = np.abs(answers(models["trajectory"], boxes)["trajectory"] - boxes[-1]).max()
        assert moved < 0.5 * height, f"a still box's path moves {moved:.0f} px"


@pytest.mark.parametrize("direction", [1, -1])
def test_trajectory_of_a_box_walking_sideways_goes_on(models, direction):
    boxes = walk(0.8 * direction, 0.5, height=180.0)
    speed = path_speed(answers(models["trajectory"], boxes)["trajectory"], boxes, 180.0)
    assert speed == pytest.approx(0.8 * direction, abs=0.25), speed


def test_trajectory_of_mirrored_boxes_is_mirrored(models):
    boxes = walk(0.6, 0.5, height=160.0, x0=500.0)
    path = answers(models["trajectory"], boxes)["trajectory"]
    other = answers(models["trajectory"], mirror(boxes))["trajectory"]
    np.testing.assert_allclose(mirror(other), path, atol=0.1 * 160.0)


@pytest.mark.parametrize("name", ["crossing", "trajectory"])
def test_box_models_answer_the_same_at_another_frame_rate(models, name):
    at30 = answers(models[name], walk(0.8, 0.6), FPS, _tasks(name))
    at10 = answers(models[name], walk(0.8, 0.6, fps=10), 10, _tasks(name))
    if name == "crossing":
        assert at10["crossing"][1] == pytest.approx(at30["crossing"][1], abs=0.05)
    else:
        assert len(at10["trajectory"]) == 15 and len(at30["trajectory"]) == 45  # 1.5 s
        np.testing.assert_allclose(at10["trajectory"], at30["trajectory"][2::3],
                                   atol=0.05 * 180.0)


# -- sane answers: the pose models ---------------------------------------------------------
@pytest.fixture(scope="module")
def pose_windows():
    tracks = make_pedestrians(16, pose_noise="mediapipe", random_state=7)
    return tracks, SlidingWindow(card("gait")["obs_len"], 0, stride=10).transform(tracks)


def _proba(model, X, task, name):
    proba = model.predict_proba(X)
    return proba[list(_tasks(name)).index(task)] if isinstance(proba, list) else proba


def test_gait_standing_is_not_walking_and_walking_is(models, pose_windows):
    _, ws = pose_windows
    p = _proba(models["gait"], ws.X, "gait", "gait")[:, 1]
    gait = ws.y["gait"]
    assert np.median(p[gait == 0]) < 0.5 < np.median(p[gait == 1])


@pytest.mark.parametrize("name", POSE)
def test_pose_models_of_mirrored_people_are_mirrored(models, pose_windows, name):
    _, ws = pose_windows
    flipped = flip_horizontal(ws)
    for task in _tasks(name):
        p, q = _proba(models[name], ws.X, task, name), _proba(models[name], flipped.X, task, name)
        if task == "orientation":
            q = q[:, [0, 1, 3, 2]]  # left and right swap
        assert np.abs(p - q).mean() < 0.1, task


def _streamed(model, tasks, track, fps):
    """``{frame: answer}`` of ``model`` streamed over one track at ``fps``."""
    stream = StreamPredictor(model, tasks=tasks, fps=fps, image_size=SIZE)
    out = {}
    for k, f in enumerate(track.frames):
        pred = stream.update(int(f), ids=[0], boxes=[track.box[k]], poses=[track.pose[k]])
        if pred:
            out[int(f)] = pred[0]
    return out


@pytest.mark.parametrize("name", POSE)
def test_pose_models_answer_about_the_same_at_another_frame_rate(models, pose_windows, name):
    """The same people at 10 fps (every third frame) as at 30 fps, at the same instants.

    Not the same to 0.05 as the box models: streamed at 10 fps, the pose between two
    frames is interpolated, so smoother than the jittery 30 fps pose of the training
    windows (mediapipe-like noise on every frame). Measured on these tracks: the classes
    agree at 80-93% of the instants, probabilities differ by 0.07-0.13 on average.
    """
    tracks, _ = pose_windows
    a, b = {t: [] for t in _tasks(name)}, {t: [] for t in _tasks(name)}
    for track in sorted(tracks, key=len)[-3:]:
        slow = at_fps(type(tracks)([track]), 3)[0]
        at30 = _streamed(models[name], _tasks(name), track, 30)
        at10 = _streamed(models[name], _tasks(name), slow, 10)
        # Frame f at 10 fps is frame 3 (f - first) + first at 30 fps.
        for f, answer in at10.items():
            same = 3 * (f - slow.frames[0]) + track.frames[0]
            if same in at30:
                for task in a:
                    a[task].append(at30[same][task])
                    b[task].append(answer[task])
    for task in a:
        p, q = np.array(a[task]), np.array(b[task])
        assert len(p) > 100
        assert np.mean(p.argmax(1) == q.argmax(1)) >= 0.75, task
        assert np.abs(p - q).mean() < 0.15, task


# -- PretrainedModels and load -------------------------------------------------------------
def test_pretrained_models_stream_every_task_as_one_model():
    models = load_default(pose=True)
    assert models.tasks_ == ("attention", "orientation", "crossing", "gait")
    assert models.obs_len_ == 30 and models.horizon_ == 45
    tracks = make_pedestrians(2, n_videos=1, min_len=40, max_len=40, pose_noise="mediapipe",
                              random_state=0)
    stream = StreamPredictor(models, fps=30, image_size=SIZE)
    for k in range(40):
        out = stream.update(k, ids=[t.ped_id for t in tracks],
                            boxes=[t.box[k] for t in tracks], poses=[t.pose[k] for t in tracks])
    assert len(out) == 2
    for pred in out.values():
        assert set(pred) == {"attention", "orientation", "crossing", "gait", "trajectory"}
        assert pred["trajectory"].shape == (45, 4)
        assert pred["orientation"].sum() == pytest.approx(1, abs=1e-5)


def test_pretrained_models_without_pose_leave_the_pose_models_out():
    models = PretrainedModels(pose=False).fit()
    assert set(models.models_) == {"crossing", "trajectory"} and models.obs_len_ == 16
    with pytest.raises(ValueError, match="read pose"):
        PretrainedModels(names=("gait",), pose=False).fit()
    with pytest.raises(ValueError, match="unknown pretrained models"):
        PretrainedModels(names=("nothing",)).fit()


def _copy_models(tmp_path, monkeypatch, name):
    shutil.copy(pretrained.MODELS_DIR / f"{name}.json", tmp_path)
    shutil.copy(pretrained.MODELS_DIR / f"{name}.joblib", tmp_path)
    monkeypatch.setattr(pretrained, "MODELS_DIR", tmp_path)
    return tmp_path / f"{name}.joblib"


def test_another_scikit_learn_version_warns_with_the_file_and_the_rebuild(tmp_path,
                                                                           monkeypatch):
    path = _copy_models(tmp_path, monkeypatch, "crossing")
    here = pretrained.installed_versions()
    monkeypatch.setattr(pretrained, "installed_versions",
                        lambda: {**here, "scikit-learn": "0.99.0"})
    with pytest.warns(UserWarning, match="build_pretrained") as record:
        load("crossing")
    assert str(path) in str(record[0].message) and "0.99.0" in str(record[0].message)


def test_a_file_that_does_not_load_is_a_value_error_naming_it(tmp_path, monkeypatch):
    path = _copy_models(tmp_path, monkeypatch, "crossing")
    path.write_bytes(path.read_bytes()[:100])  # truncated
    with pytest.raises(ValueError, match="does not load") as info:
        load("crossing")
    assert str(path) in str(info.value) and "build_pretrained" in str(info.value)
    with pytest.raises(ValueError, match="no pretrained model 'nope'"):
        card("nope")

