"""Tests of VRUNetEstimator and its torch module and loss."""

import pickle
import warnings

import numpy as np
import pytest
import torch
from skorch.helper import SliceDict
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.model_selection import GridSearchCV, GroupKFold

from estimators import ConstantVelocity, VRUNetEstimator
from estimators.trajectory import poly3_smooth
from estimators.vrunet import bfloat16_runs_on
from estimators.nn.mirror import mirror_box_features, mirror_pose, mirror_trajectory
from estimators.nn.resnet1d import temporal_stats
from estimators.nn.vrunet import VRUNetLoss, VRUNetModule
from estimators._vrunet_data import (VRUNetDataset, _distinct_windows, box_features,
                                     mirror_standardisation, pose_features,
                                     pose_standardisation, standardise_pose)
from vrufeat.augment import flip_horizontal
from vrufeat.boxes import mirror_boxes
from vrufeat.datasets import make_pedestrians
from vrufeat.metrics import TASKS, make_task_scorer, task_average_precision, trajectory_errors
from vrufeat.windows import LastFrames, SlidingWindow

TINY = dict(filters=4, hidden=8, head_hidden=8, context_hidden=4, lstm_layers=1,
            scene_size=(12, 20), scene_filters=(4, 4, 4, 4), scene_fc=(8, 8),
            lr=1e-2, max_epochs=2, batch_size=16, random_state=0)


@pytest.fixture(scope="module")
def windows():
    return SlidingWindow(10, 8, stride=6).transform(make_pedestrians(6, random_state=0))


@pytest.fixture(scope="module")
def scene_windows():
    tracks = make_pedestrians(6, n_videos=2, scene_size=(24, 40), random_state=1)
    return SlidingWindow(10, 8, stride=6).transform(tracks)


@pytest.fixture(scope="module")
def fitted(windows):
    return VRUNetEstimator(modalities=("pose", "box", "context"), **TINY).fit(
        windows.X, windows.y)


def test_outputs_have_the_documented_shapes(fitted, windows):
    n, horizon = len(windows), windows.y["trajectory"].shape[1]
    assert fitted.tasks_ == TASKS
    labels = fitted.predict(windows.X)
    proba = fitted.predict_proba(windows.X)
    assert labels.shape == (n, 5)
    assert [p.shape for p in proba] == [(n, 2), (n, 2), (n, 4), (n, 2), (n, 2)]
    for p, col in zip(proba, labels.T):
        assert np.allclose(p.sum(axis=1), 1)
        assert np.array_equal(p.argmax(axis=1), col)
    traj = fitted.predict_trajectory(windows.X)
    assert traj.shape == (n, horizon, 4)
    everything = fitted.predict_all(windows.X)
    assert np.array_equal(everything["labels"], labels)
    assert np.allclose(everything["trajectory"], traj)


def test_trajectory_is_in_pixels_near_the_last_box(fitted, windows):
    traj = fitted.predict_trajectory(windows.X)
    last = windows.X["box"][:, -1]
    # Offsets are predicted in units of traj_scale_ (the RMS of the training offsets,
    # in pixels): the first predicted frame lies within one unit of the last box.
    assert np.median(np.abs(traj[:, 0] - last)) < fitted.traj_scale_


def test_same_seed_same_model_other_seed_other_model(fitted, windows):
    again = clone(fitted).fit(windows.X, windows.y)
    assert np.array_equal(again.predict_proba(windows.X)[2], fitted.predict_proba(windows.X)[2])
    assert np.array_equal(again.predict_trajectory(windows.X),
                          fitted.predict_trajectory(windows.X))
    other = clone(fitted).set_params(random_state=1).fit(windows.X, windows.y)
    assert not np.allclose(other.predict_trajectory(windows.X),
                           fitted.predict_trajectory(windows.X))


def test_pickle_and_save_load_params_give_identical_predictions(fitted, windows, tmp_path):
    restored = pickle.loads(pickle.dumps(fitted))
    assert np.array_equal(restored.predict_trajectory(windows.X),
                          fitted.predict_trajectory(windows.X))
    f = tmp_path / "params.pt"
    fitted.net_.save_params(f_params=str(f))
    other = clone(fitted).set_params(random_state=5, max_epochs=1).fit(windows.X, windows.y)
    assert not np.allclose(other.predict_proba(windows.X)[0],
                           fitted.predict_proba(windows.X)[0])
    other.net_.load_params(f_params=str(f))  # skorch loads with torch weights_only=True
    for a, b in zip(other.predict_proba(windows.X), fitted.predict_proba(windows.X)):
        assert np.array_equal(a, b)


def test_input_is_not_modified(windows):
    X = SliceDict(**{k: v.copy() for k, v in windows.X.items()})
    y = SliceDict(**{k: v.copy() for k, v in windows.y.items()})
    est = VRUNetEstimator(modalities=("box", "context"), **{**TINY, "max_epochs": 1})
    est.fit(X, y).predict_all(X)
    for k in X:
        assert np.array_equal(X[k], windows.X[k])
    for k in y:
        assert np.array_equal(y[k], windows.y[k])


