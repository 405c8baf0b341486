"""Sane answers of the default models: metamorphic tests on motions whose answer is known.

Each model is the one the README, the demo or the command line builds (small
widths and few epochs here, so that the file runs in well under a minute),
trained on synthetic box tracks the test makes: pedestrians standing (boxes
still but for a 1% jitter) or walking sideways at 0.4-1.4 box heights per
second, at 30 fps in 1920x1080 images. Then:

- a box standing still is not walking, and its path stays within half a box
  height of it;
- a box walking sideways at 0.8 heights/s is walking, and its path goes on
  at about that speed, in its direction;
- the mirrored motion gets the same probabilities and the mirrored path;
- the same motion streamed at 10 fps gets the answers of 30 fps, in seconds.
"""

import numpy as np
import pytest
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.pipeline import make_pipeline

from _sanity import FPS, SIZE, answers, mirror, path_speed, walk
from estimators import (AttentionOrientationClassifier, BoxTrajectoryRegressor,
                        ConstantVelocity, DistractionSVC, GaitClassifier, VRUNetEstimator)
from estimators.demo import demo_vrunet
from vrufeat.boxes import BoxFeatures
from vrufeat.datasets import CONTEXT, Track, TrackSet
from vrufeat.temporal import TemporalPooling
from vrufeat.windows import SlidingWindow

OBS, HOR = 15, 30


def _training_tracks(n_videos=16, per_video=4, seed=0):
    rng = np.random.default_rng(seed)
    tracks = []
    for v in range(n_videos):
        context = {name: np.full(121, rng.integers(0, 2), dtype=np.int8) for name in CONTEXT}
        for p in range(per_video):
            walking = rng.random() < 0.5
            height = rng.uniform(90, 250)
            # Either direction anywhere in the image (the path stays inside it).
            speed = rng.uniform(0.4, 1.4) * rng.choice([-1, 1]) if walking else 0.0
            travel = abs(speed) * height * 4
            lo = 50 + (travel if speed < 0 else 0)
            x0 = rng.uniform(lo, SIZE[0] - 50 - 0.4 * height - (travel if speed > 0 else 0))
            box = walk(speed, 4, height=height, x0=x0, y0=rng.uniform(200, 700),
                        jitter=0.01, rng=rng)
            label = np.full(len(box), int(walking))
            tracks.append(Track(f"v{v}", f"p{p}", np.arange(len(box)), box, image_size=SIZE,
                                fps=FPS, labels={"gait": label, "crossing": label},
                                context=context))
    return TrackSet(tracks)


@pytest.fixture(scope="module")
def windows():
    return SlidingWindow(OBS, HOR, stride=6).transform(_training_tracks())


def _vrunet():
    # The README's and the demo's VRUNet (boxes and context), narrower and shorter; at
    # lr 1e-3 over 10 epochs it was too little trained to call a walker walking (P .47).
    return VRUNetEstimator(modalities=("box", "context"), tasks=("gait", "crossing"),
                           lr=3e-3, max_epochs=20, filters=8, hidden=16, head_hidden=16,
                           context_hidden=8, class_weight="balanced", random_state=0)


MODELS = {
    "vrunet": _vrunet,
    "vrunet_demo": lambda: demo_vrunet(max_epochs=20, random_state=0).set_params(
        tasks=("gait", "crossing")),
    "gait_resnet_boxes": lambda: make_pipeline(BoxFeatures(), GaitClassifier(
        max_epochs=10, width=8, n_members=1, class_weight="balanced", random_state=0)),
    "gait_boosting_boxes": lambda: make_pipeline(BoxFeatures(), TemporalPooling(),
                                                 HistGradientBoostingClassifier(random_state=0)),
    "constant_velocity": lambda: ConstantVelocity(),
    "box_regressor": lambda: BoxTrajectoryRegressor(hidden=32, max_epochs=15, random_state=0),
}
GAIT = ("vrunet", "vrunet_demo", "gait_resnet_boxes", "gait_boosting_boxes")
PATHS = ("vrunet", "vrunet_demo", "constant_velocity", "box_regressor")


