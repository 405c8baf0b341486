"""skops persistence of fitted estimators (and pickle / joblib alongside)."""

import io
import pickle

import joblib
import numpy as np
import pytest
from sklearn.pipeline import make_pipeline

from estimators import BoxTrajectoryRegressor, ConstantVelocity, GaitClassifier, VRUNetEstimator
from estimators.persistence import dump, load
from vrufeat.boxes import BoxFeatures
from vrufeat.datasets import make_pedestrians
from vrufeat.windows import SlidingWindow

pytest.importorskip("skops")


@pytest.fixture(scope="module")
def windows():
    return SlidingWindow(8, 5, stride=3).transform(
        make_pedestrians(5, scene_size=(12, 16), random_state=1))


def _predictions(model, X):
    out = []
    if hasattr(model, "predict_proba"):
        proba = model.predict_proba(X)
        out += proba if isinstance(proba, list) else [proba]
    if hasattr(model, "predict_trajectory"):
        out.append(model.predict_trajectory(X))
    return out


def _models(windows):
    known = windows.y["gait"] >= 0
    vrunet = VRUNetEstimator(modalities=("pose", "box", "scene", "context"), filters=4,
                             hidden=4, head_hidden=4, context_hidden=4, scene_size=(6, 8),
                             scene_filters=(2, 2, 2, 2), scene_fc=(4,), max_epochs=1,
                             class_weight="balanced", random_state=0)
    return [
        vrunet.fit(windows.X, windows.y),
        make_pipeline(BoxFeatures(), GaitClassifier(width=4, max_epochs=1, random_state=0)
                      ).fit(windows.X[known], windows.y["gait"][known]),
        BoxTrajectoryRegressor(hidden=8, max_epochs=1, random_state=0).fit(windows.X,
                                                                             windows.y),
        ConstantVelocity().fit(windows.X, windows.y),
    ]


def test_round_trips_give_identical_predictions(windows, tmp_path):
    for k, model in enumerate(_models(windows)):
        expected = _predictions(model, windows.X)
        path = tmp_path / f"m{k}.skops"
        dump(model, path)
        joblib.dump(model, tmp_path / f"m{k}.joblib")
        for loaded in (load(path), pickle.loads(pickle.dumps(model)),
                       joblib.load(tmp_path / f"m{k}.joblib")):
            for a, b in zip(expected, _predictions(loaded, windows.X)):
                np.testing.assert_array_equal(a, b)
        # dump leaves the fitted model as it was.
        for a, b in zip(expected, _predictions(model, windows.X)):
            np.testing.assert_array_equal(a, b)


def test_untrusted_types_are_refused(tmp_path):
    buffer = io.BytesIO()
    dump({"model": ConstantVelocity(), "thing": io.StringIO}, buffer)
    buffer.seek(0)
    with pytest.raises(ValueError, match="not trusted.*_io.StringIO"):
        load(buffer)
    buffer.seek(0)
    assert load(buffer, trusted=["_io.StringIO"])["thing"] is io.StringIO