def test_context_columns_select_what_the_context_branch_reads(windows):
    est = VRUNetEstimator(modalities=("box", "context"), context_columns=[4],
                          **{**TINY, "max_epochs": 1}).fit(windows.X, windows.y)
    vehicle = windows.X["context"][..., 4]
    assert [c.tolist() for c in est.context_categories_] == [np.unique(vehicle).tolist()]
    X = SliceDict(**{k: v.copy() for k, v in windows.X.items()})
    X["context"][..., :4] = 1 - X["context"][..., :4]  # columns it does not read
    assert np.array_equal(est.predict_proba(X)[0], est.predict_proba(windows.X)[0])
    for bad in ([5], [], [4, 4], [1.5]):
        with pytest.raises(ValueError, match="context_columns"):
            VRUNetEstimator(modalities=("box", "context"), context_columns=bad,
                            **TINY).fit(windows.X, windows.y)


def test_centres_smoothing_and_box_free_trajectory(windows):
    est = VRUNetEstimator(modalities=("pose",), traj_target="centre", **TINY)
    est.fit(windows.X, windows.y)
    traj = est.predict_trajectory(windows.X)
    assert traj.shape == (len(windows), windows.y["trajectory"].shape[1], 2)
    smooth = est.predict_trajectory(windows.X, smooth="poly3")
    assert np.allclose(smooth, poly3_smooth(traj))
    errors = trajectory_errors(windows.y["trajectory"], traj)
    assert set(errors) == {"c_mse", "cf_mse"}
    with pytest.raises(ValueError, match="smooth"):
        est.predict_trajectory(windows.X, smooth="spline")


def test_poly3_smooth_fits_a_cubic_exactly_and_flattens_noise():
    t = np.linspace(0, 1, 30)[None, :, None]
    cubic = 3 * t ** 3 - t + 2
    assert np.allclose(poly3_smooth(cubic), cubic)
    noisy = cubic + np.random.default_rng(0).normal(0, 0.1, cubic.shape)
    assert np.abs(poly3_smooth(noisy) - cubic).mean() < np.abs(noisy - cubic).mean()


def test_trajectory_only_and_classification_only(windows):
    traj_only = VRUNetEstimator(modalities=("box",), tasks=(), **TINY).fit(windows.X, windows.y)
    assert traj_only.predict(windows.X).shape == (len(windows), 0)
    y = SliceDict(**{k: v for k, v in windows.y.items() if k != "trajectory"})
    labels_only = VRUNetEstimator(modalities=("box",), tasks=("gait", "crossing"),
                                  class_weight="balanced", task_weights={"gait": 2.0},
                                  **TINY).fit(windows.X, y)
    assert labels_only.horizon_ == 0
    assert labels_only.predict(windows.X).shape == (len(windows), 2)
    with pytest.raises(ValueError, match="no trajectory head"):
        labels_only.predict_trajectory(windows.X)


def test_training_lowers_the_loss(windows):
    est = VRUNetEstimator(modalities=("box", "context"), tasks=(), lr_schedule="step",
                          **{**TINY, "max_epochs": 8}).fit(windows.X, windows.y)
    losses = est.net_.history[:, "train_loss"]
    assert losses[-1] < losses[0]
    assert est.n_iter_ == 8


def test_early_stopping_restores_the_best_epoch(windows):
    train, val = windows[np.arange(len(windows) - 12)], windows[np.arange(-12, 0)]
    est = VRUNetEstimator(modalities=("box",), early_stopping=True, patience=2,
                          **{**TINY, "max_epochs": 8, "lr": 5e-2})
    est.fit(train.X, train.y, X_val=val.X, y_val=val.y)
    valid = np.array(est.net_.history[:, "valid_loss"])
    assert est.n_iter_ == len(valid) <= 8
    # The weights in use are the best epoch's: their loss on the validation set is the best.
    inputs, last = est._prepare(val.X, reset=False, need_box=True)
    ds = VRUNetDataset(inputs, est._targets(val.y, len(val), last, reset=False))
    loss = est.net_.get_loss(est.net_.forward(ds, training=False), ds.y)
    assert float(loss) == pytest.approx(valid.min(), rel=1e-4)


def test_early_stopping_holds_out_whole_groups(windows):
    est = VRUNetEstimator(modalities=("box",), early_stopping=True, validation_fraction=0.3,
                          **{**TINY, "max_epochs": 1})
    est.fit(windows.X, windows.y, groups=windows.groups)
    n_valid = sum(b.get("valid_batch_size", 0) for b in est.net_.history[0, "batches"])
    sizes = np.unique(windows.groups, return_counts=True)[1]
    # The held-out windows are the windows of some of the groups, never part of one.
    subset_sums = {0}
    for size in sizes:
        subset_sums |= {t + size for t in subset_sums}
    assert 0 < n_valid < len(windows) and n_valid in subset_sums
    with pytest.raises(ValueError, match="both X_val and y_val"):
        est.fit(windows.X, windows.y, X_val=windows.X)