@pytest.fixture(scope="module")
def fitted(windows):
    out = {}
    for name, make in MODELS.items():
        model = make()
        if name.startswith("gait_"):
            model.fit(windows.X, windows.y["gait"])
        else:
            model.fit(windows.X, windows.y)
        out[name] = model
    return out


def _answers(model, boxes, fps=FPS):
    tasks = None if isinstance(model, VRUNetEstimator) else (
        ("gait",) if hasattr(model, "predict_proba") else None)
    return answers(model, boxes, fps, tasks)


def _p_walking(answer):
    return float(answer["gait"][1])


@pytest.mark.parametrize("name", MODELS)
def test_standing_still_is_standing_still(fitted, name):
    for height, x0 in [(120.0, 400.0), (220.0, 1300.0)]:
        boxes = walk(0.0, 0.5, height=height, x0=x0)
        answer = _answers(fitted[name], boxes)
        if name in GAIT:
            assert _p_walking(answer) < 0.5, f"P(walking) {_p_walking(answer):.2f} when still"
        if name in PATHS:
            moved = np.abs(answer["trajectory"] - boxes[-1]).max()
            assert moved < 0.5 * height, f"a still box's path moves {moved:.0f} px"


@pytest.mark.parametrize("name", MODELS)
@pytest.mark.parametrize("direction", [1, -1])
def test_walking_sideways_goes_on_walking(fitted, name, direction):
    height = 180.0
    boxes = walk(0.8 * direction, 0.5, height=height, x0=900.0)
    answer = _answers(fitted[name], boxes)
    if name in GAIT:
        assert _p_walking(answer) > 0.5, f"P(walking) {_p_walking(answer):.2f} when walking"
    if name in PATHS:
        speed = path_speed(answer["trajectory"], boxes, height)
        assert speed == pytest.approx(0.8 * direction, abs=0.25), speed


@pytest.mark.parametrize("name", MODELS)
def test_mirrored_input_gives_mirrored_output(fitted, name):
    height = 160.0
    boxes = walk(0.6, 0.5, height=height, x0=500.0)
    answer, mirrored = _answers(fitted[name], boxes), _answers(fitted[name], mirror(boxes))
    if name in GAIT:
        assert _p_walking(mirrored) == pytest.approx(_p_walking(answer), abs=0.1)
    if name in PATHS:
        np.testing.assert_allclose(mirror(mirrored["trajectory"]), answer["trajectory"],
                                   atol=0.1 * height)


@pytest.mark.parametrize("name", MODELS)
def test_another_frame_rate_gives_the_same_answers(fitted, name):
    height = 180.0
    at30 = _answers(fitted[name], walk(0.8, 0.5, height=height), FPS)
    at10 = _answers(fitted[name], walk(0.8, 0.5, fps=10, height=height), 10)
    if name in GAIT:
        assert _p_walking(at10) == pytest.approx(_p_walking(at30), abs=0.05)
    if name in PATHS:
        assert len(at10["trajectory"]) == 10 and len(at30["trajectory"]) == 30  # one second
        np.testing.assert_allclose(at10["trajectory"], at30["trajectory"][2::3],
                                   atol=0.05 * height)


def test_fitted_models_know_their_domain(fitted):
    """Each records the frame rate and image size of its windows (in a Pipeline, a step)."""
    for name, model in fitted.items():
        steps = model.steps if hasattr(model, "steps") else [(name, model)]
        known = [(s.fps_, s.image_size_) for _, s in steps if getattr(s, "fps_", None)]
        assert known and set(known) == {(FPS, SIZE)}, name
    # Given arrays, an estimator cannot know them: None, documented as unknown.
    X = np.random.default_rng(0).normal(size=(20, 4, 3))
    for model in (DistractionSVC(), GaitClassifier(width=2, max_epochs=1, n_members=1),
                  AttentionOrientationClassifier(width=2, max_epochs=1, n_members=1)):
        y = np.arange(20) % 2 if not isinstance(model, AttentionOrientationClassifier) \
            else np.stack([np.arange(20) % 2, np.arange(20) % 4], axis=1)
        fitted_model = model.fit(X, y)
        assert fitted_model.fps_ is None and fitted_model.image_size_ is None