def test_unknown_labels_are_masked_out_of_the_loss():
    loss = VRUNetLoss([1.0, 1.0])
    target = {"labels": torch.tensor([[0, -1], [1, 2]]),
              "trajectory": torch.zeros(2, 3, 4)}
    a = (torch.zeros(2, 2), torch.zeros(2, 4), torch.zeros(2, 3, 4))
    b = (torch.zeros(2, 2), torch.tensor([[9.0, -9, 3, 1], [0, 0, 0, 0]]),
         torch.zeros(2, 3, 4))
    assert torch.isclose(loss(a, target), loss(b, target))
    c = (torch.zeros(2, 2), torch.tensor([[0.0, 0, 0, 0], [0, 0, 5, 0]]), torch.zeros(2, 3, 4))
    assert loss(c, target) < loss(a, target)


def test_trajectory_weight_decay_reaches_only_the_trajectory_head(fitted):
    groups = fitted.net_.optimizer_.param_groups
    decayed = [g for g in groups if g["weight_decay"] > 0]
    assert len(decayed) == 1
    assert np.isclose(decayed[0]["weight_decay"], 2 * fitted.traj_weight * fitted.traj_l2)
    names = {id(p): n for n, p in fitted.net_.module_.named_parameters()}
    assert all(names[id(p)].startswith("traj_") for p in decayed[0]["params"])


def test_interrupted_fit_resumes_from_its_checkpoint(windows, tmp_path):
    from skorch.callbacks import Callback

    class Interrupt(Callback):
        def on_epoch_end(self, net, **kwargs):
            if len(net.history) == 2:
                raise KeyboardInterrupt

    class Interrupted(VRUNetEstimator):
        def _configure_net(self, X, y):
            super()._configure_net(X, y)
            self.net_.set_params(callbacks=self.net_.callbacks + [("stop", Interrupt())])

    params = dict(modalities=("box",), checkpoint_dir=str(tmp_path),
                  **{**TINY, "max_epochs": 4})
    with pytest.warns(UserWarning, match="resumes the next fit"):
        first = Interrupted(**params).fit(windows.X, windows.y)
    assert first.n_iter_ == 2 and first.checkpoint_path_.exists()
    resumed = VRUNetEstimator(**params).fit(windows.X, windows.y)
    assert resumed.n_iter_ == 4
    assert np.allclose(resumed.net_.history[:2, "train_loss"], first.net_.history[:, "train_loss"])
    assert not resumed.checkpoint_path_.exists()
    # Another parameter set gets another folder.
    other = VRUNetEstimator(**{**params, "lr": 0.02, "max_epochs": 1}).fit(windows.X, windows.y)
    assert other.checkpoint_path_ != resumed.checkpoint_path_


def test_grid_search_with_task_scorers(windows):
    search = GridSearchCV(
        VRUNetEstimator(modalities=("box", "context"), **{**TINY, "max_epochs": 1}),
        {"hidden": [4, 8]}, cv=GroupKFold(2), error_score="raise",
        scoring={"xing": make_task_scorer("crossing", "average_precision"),
                 "traj": make_task_scorer("trajectory", "c_mse")}, refit="traj")
    search.fit(windows.X, windows.y, groups=windows.groups)
    assert np.all(search.cv_results_["mean_test_traj"] < 0)
    assert search.best_estimator_.predict_trajectory(windows.X[:2]).shape[0] == 2


def test_score_is_mean_task_average_precision(fitted, windows):
    per_task = [make_task_scorer(t)(fitted, windows.X, windows.y) for t in fitted.tasks_]
    assert fitted.score(windows.X, windows.y) == pytest.approx(np.nanmean(per_task))
    assert len(set(np.round(per_task, 6))) > 1  # the tasks differ: a real mean


@pytest.mark.parametrize("change, error, match", [
    (lambda X: X["box"].__setitem__((0, 0, 0), np.nan), ValueError, r"X\['box'\].*NaN"),
    (lambda X: X["box"].__setitem__((1, 2, 3), np.inf), ValueError, r"X\['box'\].*NaN or inf"),
    (lambda X: X.pop("pose"), ValueError, r"needs X\['pose'\]"),
    (lambda X: X["pose"].__setitem__((0, 0, 0, 0), np.nan), ValueError, r"X\['pose'\]"),
])
def test_bad_input_names_the_problem(windows, change, error, match):
    X = {k: v.copy() for k, v in windows.X.items()}
    change(X)
    est = VRUNetEstimator(modalities=("pose", "box"), **TINY)
    with pytest.raises(error, match=match):
        est.fit(SliceDict(**X), windows.y)


def test_bad_input_at_predict(fitted, windows):
    with pytest.raises(ValueError, match="fitted on"):
        fitted.predict(LastFrames(9).fit_transform(windows.X))
    with pytest.raises(ValueError, match=r"X\['box'\] contains NaN"):
        box = windows.X["box"].copy()
        box[0, 0, 0] = np.nan
        fitted.predict_trajectory(SliceDict(**{**windows.X, "box": box}))
    with pytest.raises(TypeError, match="SliceDict"):
        fitted.predict(windows.X["box"])
    with pytest.raises(NotFittedError):
        VRUNetEstimator().predict_all(windows.X)


@pytest.mark.parametrize("params, match", [
    ({"modalities": ("lidar",)}, "modalities"),
    ({"modalities": ()}, "modalities"),
    ({"tasks": ("gait", "speed")}, "tasks"),
    ({"task_weights": {"occlusion": 1.0}}, "task_weights"),
    ({"scene_size": (10,)}, "scene_size"),
    ({"box_place": "first"}, "box_place"),
])
def test_bad_parameters(windows, params, match):
    with pytest.raises(ValueError, match=match):
        VRUNetEstimator(**{**TINY, **params}).fit(windows.X, windows.y)


def test_bad_labels(windows):
    y = SliceDict(**{k: v.copy() for k, v in windows.y.items()})
    y["orientation"][0] = 7
    with pytest.raises(ValueError, match="orientation.*valid labels"):
        VRUNetEstimator(modalities=("box",), **TINY).fit(windows.X, y)
    y = SliceDict(**{k: v.copy() for k, v in windows.y.items()})
    y["distraction"][:] = -1
    with pytest.raises(ValueError, match="no known label"):
        VRUNetEstimator(modalities=("box",), **TINY).fit(windows.X, y)


@pytest.mark.parametrize("modalities", [("box", "context"), ("pose",)])
def test_mlp_decoder_reads_the_box_and_context_windows(modalities):
    """Its first layer takes the fused encoding, every frame's box motion and context features
    and the last frame's box place; the earlier frames' places do not reach it."""
    net = VRUNetModule(modalities, context_features=3, filters=4, hidden=8, head_hidden=4,
                       context_hidden=4, horizon=6, traj_decoder="mlp", traj_hidden=8,
                       obs_len=9)
    inputs = {k: v for k, v in _module_inputs().items() if k in (*modalities, "traj_scale")}
    fused = 8 + (4 if "context" in modalities else 0)  # box or pose encoding, context LSTM
    windows = 9 * (8 + 3) + 4 if "box" in modalities else 0  # 9 frames of motion, context
    assert net.traj_mlp[0][0].in_features == fused + windows
    assert net(**inputs)[5].shape == (6, 6, 4)
    if "box" in modalities:
        net.eval()
        moved = {**inputs, "box": inputs["box"].clone()}
        moved["box"][:, :-1, 8:] += 1.0
        windows_of = lambda x: torch.cat(net._traj_windows(x), 1)  # noqa: E731
        assert torch.equal(windows_of(moved), windows_of(inputs))
        moved["box"][:, -1, 8:] += 1.0
        assert not torch.equal(windows_of(moved), windows_of(inputs))
    assert not hasattr(net, "traj_decoder")
    with pytest.raises(ValueError, match="context input needs obs_len"):
        VRUNetModule(("box",), traj_decoder="mlp")
    with pytest.raises(ValueError, match="traj_decoder must be"):
        VRUNetModule(("box",), traj_decoder="gru")


@pytest.mark.parametrize("decoder", ["lstm", "mlp"])
def test_box_place_last_hides_the_earlier_places_from_the_box_encoder(decoder):
    """With box_place="last" no output depends on the places before the last frame; their
    motion features and the last place still count. The default reads every place."""
    inputs = {k: v for k, v in _module_inputs().items() if k in ("box", "traj_scale")}
    moved = {**inputs, "box": inputs["box"].clone()}
    moved["box"][:, :-1, 8:] += 1.0
    for place, reads_earlier in (("last", False), ("every", True)):
        torch.manual_seed(0)
        net = VRUNetModule(("box",), filters=4, hidden=8, head_hidden=4, horizon=5,
                           traj_decoder=decoder, traj_hidden=8, obs_len=9,
                           box_place=place).eval()
        with torch.no_grad():
            out, out_moved = net(**inputs), net(**moved)
            if reads_earlier:
                assert not torch.equal(out[5], out_moved[5])
            else:
                assert all(torch.equal(a, b) for a, b in zip(out, out_moved))
            for frames, cols in ((slice(None, -1), slice(None, 8)), (-1, slice(8, None))):
                other = {**inputs, "box": inputs["box"].clone()}
                other["box"][:, frames, cols] += 1.0
                assert not torch.equal(net(**other)[5], out[5])
    with pytest.raises(ValueError, match="box_place must be"):
        VRUNetModule(("box",), box_place="first")


def test_estimator_passes_box_place_to_its_module(windows):
    est = VRUNetEstimator(modalities=("box",), box_place="last", **TINY)
    assert est.fit(windows.X, windows.y).net_.module_.box_place == "last"


@pytest.mark.parametrize("decoder", ["lstm", "mlp"])
def test_box_stats_reach_the_heads_beside_the_box_encoding(decoder):
    """With box_stats every head reads the box encoding, then the batch-normalised
    statistics over time of the 12 box features (5 statistics each)."""
    inputs = {k: v for k, v in _module_inputs().items() if k in ("box", "traj_scale")}
    torch.manual_seed(0)
    net = VRUNetModule(("box",), filters=4, hidden=8, head_hidden=4, horizon=5,
                       traj_decoder=decoder, traj_hidden=8, obs_len=9, box_stats=True)
    net(**inputs)  # one training pass: the batch norm's running statistics move
    net.eval()
    seen = []
    net.heads[0].register_forward_hook(lambda module, args, out: seen.append(args[0]))
    with torch.no_grad():
        net(**inputs)
        expected = net.box_stats(temporal_stats(inputs["box"]))
    assert seen[0].shape == (6, 8 + 5 * 12)
    torch.testing.assert_close(seen[0][:, 8:], expected)
    assert VRUNetModule(("box",), filters=4, hidden=8).heads[0][0].in_features == 8


def test_estimator_passes_box_stats_to_its_module(windows):
    est = VRUNetEstimator(modalities=("box",), box_stats=True, **TINY)
    module = est.fit(windows.X, windows.y).net_.module_
    assert isinstance(module.box_stats, torch.nn.BatchNorm1d)
    assert est.predict_proba(windows.X)[0].shape == (len(windows), 2)


def test_mlp_decoder_learns_the_motion_better_than_constant_velocity():
    """Synthetic walkers, 30 training tracks: MSE_0.5 31 vs 40 (the LSTM decoder: 73)."""
    tracks = make_pedestrians(40, random_state=5)
    ws = SlidingWindow(10, 15, stride=4).transform(tracks)
    held_out = np.isin(ws.groups, np.unique(ws.groups)[::4])  # a quarter of the videos
    train, test = ws[~held_out], ws[held_out]
    est = VRUNetEstimator(modalities=("box",), tasks=(), traj_decoder="mlp", filters=8,
                          hidden=16, traj_hidden=64, lr=3e-3, lr_schedule="cosine",
                          batch_size=64, max_epochs=15, random_state=0).fit(train.X, train.y)
    mse = trajectory_errors(test.y["trajectory"], est.predict_trajectory(test.X))["mse_0.5"]
    cv = ConstantVelocity().fit(train.X, train.y)
    baseline = trajectory_errors(test.y["trajectory"], cv.predict_trajectory(test.X))["mse_0.5"]
    assert mse < baseline


def test_module_shapes_with_every_modality():
    net = VRUNetModule(MODS := ("pose", "box", "scene", "context"), context_features=3,
                       filters=4, hidden=8, head_hidden=4, scene_size=(16, 24),
                       scene_filters=(4, 4, 4, 4), scene_fc=(8,), horizon=6)
    out = net(box=torch.zeros(2, 9, 12), pose=torch.zeros(2, 9, 17, 3),
              scene=torch.zeros(2, 5, 16, 24), context=torch.zeros(2, 9, 3),
              traj_scale=torch.ones(2))
    assert net.modalities == MODS
    assert [o.shape for o in out] == [(2, 2), (2, 2), (2, 4), (2, 2), (2, 2), (2, 6, 4)]
    with pytest.raises(ValueError, match="'scene'"):
        net(box=torch.zeros(2, 9, 12), pose=torch.zeros(2, 9, 17, 3))
    with pytest.raises(ValueError, match="traj_scale"):
        net(box=torch.zeros(2, 9, 12), pose=torch.zeros(2, 9, 17, 3),
            scene=torch.zeros(2, 5, 16, 24), context=torch.zeros(2, 9, 3))


def _module_inputs(n=6, T=9):
    g = torch.Generator().manual_seed(0)
    pose = torch.rand(n, T, 17, 3, generator=g)
    pose[pose[..., 2] < 0.3] = 0.0  # missing keypoints are zeros
    return dict(box=torch.randn(n, T, 12, generator=g), pose=pose,
                scene=torch.rand(n, 5, 16, 24, generator=g),
                context=torch.rand(n, T, 3, generator=g),
                traj_scale=torch.rand(n, generator=g) + 0.5)


def _mirrored(inputs):
    full = {"box": None, "pose": None, "scene": None, "context": None, **inputs}
    return {**inputs, **{k: v for k, v in VRUNetModule._mirror(full).items() if k in inputs}}


@pytest.mark.parametrize("decoder", ["lstm", "mlp"])
def test_flip_average_makes_the_module_mirror_equivariant(decoder):
    net = VRUNetModule(("pose", "box", "scene", "context"), context_features=3, filters=4,
                       hidden=8, head_hidden=4, scene_size=(16, 24),
                       scene_filters=(4, 4, 4, 4), scene_fc=(8,), horizon=5,
                       traj_decoder=decoder, traj_hidden=8, obs_len=9, flip_average=True,
                       mirror_classes=(None, None, (0, 1, 3, 2), None, None)).eval()
    inputs = _module_inputs()
    with torch.no_grad():
        out, mirrored = net(**inputs), net(**_mirrored(inputs))
    # Gait, attention, distraction, crossing are unchanged by a mirror, orientation's
    # left and right swap, the trajectory mirrors.
    for i in (0, 1, 3, 4):
        torch.testing.assert_close(mirrored[i], out[i])
    torch.testing.assert_close(mirrored[2], out[2][:, [0, 1, 3, 2]])
    torch.testing.assert_close(mirrored[5], mirror_trajectory(out[5]))
    net.flip_average = False
    with torch.no_grad():
        plain = net(**inputs)
    assert not torch.allclose(plain[5], out[5])


def test_prediction_calls_the_module_as_skorch_did_and_reads_flip_average(scene_windows):
    X, y = scene_windows.X, scene_windows.y
    net = VRUNetEstimator(**TINY, flip_average=True).fit(X, y)
    inputs, _ = net._prepare(X, reset=False, need_box=True)
    assert len(inputs["box"]) > net.batch_size  # several batches
    through_skorch = net.net_.forward(inputs, training=False)  # the module's flip_average
    for old, new in zip(through_skorch, net._forward(inputs)):
        np.testing.assert_allclose(new, old.numpy(), rtol=1e-5, atol=1e-6)
    averaged = net.predict_all(X)["trajectory"]
    one_pass = net.set_params(flip_average=False).predict_all(X)["trajectory"]
    assert not np.allclose(one_pass, averaged)
    assert np.allclose(net.set_params(flip_average=True).predict_all(X)["trajectory"], averaged)


def test_flip_mirrors_a_random_half_of_a_training_batch():
    net = VRUNetModule(("pose", "box"), filters=4, hidden=8, head_hidden=4, horizon=5,
                       flip=True, mirror_classes=(None, None, (0, 1, 3, 2), None, None))
    inputs = {k: v for k, v in _module_inputs(n=64).items() if k in ("pose", "box",
                                                                     "traj_scale")}
    torch.manual_seed(0)
    flipped = net(**inputs)
    net.flip = False
    plain = net(**inputs)
    *logits, traj = net(**_mirrored(inputs))
    back = net._unmirror(logits, traj)
    # Each window's outputs are its own or its mirror's, mapped back; about half mirrored.
    same = torch.isclose(flipped[5], plain[5]).flatten(1).all(1)
    mirror = torch.isclose(flipped[5], back[5], atol=1e-6).flatten(1).all(1)
    assert bool((same ^ mirror).all()) and 16 < int(mirror.sum()) < 48
    torch.testing.assert_close(flipped[2][mirror], back[2][mirror])


@pytest.mark.parametrize("shape", [False, True])
def test_box_features_mirror_with_mirror_box_features(windows, shape):
    box = np.asarray(windows.X["box"], dtype=np.float64)
    before = box.copy()
    feats = box_features(box, (1920, 1080), shape)
    assert np.array_equal(box, before) and feats.shape[2] == (14 if shape else 12)
    # Standardised features of the mirrored windows are the mirrored standardised ones.
    mean, scale = mirror_standardisation(feats)
    mirrored = box_features(mirror_boxes(box, 1920), (1920, 1080), shape)
    expected = mirror_box_features(torch.from_numpy((feats - mean) / scale)).numpy()
    np.testing.assert_allclose((mirrored - mean) / scale, expected, atol=1e-9)


def test_box_shape_features_are_the_aspect_ratio_and_the_log_height_change():
    box = np.array([[[100., 200., 140., 300.], [100., 190., 150., 310.]]])
    feats = box_features(box, (1920, 1080), shape=True)
    np.testing.assert_allclose(feats[0, :, 8], [0.4, 50 / 120])
    np.testing.assert_allclose(feats[0, :, 9], [0.0, np.log(1.2)])
    np.testing.assert_array_equal(feats[..., 10:], box_features(box, (1920, 1080))[..., 8:])


def test_a_fitted_estimator_reads_the_box_features_it_was_fitted_with(windows):
    est = VRUNetEstimator(modalities=("box",), box_shape=True, **TINY).fit(windows.X,
                                                                           windows.y)
    before = est.predict_all(windows.X)
    after = est.set_params(box_shape=False).predict_all(windows.X)
    np.testing.assert_array_equal(after["trajectory"], before["trajectory"])
    assert len(est.box_mean_) == 14


@pytest.mark.parametrize("decoder", ["lstm", "mlp"])
@pytest.mark.parametrize("shape", [False, True])
def test_estimator_predictions_of_mirrored_windows_are_mirrored(windows, decoder, shape):
    est = VRUNetEstimator(modalities=("pose", "box"), traj_decoder=decoder, traj_hidden=8,
                          flip_average=True, box_shape=shape, box_stats=shape,
                          box_place="last" if shape else "every",
                          **TINY).fit(windows.X, windows.y)
    mirrored = flip_horizontal(windows)
    out, back = est.predict_all(windows.X), est.predict_all(mirrored.X)
    np.testing.assert_allclose(mirror_boxes(back["trajectory"], 1920), out["trajectory"],
                               atol=1e-3, rtol=1e-4)  # float32 rounding of ~1000 px
    orientation = list(est.tasks_).index("orientation")
    np.testing.assert_allclose(back["proba"][orientation][:, [0, 1, 3, 2]],
                               out["proba"][orientation], atol=1e-5)
    np.testing.assert_allclose(back["proba"][0], out["proba"][0], atol=1e-5)


def test_scene_shared_by_a_frame_is_encoded_once():
    net = VRUNetModule(("scene",), filters=4, hidden=8, head_hidden=4, scene_size=(16, 24),
                       scene_filters=(4, 4, 4, 4), scene_fc=(8,), horizon=0).eval()
    seen = []
    net.encoders["scene"].register_forward_hook(lambda m, i, o: seen.append(len(i[0])))
    masks = torch.rand(2, 5, 16, 24)
    scene = masks[[0, 0, 1, 0, 1]]
    ids = torch.tensor([3, 3, 8, 3, 8])
    with torch.no_grad():
        shared = net(scene=scene, scene_id=ids)
        alone = net(scene=scene)
    assert seen == [2, 5]
    for a, b in zip(shared, alone):
        assert torch.allclose(a, b, atol=1e-6)


def test_pose_features_are_body_relative_and_mirror_with_mirror_pose(windows):
    pose = np.asarray(windows.X["pose"], dtype=np.float64)
    before = pose.copy()
    feats = pose_features(pose)
    assert np.array_equal(pose, before)
    seen = pose[..., 2] > 0
    assert (~seen).any() and np.all(feats[~seen] == 0) and np.all(feats[..., 2] == seen)
    # The same pose nearer (twice the size) elsewhere in the image.
    moved = pose.copy()
    moved[..., :2] = moved[..., :2] * 2 + [300.0, -40.0]
    np.testing.assert_allclose(pose_features(moved), feats, atol=1e-12)
    # Standardised features of the mirrored windows are the mirrored standardised ones.
    mean, scale = pose_standardisation(feats)
    mirrored = pose_features(np.asarray(flip_horizontal(windows).X["pose"], dtype=np.float64))
    expected = mirror_pose(torch.from_numpy(standardise_pose(feats, mean, scale))).numpy()
    np.testing.assert_allclose(standardise_pose(mirrored, mean, scale), expected,
                               atol=1e-3)  # float32 input


def test_pose_features_of_windows_with_too_few_keypoints_are_zeros():
    pose = np.zeros((2, 3, 17, 3))
    pose[1, :, 4] = [100.0, 200.0, 1.0]  # one visible keypoint per frame
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        feats = pose_features(pose)
        mean, scale = pose_standardisation(feats)
    assert np.all(feats[..., :2] == 0) and np.all(feats[1, :, 4, 2] == 1)
    assert np.all(np.isfinite(mean)) and np.all(scale > 0)


def test_distinct_windows_is_exact():
    rng = np.random.default_rng(0)
    base = rng.integers(0, 5, (3, 4, 6, 8), dtype=np.uint8)
    near = base[0].copy()
    near[3, 5, 7] ^= 1  # differs in one pixel only
    masks = np.stack([base[0], base[1], base[0], near, base[2], base[1]])
    first, inverse = _distinct_windows(masks)
    assert len(first) == 4
    assert np.array_equal(inverse, [0, 1, 0, 2, 3, 1])
    assert np.array_equal(masks[first][inverse], masks)
    shared = np.broadcast_to(base[0], (5,) + base[0].shape)
    first, inverse = _distinct_windows(shared)
    assert len(first) == 1 and np.array_equal(inverse, np.zeros(5))


def test_scene_modality_end_to_end(scene_windows):
    est = VRUNetEstimator(modalities=("pose", "box", "scene", "context"), **TINY)
    est.fit(scene_windows.X, scene_windows.y)
    out = est.predict_all(scene_windows.X)
    assert out["trajectory"].shape[0] == len(scene_windows)
    again = pickle.loads(pickle.dumps(est)).predict_all(scene_windows.X)
    assert np.array_equal(again["labels"], out["labels"])


def test_bfloat16_inference_is_close_to_float32(fitted, windows):
    fast = pickle.loads(pickle.dumps(fitted)).set_params(inference_dtype="bfloat16")
    if not bfloat16_runs_on("cpu"):
        with pytest.warns(UserWarning, match="cannot run an LSTM in bfloat16"):
            b = fast.predict_all(windows.X)
        assert np.array_equal(b["trajectory"], fitted.predict_all(windows.X)["trajectory"])
        pytest.skip("this CPU runs no bfloat16 LSTM: checked the float32 fallback only")
    a, b = fitted.predict_all(windows.X), fast.predict_all(windows.X)
    assert b["trajectory"].dtype == np.float64
    assert not np.array_equal(a["trajectory"], b["trajectory"])
    assert np.abs(a["trajectory"] - b["trajectory"]).max() < 10
    for p, q in zip(a["proba"], b["proba"]):
        assert np.abs(p - q).max() < 0.05


def test_pose_branch_learns_distraction_from_the_arms():
    # Keypoints in image coordinates left the arms' movements a few thousandths of the
    # input's range: this network then scored the share of positives (AP 0.18 here).
    windows = SlidingWindow(15, 0, stride=5)
    train = windows.transform(make_pedestrians(60, random_state=21))
    test = windows.transform(make_pedestrians(30, random_state=22))
    net = VRUNetEstimator(modalities=("pose",), tasks=("distraction",), traj_weight=0.0,
                          filters=32, hidden=32, lr=1e-3, max_epochs=8, batch_size=64,
                          random_state=0).fit(train.X, train.y)
    y = test.y["distraction"]
    ap = task_average_precision("distraction", y, net.predict_proba(test.X)[0])
    assert np.mean(y[y >= 0] == 1) < 0.25 and ap > 0.5


def test_missing_context_is_absent_never_a_value(windows):
    """-1 encodes as no code at all; context_dropout trains for windows without any."""
    est = VRUNetEstimator(modalities=("box", "context"), **TINY).fit(windows.X, windows.y)
    assert all(-1 not in c for c in est.context_categories_) and est.context_absent_seen_
    none = SliceDict(**{**windows.X, "context": np.full_like(windows.X["context"], -1)})
    assert est.predict_proba(none)[0].shape == (len(windows), 2)
    strict = VRUNetEstimator(modalities=("box", "context"), context_dropout=0.0,
                             **TINY).fit(windows.X, windows.y)
    with pytest.raises(ValueError, match="no context .* refit with context_dropout"):
        strict.predict(none)
    with pytest.raises(ValueError, match="unknown \\(-1\\) in every training window"):
        VRUNetEstimator(modalities=("box", "context"), **TINY).fit(none, windows.y)


def test_domain_is_recorded_and_box_places_follow_each_window_image(fitted, windows):
    assert fitted.fps_ == 30.0 and fitted.image_size_ == (1920, 1080)
    with pytest.raises(ValueError, match="at 30 fps, but X is at 10 fps"):
        fitted.predict(SliceDict(**{**windows.X, "fps": np.full(len(windows), 10.0)}))
    # The same windows in an image half the size (boxes and keypoints halved) give the
    # same probabilities and half the paths: places are fractions of each window's image.
    half = {**windows.X, "box": windows.X["box"] / 2, "image_size": windows.X["image_size"] // 2}
    half["pose"] = windows.X["pose"].copy()
    half["pose"][..., :2] /= 2
    half = SliceDict(**half)
    for p, q in zip(fitted.predict_proba(half), fitted.predict_proba(windows.X)):
        np.testing.assert_allclose(p, q, atol=1e-5)
    np.testing.assert_allclose(fitted.predict_trajectory(half),
                               fitted.predict_trajectory(windows.X) / 2, atol=1e-3)


def test_evaluation_decodes_as_the_exported_lstm_does(monkeypatch):
    """Outside training and export, the LSTM decoder runs through ``repeated_input_lstm``;
    its outputs are the ``nn.LSTM`` ones an exported graph computes."""
    net = VRUNetModule(("pose", "box", "scene", "context"), context_features=3, filters=4,
                       hidden=8, head_hidden=4, scene_size=(16, 24),
                       scene_filters=(4, 4, 4, 4), scene_fc=(8,), horizon=5, lstm_layers=2,
                       obs_len=9).eval()
    inputs = _module_inputs()
    with torch.no_grad():
        fast = net(**inputs)
        monkeypatch.setattr(torch.onnx, "is_in_onnx_export", lambda: True)
        exported = net(**inputs)
    for a, b in zip(fast, exported):
        torch.testing.assert_close(a, b, atol=1e-6, rtol=1e-5)
