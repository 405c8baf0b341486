"""Crossing prediction on JAAD under the WACV 2021 protocol, next to the published models.

The protocol of Kotseruba et al., "Benchmark for Evaluating Pedestrian Action
Prediction" (WACV 2021), as ``SlidingWindow.crossing_benchmark()`` cuts it:
16 observed frames ending 30-60 frames before the crossing event, one label
per track, the default split. Models see only what JAAD gives us here
(boxes, the per-frame traffic annotations, the ego-vehicle's action; no
images, no pose), in two regimes: ``deployable`` (what an onboard system
observes) and ``annotated`` (plus the crossing-location attributes, JAAD_beh
only: on JAAD_all only behaviour pedestrians have attributes, so they would
reveal the label). ``vrufeat.leakage.check_inputs`` refuses every input that
leaks the label. Train fits, val selects hyper-parameters, test is scored
once; decisions at thresholds chosen on val (and, as the bound of any threshold, on test)
are scored next to each model's own. The cheap models are also scored by grouped CV over
the train and val videos, so that the goals can be judged on more videos than test's. The
figures: test ROC curves and the mean P(crossing) by frames to the event. ``--quick``
scores val instead, for development. ``--dataset pie`` runs the same models on PIE
(``load_pie``, its set split, PIE's overlap 0.6) next to PCPA's published PIE figures;
without PIE's annotations it says where to put them and exits.

Usage: python -m benchmarks.jaad_crossing [--archive PATH] [--seeds N] [--quick]
       [--dataset pie [--pie PATH]]
"""

import time
from pathlib import Path

import numpy as np

from skorch.helper import SliceDict
from sklearn.dummy import DummyClassifier
from sklearn.ensemble import HistGradientBoostingClassifier, VotingClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import balanced_accuracy_score, f1_score, roc_auc_score
from sklearn.model_selection import GroupKFold
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import FunctionTransformer, StandardScaler

from benchmarks import _pie
from benchmarks._common import JAAD_ARCHIVE, Run, parser
from benchmarks._report import (diagonal_line, figure_legend, legend_below, markdown_table,
                                write_figure, write_results, write_section)
from vrufeat.boxes import BoxFeatures
from vrufeat.datasets import CONTEXT, load_jaad
from vrufeat.leakage import ANNOTATED, select_inputs
from vrufeat.metrics import (best_threshold, crossing_scores, threshold_metrics,
                             track_bootstrap)
from vrufeat.motion import attribute_columns, motion_features, trend_features
from vrufeat.scene import SceneContextEncoder
from vrufeat.temporal import TemporalPooling
from vrufeat.windows import SlidingWindow, WindowSet


NAME = "jaad_crossing"
#: (subset, regime) pairs that are run; the annotated regime exists on JAAD_beh only.
RUNS = (("all", "deployable"), ("beh", "deployable"), ("beh", "annotated"))
METRICS = ("acc", "balanced_acc", "auc", "auc_rounded", "f1", "precision", "recall")
#: Published figures (Acc, AUC on rounded scores, F1) as DESIGN.md section 5 gives them.
#: Static, ATGC, SingleRNN, C3D and I3D are left out: their figures could not be found.
PUBLISHED = (
    ("PCPA", "all", "images, boxes, pose, speed", 0.85, 0.86, 0.68),
    ("SFRNN", "all", "images, boxes, pose, speed", 0.84, 0.84, 0.65),
    ("PCPA", "beh", "images, boxes, pose, speed", 0.58, 0.50, 0.71),
    ("MultiRNN", "beh", "images, boxes, pose, speed", 0.61, 0.50, 0.74),
    ("Pedestrian Graph+", "beh", "images, pose, boxes", 0.70, 0.70, 0.76),
)
#: Deployable-regime goals of issue 6: (subset, metric, threshold).
#: PCPA on PIE (WACV 2021; Acc, AUC on rounded scores, F1), and where it was checked: these
#: were written from memory of the paper's table, and no source here confirms them.
PUBLISHED_PIE = (("PCPA", "pie", "images, boxes, pose, speed", 0.87, 0.86, 0.77, "unverified"),)
#: PIE's runs: every PIE pedestrian has attributes and behaviour labels, so JAAD_beh's rules.
RUNS_PIE = (("beh", "deployable"), ("beh", "annotated"))
GOALS = (("all", "auc_rounded", 0.88), ("all", "f1", 0.75),
         ("beh", "auc_rounded", 0.75), ("beh", "f1", 0.83))
GOALS_BY = {s: {m: g for s2, m, g in GOALS if s2 == s} for s, _, _ in GOALS}


# -- data ------------------------------------------------------------------------------
def load_windows(tracks, regime, dataset="jaad"):
    """Cut ``tracks`` with the crossing protocol, with the attributes of ``regime``."""
    attributes = ANNOTATED if regime == "annotated" else ()
    return SlidingWindow.crossing_benchmark(attributes=attributes,
                                            dataset=dataset).transform(tracks)


#: Raw inputs of each regime (``vrufeat.leakage`` names): boxes and context columns.
REGIME_INPUTS = {"deployable": ("box",) + tuple(CONTEXT),
                 "annotated": ("box",) + tuple(CONTEXT) + ANNOTATED}
#: PIE has no ego action (``vehicle``) nor ``designated``: all -1, left out.
REGIME_INPUTS_PIE = {k: tuple(n for n in v if n not in ("vehicle", "designated"))
                     for k, v in REGIME_INPUTS.items()}


def window_facts(ws, tracks):
    """Per-window facts for the analysis only (never model inputs).

    ``tte``: frames from the last observed frame to the event; ``crossing_now``:
    the pedestrian's own crossing label is 1 in an observed frame;
    ``behaviour``: a JAAD behaviour pedestrian (has attributes);
    ``signalised`` / ``designated``: 1, 0, or -1 where not annotated.
    """
    pieces = {}
    for track in tracks:
        pieces.setdefault(track.key, []).append(track)
    n, T = len(ws), ws.X["box"].shape[1]
    facts = {k: np.full(n, -1, dtype=np.int64) for k in
             ("tte", "crossing_now", "behaviour", "signalised", "designated")}
    for i, (video, ped, t) in enumerate(zip(ws.meta["video_id"], ws.meta["ped_id"],
                                            ws.meta["t"])):
        track = next(p for p in pieces[(str(video), str(ped))] if t in p.frames)
        a = track.attributes
        point = a.get("crossing_point", -1)
        event = point if point is not None and point >= 0 else track.frames[-3]
        pos = np.flatnonzero((track.frames > t - T) & (track.frames <= t))
        facts["tte"][i] = event - t
        facts["crossing_now"][i] = int((track.labels["crossing"][pos] == 1).any())
        facts["behaviour"][i] = int(bool(a))
        if "signalized" in a:
            facts["signalised"][i] = int(a["signalized"] in ("S", "CS"))
        if "designated" in a:
            facts["designated"][i] = int(a["designated"] == "D")
    return facts


# -- features ----------------------------------------------------------------------------
def pooled_features(X, context_names):
    """The simple baseline: pooled ``BoxFeatures`` and pooled ``SceneContextEncoder``.

    ``(n, 16, 4)`` boxes become 8 features per frame, summarised by mean, std,
    min, max and mean change; the scene encoding (traffic light or sign,
    crosswalk, ego-vehicle action one-hot; wide road with ``num_lanes``) by its
    mean and last value; annotated attributes are appended.
    """
    box = BoxFeatures().fit_transform(X)
    features = ["traffic_light_or_sign", "crosswalk", "vehicle"]
    if "num_lanes" in context_names:
        features.append("wide_road")
    scene = SceneContextEncoder(features=tuple(features),
                                columns=context_names).fit_transform(X)
    return np.hstack([TemporalPooling().fit_transform(box),
                      TemporalPooling(stats=("mean", "last")).fit_transform(scene),
                      attribute_columns(X["context"], context_names)])


# -- models ------------------------------------------------------------------------------
class Model:
    """A benchmark entry: how to build, fit and score one estimator.

    Parameters
    ----------
    name, inputs : str
        Row label and a description of what it reads.
    build : callable
        ``build(context_names, seed, params) -> estimator``.
    grid : list of dict
        Hyper-parameters tried on val (the first seed); one dict: none tried.
    fixed : dict
        Hyper-parameters passed to every build (e.g. fewer iterations for ``--quick``).
    seeded : bool
        Whether ``seed`` changes the fit (else one fit stands for every seed).
    y_mapping : bool
        Fit with ``y`` as the ``WindowSet.y`` mapping instead of the label array.
    groups_to : tuple of str
        Pipeline steps whose ``fit`` gets the train windows' groups (the videos).
    val_early_stopping : bool
        Pass the val windows as ``X_val, y_val``: early stopping on the val split.
    """

    def __init__(self, name, inputs, build, grid=({},), fixed=None, seeded=True,
                 y_mapping=False, groups_to=(), val_early_stopping=False):
        self.name, self.inputs, self._build = name, inputs, build
        self.grid, self.fixed = list(grid), dict(fixed or {})
        self.seeded, self.y_mapping = seeded, y_mapping
        self.groups_to, self.val_early_stopping = tuple(groups_to), val_early_stopping

    def build(self, names, seed, params):
        """A new estimator for context columns ``names``, ``seed`` and grid ``params``."""
        return self._build(names, seed, {**self.fixed, **params})

    def fit(self, est, X, ws, val=None):
        """Fit ``est`` on windows ``X`` and the crossing labels of ``ws`` (val: ``(X, ws)``)."""
        kwargs = {f"{step}__groups": ws.groups for step in self.groups_to}
        if self.val_early_stopping:
            kwargs.update(X_val=val[0], y_val=self._labels(val[1]))
        return est.fit(X, self._labels(ws), **kwargs)

    def _labels(self, ws):
        if self.y_mapping:
            return SliceDict(crossing=ws.y["crossing"], gait=ws.y["gait"])
        return ws.y["crossing"]

    @staticmethod
    def proba(est, X):
        """P(crossing) of every window."""
        p = est.predict_proba(X)
        p = p[0] if isinstance(p, list) else p
        return np.asarray(p, dtype=np.float64)[:, 1]

    @staticmethod
    def predict(est, X):
        """The estimator's own class-weighted decision (its ``predict``), 0 or 1."""
        return np.asarray(est.predict(X)).reshape(len(X["box"]), -1)[:, 0].astype(int)


def _always_crossing(names, seed, params):
    return DummyClassifier(strategy="constant", constant=1)


def _baseline_gbm(names, seed, params):
    return make_pipeline(
        FunctionTransformer(pooled_features, kw_args={"context_names": names}),
        HistGradientBoostingClassifier(class_weight="balanced", max_bins=_BINS,
                                       random_state=seed, **params))


#: Bins of the boosted trees: with class weights, scikit-learn bins every feature by
#: weighted percentiles, whose cost grows with the bins (255 bins: seconds per fit).
_BINS = 63


def _gbm(seed, params):
    # Leaves of at least 80 windows: a track gives about 10 overlapping windows.
    return HistGradientBoostingClassifier(**{
        "class_weight": "balanced", "max_bins": _BINS, "learning_rate": 0.05, "max_iter": 200,
        "min_samples_leaf": 80, "l2_regularization": 1.0, "max_features": 0.5,
        "random_state": seed, **params})


def _logistic(params):
    return make_pipeline(StandardScaler(), LogisticRegression(
        class_weight="balanced", max_iter=3000, **params))


def _motion_gbm(names, seed, params):
    return make_pipeline(
        FunctionTransformer(motion_features, kw_args={"context_names": names}),
        _gbm(seed, params))


def motion_trend_features(X, context_names):
    """``motion_features`` then ``trend_features`` (``vrufeat.motion``), one row per window."""
    return np.hstack([motion_features(X, context_names), trend_features(X, context_names)])


def _trend_gbm(names, seed, params):
    # Unweighted, larger and more regularised trees, chosen by 5-fold CV on train + val
    # with videos kept whole: F1 of the rarer positives gains from unweighted probabilities.
    return make_pipeline(
        FunctionTransformer(motion_trend_features, kw_args={"context_names": names}),
        _gbm(seed, {"class_weight": None, "max_leaf_nodes": 31, "l2_regularization": 10.0,
                    **params}))


def _motion_logistic(names, seed, params):
    return make_pipeline(
        FunctionTransformer(motion_features, kw_args={"context_names": names}),
        _logistic(params))


def _motion_vote(names, seed, params):
    gbm = {k: v for k, v in params.items() if k != "C"}
    return make_pipeline(
        FunctionTransformer(motion_features, kw_args={"context_names": names}),
        VotingClassifier([("logistic", _logistic({"C": params["C"]})),
                          ("gbm", _gbm(seed, {"max_leaf_nodes": 7, **gbm}))], voting="soft"))


def _crossing_svm(names, seed, params):
    from estimators import ActionStates, AttributeStates, CrossingSVM

    gait = make_pipeline(BoxFeatures(), TemporalPooling(), StandardScaler(),
                         LogisticRegression(class_weight="balanced", max_iter=2000))
    features = ["traffic_light_or_sign", "crosswalk", "vehicle"]
    if "num_lanes" in names:
        features.append("wide_road")
    context = [SceneContextEncoder(features=tuple(features), columns=names)]
    if set(ANNOTATED) & set(names):
        context.append(AttributeStates(context_names=names))
    return make_pipeline(ActionStates(gait=gait, context=context, window=8),
                         CrossingSVM(class_weight="balanced", **params))


def _vrunet(names, seed, params):
    from estimators import VRUNetEstimator

    return VRUNetEstimator(**{
        "modalities": ("box", "context"), "tasks": ("crossing",), "traj_weight": 0.0,
        "class_weight": "balanced", "lr": 1e-3, "max_epochs": 40, "lr_schedule": None,
        "early_stopping": True, "patience": 4,
        "filters": 32, "hidden": 32, "head_hidden": 32, "context_hidden": 16,
        "dropout": 0.2, "flip_average": True, "random_state": seed, **params})


#: The one model fitted without class weights (its own decision is the unweighted 0.5).
TREND_GBM = "HGB on box-motion + trend features, no class weights"


def models(quick=False):
    """The benchmark's models; those whose estimators are not importable are left out.

    ``quick`` trains the boosted trees for 20 iterations and the network for 2 epochs.
    """
    iters = {"max_iter": 20} if quick else {}
    found = [
        Model("always crossing", "none", _always_crossing, seeded=False),
        Model("HGB on pooled BoxFeatures + SceneContextEncoder", "boxes, context",
              _baseline_gbm, fixed=iters),
        Model("HGB on box-motion + ego-vehicle features", "boxes, context", _motion_gbm,
              grid=[{"max_leaf_nodes": 7}, {"max_leaf_nodes": 15}], fixed=iters),
        Model(TREND_GBM, "boxes, context", _trend_gbm, fixed=iters),
        Model("logistic regression on box-motion + ego-vehicle features", "boxes, context",
              _motion_logistic, grid=[{"C": 0.03}, {"C": 0.3}], seeded=False),
        Model("soft vote of that logistic regression and HGB", "boxes, context",
              _motion_vote, grid=[{"C": 0.03}, {"C": 0.3}], fixed=iters),
    ]
    try:
        from estimators import ActionStates, CrossingSVM  # noqa: F401
        found.append(Model("CrossingSVM on box-based action states + scene context",
                           "boxes, context", _crossing_svm, seeded=False, y_mapping=True,
                           groups_to=("actionstates", "crossingsvm")))
    except ImportError:
        pass
    try:
        from estimators import VRUNetEstimator  # noqa: F401
        found.append(Model("VRUNetEstimator (box + context incl. vehicle action)",
                           "boxes, context", _vrunet, fixed={"max_epochs": 2} if quick else None,
                           y_mapping=True, val_early_stopping=True))
    except ImportError:
        pass
    return found


# -- evaluation --------------------------------------------------------------------------
#: Test scores at thresholds chosen on val (``*_val_thr``) and, as an upper bound for the
#: analysis only, on test itself (``*_oracle``): the rounded AUC at the threshold that
#: maximises balanced accuracy, F1 at the one that maximises F1, and ``joint_margin_oracle``
#: (with ``thr_joint``) the most both goals can be beaten by at one threshold.
TUNED = ("auc_rounded_val_thr", "f1_val_thr", "thr_auc_rounded", "thr_f1",
         "auc_rounded_oracle", "f1_oracle", "joint_margin_oracle", "thr_joint")


def joint_margin(y, p, goals):
    """The best threshold for both goals at once: ``max_t min(BA_t - goal, F1_t - goal)``.

    ``goals`` maps ``"auc_rounded"`` (balanced accuracy) and ``"f1"`` to their goals.
    Every threshold of ``vrufeat.metrics.threshold_metrics`` is tried (predict 1 where
    ``p >= t``); returns
    ``(margin, t)``: a negative margin means no threshold reaches both.

    Examples
    --------
    >>> import numpy as np
    >>> y, p = np.array([0, 0, 1, 1]), np.array([0.1, 0.6, 0.4, 0.9])
    >>> joint_margin(y, p, {"auc_rounded": 0.7, "f1": 0.7})
    (0.050000000000000044, 0.4)
    """
    thr, metrics = threshold_metrics(y, p)
    margin = np.minimum(metrics["balanced_accuracy"] - goals["auc_rounded"],
                        metrics["f1"] - goals["f1"])
    best = int(np.argmax(margin))
    return float(margin[best]), float(thr[best])


def tuned_scores(y_val, p_val, y, p, goals):
    """Scores of test probabilities ``p`` at thresholds chosen on val (and on test).

    ``goals``: the subset's goals, for the joint bound (:func:`joint_margin`).
    """
    test_both = len(np.unique(y)) == 2
    out = {}
    out["joint_margin_oracle"], out["thr_joint"] = (joint_margin(y, p, goals) if test_both
                                                    else (np.nan, np.nan))
    for key, metric, score in (("auc_rounded", "balanced_accuracy", balanced_accuracy_score),
                               ("f1", "f1", f1_score)):
        if len(np.unique(y_val)) < 2 or not test_both:
            out.update({f"{key}_val_thr": np.nan, f"thr_{key}": np.nan,
                        f"{key}_oracle": np.nan})
            continue
        t = best_threshold(y_val, p_val, metric)
        out[f"{key}_val_thr"] = score(y, p >= t)
        out[f"thr_{key}"] = t
        out[f"{key}_oracle"] = score(y, p >= best_threshold(y, p, metric))
    return out


def group_scores(y, pred, facts):
    """Balanced accuracy by time to event and scene; recall of positives by crossing state."""
    def bacc(mask):
        if mask.sum() == 0 or len(np.unique(y[mask])) < 2:
            return np.nan
        return balanced_accuracy_score(y[mask], pred[mask])

    def recall(mask):
        mask = mask & (y == 1)
        return pred[mask].mean() if mask.any() else np.nan

    tte, beh = facts["tte"], facts["behaviour"] == 1
    return {
        "bacc_tte_30_45": bacc(tte <= 45), "bacc_tte_46_60": bacc(tte > 45),
        "bacc_behaviour_peds": bacc(beh),
        "bacc_signalised": bacc(facts["signalised"] == 1),
        "bacc_not_signalised": bacc(facts["signalised"] == 0),
        "bacc_designated": bacc(facts["designated"] == 1),
        "bacc_not_designated": bacc(facts["designated"] == 0),
        "recall_not_yet_crossing": recall(facts["crossing_now"] == 0),
        "recall_already_crossing": recall(facts["crossing_now"] == 1),
    }


def evaluate(model, data, subset, regime, seeds, n_boot=200):
    """Fit ``model`` on train, select on val, score test once per seed; one result row."""
    (Xtr, wtr), (Xva, wva), (Xte, wte) = data["train"], data["val"], data["test"]
    names = data["context_names"]
    yva, yte = wva.y["crossing"], wte.y["crossing"]
    start = time.perf_counter()
    params, first = model.grid[0], None
    if len(model.grid) > 1:  # hyper-parameters by val AUC, with the first seed
        fitted = [model.fit(model.build(names, seeds[0], p), Xtr, wtr, (Xva, wva))
                  for p in model.grid]
        best = int(np.argmax([roc_auc_score(yva, model.proba(e, Xva)) for e in fitted]))
        params, first = model.grid[best], fitted[best]
    per_seed, groups, preds, tuned, probas = [], [], [], [], []
    for i, seed in enumerate(seeds if model.seeded else seeds[:1]):
        est = first if i == 0 and first is not None else model.fit(
            model.build(names, seed, params), Xtr, wtr, (Xva, wva))
        p, pred = model.proba(est, Xte), model.predict(est, Xte)
        per_seed.append(crossing_scores(yte, p, pred))
        preds.append(pred)
        probas.append(p)
        groups.append(group_scores(yte, pred, data["facts"]))
        tuned.append(tuned_scores(yva, model.proba(est, Xva), yte, p, GOALS_BY[subset]))
    row = {"model": model.name, "subset": subset, "regime": regime,
           "inputs": model.inputs + (", " + ", ".join(ANNOTATED)
                                     if regime == "annotated" and model.inputs != "none"
                                     else ""),
           "params": params, "seeds": len(per_seed), "deterministic": not model.seeded}
    for key in METRICS:
        values = np.array([s[key] for s in per_seed], dtype=np.float64)
        row[key] = float(np.mean(values))
        row[f"{key}_std"] = float(np.std(values))
    for key in TUNED:
        values = np.array([s[key] for s in tuned], dtype=np.float64)
        row[key] = float(np.mean(values))
        row[f"{key}_std"] = float(np.std(values))
    tracks = np.array([f"{v}/{p}" for v, p in zip(wte.meta["video_id"], wte.meta["ped_id"])])
    row["auc_rounded_boot_std"], row["f1_boot_std"] = track_bootstrap(
        yte, preds[0], tracks, n_boot)
    row["groups"] = {k: float(np.nanmean([g[k] for g in groups]))
                     if not all(np.isnan(g[k]) for g in groups) else None
                     for k in groups[0]}
    row["fit_s"] = time.perf_counter() - start
    # For the figures only (not written to the JSON): the first seed's test scores.
    row["_test"] = {"y": yte, "proba": probas[0], "pred": preds[0], "tte": data["facts"]["tte"]}
    return row


def prepare(splits, subset, regime, quick=False, dataset="jaad"):
    """Windows, inputs and analysis facts of every split for one (subset, regime) run."""
    data = {}
    for split, tracks in splits.items():
        ws = load_windows(tracks, regime, dataset)
        if quick:
            ws = ws[np.flatnonzero(_every_third_track(ws))]
        inputs = (REGIME_INPUTS_PIE if dataset == "pie" else REGIME_INPUTS)[regime]
        X, names = select_inputs(ws, inputs, subset, regime)
        data[split] = (X, ws)
        data["context_names"] = names
        if split == "test":
            data["facts"] = window_facts(ws, tracks)
    return data


#: Models scored by grouped CV over the train + val videos (the cheap ones).
CV_MODELS = (TREND_GBM, "HGB on box-motion + ego-vehicle features",
             "logistic regression on box-motion + ego-vehicle features",
             "soft vote of that logistic regression and HGB")
CV_FOLDS = 5


def train_and_val(data):
    """The train and val windows of :func:`prepare`'s ``data`` in one ``(X, WindowSet)``."""
    (Xtr, wtr), (Xva, wva) = data["train"], data["val"]
    return (SliceDict(**{k: np.concatenate([Xtr[k], Xva[k]]) for k in Xtr}),
            WindowSet.concat([wtr, wva]))


def grouped_cv(model, X, ws, context_names, subset, params, seed=0, n_folds=CV_FOLDS):
    """Scores of ``model`` by ``GroupKFold`` over the videos of ``ws`` (:func:`train_and_val`).

    Each fold fits ``model`` with ``params`` on the other videos' windows and
    scores the held-out windows: AUC, the model's own decision's balanced
    accuracy and F1, and the subset's joint goal margin at the fold's best
    threshold (:func:`joint_margin`; chosen on the fold itself, so a bound).
    Five folds hold out about five times as many videos as val, so that the
    goals can be judged on more videos than the test split's.

    Returns
    -------
    dict
        ``{metric: per-fold list}`` for ``auc``, ``balanced_acc``, ``f1``,
        ``joint_margin_oracle``.
    """
    y, groups = ws.y["crossing"], np.asarray(ws.groups)
    out = {k: [] for k in ("auc", "balanced_acc", "f1", "joint_margin_oracle")}
    for train, test in GroupKFold(n_folds).split(y, groups=groups):
        est = model.fit(model.build(context_names, seed, params), X[train], ws[train])
        p, pred = model.proba(est, X[test]), model.predict(est, X[test])
        both = len(np.unique(y[test])) == 2
        out["auc"].append(roc_auc_score(y[test], p) if both else np.nan)
        out["balanced_acc"].append(balanced_accuracy_score(y[test], pred) if both else np.nan)
        out["f1"].append(f1_score(y[test], pred, zero_division=0))
        out["joint_margin_oracle"].append(
            joint_margin(y[test], p, GOALS_BY[subset])[0] if both else np.nan)
    return out


def cv_rows(splits_by_subset, rows, quick=False, log=print):
    """:func:`grouped_cv` of the ``CV_MODELS`` in the deployable runs, with val's parameters.

    ``rows`` are :func:`run`'s (for the parameters val chose); one row per model and subset.
    """
    out = []
    for subset in ("all", "beh"):
        data = prepare(splits_by_subset[subset], subset, "deployable", quick)
        X, ws = train_and_val(data)
        videos = len(np.unique(ws.groups))
        for model in models(quick):
            chosen = [r for r in rows if r["model"] == model.name and r["subset"] == subset
                      and r["regime"] == "deployable"]
            if model.name not in CV_MODELS or not chosen:
                continue
            folds = grouped_cv(model, X, ws, data["context_names"], subset,
                               chosen[0]["params"])
            row = {"model": model.name, "subset": subset, "videos": videos, "folds": folds}
            for key, values in folds.items():
                row[key], row[f"{key}_std"] = float(np.nanmean(values)), float(np.nanstd(values))
            row["folds_reaching_both"] = int(np.sum(np.array(folds["joint_margin_oracle"]) > 0))
            log(f"  CV JAAD_{subset} {model.name}: AUC {row['auc']:.3f} joint margin "
                f"{row['joint_margin_oracle']:+.4f}")
            out.append(row)
    return out


def _every_third_track(ws):
    keys = np.array([f"{v}/{p}" for v, p in zip(ws.meta["video_id"], ws.meta["ped_id"])])
    _, inverse = np.unique(keys, return_inverse=True)
    return inverse % 3 == 0


def run(splits_by_subset, seeds=(0, 1, 2), quick=False, n_boot=200, log=print, entries=None,
        runs=RUNS, dataset="jaad"):
    """All runs of the benchmark: a list of result rows (one per model, subset and regime).

    ``splits_by_subset[subset][split]`` holds the tracks of each subset ("all",
    "beh") and split ("train", "val", "test"); ``entries`` the models (default
    :func:`models`); ``runs`` the (subset, regime) pairs.
    """
    rows = []
    for subset, regime in runs:
        data = prepare(splits_by_subset[subset], subset, regime, quick, dataset)
        wte = data["test"][1]
        log(f"{dataset.upper()}_{subset} {regime}: {len(data['train'][1])} train, "
            f"{len(data['val'][1])} "
            f"val, {len(wte)} test windows ({int(wte.y['crossing'].sum())} positive)")
        for model in models(quick) if entries is None else entries:
            row = evaluate(model, data, subset, regime, seeds, n_boot)
            log(f"  {model.name}: AUC_r {row['auc_rounded']:.3f} F1 {row['f1']:.3f} "
                f"AUC {row['auc']:.3f} ({row['fit_s']:.0f} s)")
            rows.append(row)
    return rows


# -- report ------------------------------------------------------------------------------
def _cell(row, key):
    value = row.get(key)
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return "–"
    std = row.get(f"{key}_std")
    return f"{value:.3f}" if std is None else f"{value:.3f} ± {std:.3f}"


def _goal_lines(rows):
    lines = []
    for subset, metric, goal in GOALS:
        cands = [r for r in rows if r["subset"] == subset and r["regime"] == "deployable"
                 and r["model"] != "always crossing"]
        both = [r for r in cands if r["auc_rounded"] > GOALS_BY[subset]["auc_rounded"]
                and r["f1"] > GOALS_BY[subset]["f1"]]
        best = max(cands, key=lambda r: r[metric])
        tuned = max(cands, key=lambda r: r[f"{metric}_val_thr"])
        oracle = max(cands, key=lambda r: r[f"{metric}_oracle"])
        verdict = "reached" if max(best[metric], tuned[f"{metric}_val_thr"]) > goal \
            else "NOT reached"
        lines.append(
            f"- JAAD_{subset} {metric} > {goal}: {verdict}; best {best[metric]:.3f} at the "
            f"models' own decision ({best['model']}), {tuned[f'{metric}_val_thr']:.3f} at a "
            f"threshold chosen on val ({tuned['model']}); bound with the threshold chosen on "
            f"test itself {oracle[f'{metric}_oracle']:.3f} ({oracle['model']}).")
        if metric == "f1":
            joint = max(cands, key=lambda r: r["joint_margin_oracle"])
            lines.append(
                f"  Both JAAD_{subset} goals at once, at the models' own decision: "
                + (", ".join(r["model"] for r in both) if both else "no model") + "; at one "
                f"threshold chosen on test itself (a bound), the most both goals are beaten by "
                f"is {joint['joint_margin_oracle']:+.4f} ± "
                f"{joint['joint_margin_oracle_std']:.4f} (mean ± std over seeds; "
                f"{joint['model']}, threshold {joint['thr_joint']:.3f}; negative: no "
                f"threshold reaches both).")
    return lines


def _tuned_table(rows):
    cols = ["model", "subset", "regime", "auc_rounded", "auc_rounded_val_thr",
            "thr_auc_rounded", "auc_rounded_oracle", "f1", "f1_val_thr", "thr_f1", "f1_oracle"]
    return markdown_table([{**{c: r[c] for c in cols[:3]}, **{c: _cell(r, c) for c in cols[3:]}}
                           for r in rows if r["model"] != "always crossing"], cols)


#: Models drawn in the figures of scores by time to event.
TTE_MODELS = ("HGB on box-motion + ego-vehicle features",
              "logistic regression on box-motion + ego-vehicle features",
              "VRUNetEstimator (box + context incl. vehicle action)")


def _runs_of(rows):
    return list(dict.fromkeys((r["subset"], r["regime"]) for r in rows))


def draw_roc(rows):
    """``draw(fig)`` of the test ROC curves of every run, one panel per run."""
    from sklearn.metrics import roc_curve

    def draw(fig):
        runs = _runs_of(rows)
        axes = fig.subplots(1, len(runs), sharey=True, squeeze=False)[0]
        for ax, (subset, regime) in zip(axes, runs):
            diagonal_line(ax, "chance (0.500)")
            for k, r in enumerate(r for r in rows if (r["subset"], r["regime"]) ==
                                  (subset, regime) and r["model"] != "always crossing"):
                t = r["_test"]
                fpr, tpr, _ = roc_curve(t["y"], t["proba"])
                line, = ax.plot(fpr, tpr, lw=1.2, color=f"C{k}",
                                label=f"{_short(r['model'])} ({r['auc']:.3f})")
                y, pred = t["y"], t["pred"]
                ax.plot(pred[y == 0].mean(), pred[y == 1].mean(), "o", ms=4,
                        color=line.get_color())
            ax.set(title=f"JAAD_{subset}, {regime}", xlabel="false positive rate",
                   xlim=(0, 1), ylim=(0, 1))
            legend_below(ax, fontsize=7, title="AUC (first seed)", title_fontsize=7)
        axes[0].set_ylabel("true positive rate")
    return draw


def draw_tte(rows):
    """``draw(fig)`` of the mean P(crossing) by frames to the event, crossers vs not."""
    edges = np.arange(30, 61, 5)

    def draw(fig):
        runs = _runs_of(rows)
        axes = fig.subplots(1, len(runs), sharey=True, squeeze=False)[0]
        for ax, (subset, regime) in zip(axes, runs):
            for k, name in enumerate(TTE_MODELS):
                r = next((r for r in rows if (r["subset"], r["regime"], r["model"]) ==
                          (subset, regime, name)), None)
                if r is None:
                    continue
                t = r["_test"]
                bins = np.clip(np.digitize(t["tte"], edges) - 1, 0, len(edges) - 2)
                mid = (edges[:-1] + edges[1:]) / 2
                for label, ls in ((1, "-"), (0, "--")):
                    mean = [t["proba"][(bins == b) & (t["y"] == label)].mean()
                            if ((bins == b) & (t["y"] == label)).any() else np.nan
                            for b in range(len(mid))]
                    ax.plot(mid, mean, ls, marker=".", color=f"C{k}",
                            label=_short(name) if label else None)
            ax.set(title=f"JAAD_{subset}, {regime}", xlabel="frames from the last observed "
                   "frame to the event", ylim=(0, 1))
            ax.invert_xaxis()
        axes[0].set_ylabel("mean P(crossing), test windows")
        for label, ls in (("crossers", "-"), ("non-crossers", "--")):
            axes[0].plot([], [], ls, color="k", label=label)
        figure_legend(fig, fontsize="small", ncols=5)
    return draw


#: Legend labels of the figures.
SHORT = {"HGB on pooled BoxFeatures + SceneContextEncoder": "HGB, pooled boxes",
         "HGB on box-motion + ego-vehicle features": "HGB, motion",
         "logistic regression on box-motion + ego-vehicle features": "logistic, motion",
         "soft vote of that logistic regression and HGB": "vote, motion",
         "CrossingSVM on box-based action states + scene context": "CrossingSVM",
         "VRUNetEstimator (box + context incl. vehicle action)": "VRUNet"}


def _short(name):
    return SHORT.get(name, name)


def public_rows(rows):
    """The rows without the per-window test scores kept for the figures."""
    return [{k: v for k, v in r.items() if not k.startswith("_")} for r in rows]


def _analysis(rows):
    columns = ["model", "subset", "bacc_tte_30_45", "bacc_tte_46_60", "bacc_behaviour_peds",
               "bacc_signalised", "bacc_not_signalised", "bacc_designated",
               "bacc_not_designated", "recall_not_yet_crossing", "recall_already_crossing"]
    table = []
    for r in rows:
        if r["regime"] != "deployable" or r["model"] == "always crossing":
            continue
        g = r["groups"]
        table.append({"model": r["model"], "subset": r["subset"],
                      **{k: ("–" if g[k] is None else f"{g[k]:.3f}") for k in columns[2:]}})
    return markdown_table(table, columns)


def _group_sizes(facts_by_subset):
    rows = [{"group": g, **{f"JAAD_{s}": "{windows} / {tracks} / {positive_windows}".format(
        **facts_by_subset[s]["groups"][g]) for s in ("all", "beh")}}
        for g in facts_by_subset["all"]["groups"]]
    return markdown_table(rows, ["group", "JAAD_all", "JAAD_beh"])


def _findings(rows, facts_by_subset):
    out = []
    for subset in ("all", "beh"):
        dep = [r for r in rows if r["subset"] == subset and r["regime"] == "deployable"
               and r["model"] != "always crossing"]
        g = [r["groups"] for r in dep]

        def mean(key):
            vals = [x[key] for x in g if x[key] is not None]
            return float(np.mean(vals)) if vals else np.nan

        def fmt(key):
            value = mean(key)
            return "–" if np.isnan(value) else f"{value:.3f}"

        share = facts_by_subset[subset]["already_crossing_share"]
        out.append(
            f"- JAAD_{subset}, mean over the non-trivial deployable models: balanced accuracy "
            f"{fmt('bacc_tte_30_45')} at 30-45 frames before the event vs "
            f"{fmt('bacc_tte_46_60')} at 46-60; recall {fmt('recall_already_crossing')} on "
            f"positives already crossing inside the observed window vs "
            f"{fmt('recall_not_yet_crossing')} on those not yet crossing ({share:.0%} of the "
            f"test positives already cross in it); signalised {fmt('bacc_signalised')} vs not "
            f"{fmt('bacc_not_signalised')}, designated {fmt('bacc_designated')} vs not "
            f"{fmt('bacc_not_designated')}.")
        if subset == "all":
            overall = float(np.mean([r["balanced_acc"] for r in dep]))
            within = mean("bacc_behaviour_peds")
            out.append(
                f"  Among the behaviour pedestrians of JAAD_all alone the same models reach "
                f"{fmt('bacc_behaviour_peds')} balanced accuracy against {overall:.3f} overall"
                + (": much of JAAD_all's score comes from telling the other pedestrians "
                   "(all negatives) from behaviour pedestrians, not from predicting who "
                   "of those crosses." if within < overall - 0.05 else "."))
    beh = facts_by_subset["beh"]
    dep = max((r for r in rows if r["subset"] == "beh" and r["regime"] == "deployable"),
              key=lambda r: r["auc"])
    ann = max((r for r in rows if r["subset"] == "beh" and r["regime"] == "annotated"),
              key=lambda r: r["auc"])
    out.append(
        f"\nWhy JAAD_beh is hard from boxes and context: {beh['positive_share']['train']:.0%} "
        f"of its train windows are positive against {beh['positive_share']['test']:.0%} of "
        f"the test ones (and val has {beh['tracks']['val']} tracks to select on); the "
        "non-crossing behaviour pedestrians stand or walk near the curb much like those "
        "about to cross, and 30-60 frames (1-2 s) ahead a box's motion shows little of a "
        "decision not yet acted on; the strongest cues (`motion_direction`, the observed "
        "`cross` label) are leaks and refused. The crossing-location attributes "
        + (f"help: best AUC {ann['auc']:.3f} annotated vs {dep['auc']:.3f} deployable"
           if ann["auc"] > dep["auc"] else
           f"do not help here: best AUC {ann['auc']:.3f} annotated vs {dep['auc']:.3f} "
           "deployable")
        + "; but they are set by annotators around the crossing, not observed.")
    out.append("\n" + _bounds(rows, beh))
    return out


def _bounds(rows, beh):
    """What a threshold can and cannot do on JAAD_beh, from the test scores' own bounds."""
    def runs(regime):
        return [r for r in rows if r["subset"] == "beh" and r["regime"] == regime
                and r["model"] != "always crossing"]

    def best(regime, key):
        return max(runs(regime), key=lambda r: r[key])

    def side(value, goal):
        return "above" if value > goal else "below"

    trivial = next(r for r in rows if r["subset"] == "beh" and r["model"] == "always crossing")
    dep = runs("deployable")
    dep_b, dep_f = best("deployable", "auc_rounded_oracle"), best("deployable", "f1_oracle")
    ann_b, ann_f = best("annotated", "auc_rounded_oracle"), best("annotated", "f1_oracle")
    goal_b, goal_f = GOALS_BY["beh"]["auc_rounded"], GOALS_BY["beh"]["f1"]
    own_gap = np.mean([r["auc_rounded_oracle"] - r["auc_rounded"] for r in dep])
    val_gain = np.mean([r["auc_rounded_val_thr"] - r["auc_rounded"] for r in dep])
    return (
        f"Bounds on JAAD_beh: even with the threshold chosen on the test windows themselves, "
        f"the best deployable scores reach {dep_b['auc_rounded_oracle']:.3f} rounded AUC "
        f"({dep_b['model']}; probability AUC {dep_b['auc']:.3f}), "
        f"{side(dep_b['auc_rounded_oracle'], goal_b)} the goal of {goal_b}, and "
        f"{dep_f['f1_oracle']:.3f} F1 ({dep_f['model']}), "
        f"{side(dep_f['f1_oracle'], goal_f)} the goal of {goal_f}; with the annotated "
        f"attributes {ann_b['auc_rounded_oracle']:.3f} and {ann_f['f1_oracle']:.3f}. The "
        f"rounded AUC is balanced accuracy, which a threshold moves only along a model's ROC "
        f"curve: the deployable models' own decisions lie {own_gap:.3f} below their bound on "
        f"average, and thresholds chosen on val's {beh['tracks']['val']} tracks change them by "
        f"{val_gain:+.3f}; a goal above the bound needs scores that rank the windows better, "
        f"not another threshold. F1 follows the label prior: predicting crossing everywhere "
        f"gives {trivial['f1']:.3f} at the test's {beh['positive_share']['test']:.0%} "
        f"positives, so F1 rewards recall more than rounded AUC does.")


def cv_section(cv):
    """The grouped-CV table of :func:`cv_rows`, with what it measures."""
    if not cv:
        return ""
    cols = ["model", "subset", "videos", "auc", "balanced_acc", "f1", "joint_margin_oracle",
            "folds_reaching_both"]
    table = [{**{c: r[c] for c in ("model", "subset", "videos", "folds_reaching_both")},
              **{c: _cell(r, c) for c in cols[3:-1]}} for r in cv]
    return f"""
### The goals on more videos: grouped CV over train + val

`GroupKFold({CV_FOLDS})` over the train and val videos of each subset (the test split is not
read), deployable regime, first seed, the parameters val chose. Per held-out fold: AUC, the
model's own decision's balanced accuracy (its rounded AUC) and F1, and the joint goal margin
at the fold's best threshold (a bound, as `joint_margin_oracle` above: negative when no
threshold reaches both goals); mean ± std over the folds, and the folds where some threshold
reaches both.

{markdown_table(table, cols)}
"""


def report(rows, facts_by_subset, wall_s, seeds, n_boot, published=PUBLISHED, cv=None):
    """Write the JSON and the RESULTS.md section (``cv``: :func:`cv_rows`, if run)."""
    md = section(rows, facts_by_subset, seeds, n_boot, main_table(rows, published),
                 boot_table(rows), draw_figures(rows), cv)
    write_results(NAME, {"wall_s": wall_s, "seeds": list(seeds), "rows": public_rows(rows),
                         "grouped_cv": cv or [],
                         "published": [dict(zip(("model", "subset", "inputs", "acc",
                                                 "auc_rounded", "f1"), p)) for p in published],
                         "data_facts": facts_by_subset})
    write_section(NAME, md, wall_s)


def main_table(rows, published):
    """The main table: every run's test metrics beside the published rows, by subset."""
    cols = ["model", "subset", "regime", "inputs", "acc", "balanced_acc", "auc",
            "auc_rounded", "f1", "precision", "recall"]
    table = [{**{c: r[c] for c in cols[:4]}, **{c: _cell(r, c) for c in cols[4:]}}
             for r in rows]
    for model, subset, inputs, acc, auc_r, f1 in published:
        table.append({"model": f"{model} (published)", "subset": subset,
                      "regime": "published", "inputs": inputs, "acc": f"{acc:.2f}",
                      "balanced_acc": "–", "auc": "–", "auc_rounded": f"{auc_r:.2f}",
                      "f1": f"{f1:.2f}", "precision": "–", "recall": "–"})
    order = {"deployable": 0, "annotated": 1, "published": 2}
    table.sort(key=lambda r: (r["subset"], order[r["regime"]]))
    return markdown_table(table, cols)


def boot_table(rows):
    """The bootstrap spread, the chosen hyper-parameters and the seeds of every run."""
    return markdown_table(
        [{"model": r["model"], "subset": r["subset"], "regime": r["regime"],
          "auc_rounded_boot_std": f"{r['auc_rounded_boot_std']:.3f}",
          "f1_boot_std": f"{r['f1_boot_std']:.3f}", "params": r["params"] or "",
          "seeds": r["seeds"], "deterministic": r["deterministic"]} for r in rows],
        ["model", "subset", "regime", "auc_rounded_boot_std", "f1_boot_std", "params",
         "seeds", "deterministic"])


def draw_figures(rows):
    """The ROC and time-to-event figures; their RESULTS.md Markdown."""
    return "\n\n".join([
        write_figure(NAME, "roc", draw_roc(rows),
                     "Test ROC curves of every run (first seed); dots: the models' own "
                     "decisions (their rounded AUC is the mean of the dot's two rates); "
                     "dashed: chance",
                     size=(12, 6.4)),
        write_figure(NAME, "tte", draw_tte(rows),
                     "Mean predicted P(crossing) of the test windows by frames from the last "
                     "observed frame to the crossing event (or, for non-crossers, the end of "
                     "the track), crossers (solid) vs non-crossers (dashed), first seed",
                     size=(12, 4.8))])


def section(rows, facts_by_subset, seeds, n_boot, table, boot, figures, cv):
    """The section's text around its tables and figures."""
    return f"""
Protocol: Kotseruba et al., WACV 2021 (`SlidingWindow.crossing_benchmark()`): 16 observed
frames ending 30-60 frames before the crossing event, stride 3, tracks of at least 76 frames,
one label per track, JAAD default split. Test windows: JAAD_all
{facts_by_subset['all']['n']} ({facts_by_subset['all']['positives']} positive), JAAD_beh
{facts_by_subset['beh']['n']} ({facts_by_subset['beh']['positives']} positive). Train fits,
val selects the hyper-parameters (by AUC, where a model has a grid), test is scored once.
Class imbalance: balanced class weights (except {TREND_GBM}), no data dropped; the decision in
the main table is each model's own prediction (probability 0.5, or the SVM's decision), as
the benchmark rounds its scores; a second table scores thresholds chosen on val
(`vrufeat.metrics.best_threshold`; val has {facts_by_subset['beh']['tracks']['val']} JAAD_beh
and {facts_by_subset['all']['tracks']['val']} JAAD_all tracks). Seeds {list(seeds)}: cells
are mean ± std over the seeds; deterministic models (std 0) were fitted once. `auc` is on
probabilities; `auc_rounded` (the benchmark's AUC) is on the predicted labels and so equals
balanced accuracy. VRUNetEstimator stops early on the val split (`X_val`, `y_val`; at most
40 epochs, patience 4, best weights restored). The CrossingSVM pipeline gets the train
videos as `groups`: ActionStates gives the SVM out-of-fold states (5 group folds) and the
SVM's probability calibration keeps videos whole.

Regimes: **deployable** reads boxes, the per-frame traffic annotations (crosswalk, signs,
traffic light) and the ego-vehicle action; **annotated** adds the attributes intersection,
designated, signalized, num_lanes, set by annotators around the crossing location. The
annotated regime runs on JAAD_beh only: on JAAD_all only behaviour pedestrians (its only
positives) have attributes, so any attribute reveals the label there.
`vrufeat.leakage.check_inputs` refuses, before any fit, the per-frame `cross` label,
`motion_direction`, the event frames, the pedestrian id and, on JAAD_all, everything
annotated for behaviour pedestrians only.

{table}

Published rows: Acc / AUC (rounded) / F1 as DESIGN.md section 5 cites them (they use images
and pose, which we do not have). Static, ATGC, SingleRNN, C3D and I3D, and the subsets
DESIGN.md gives no figures for, are left out: their figures could not be found with the
search tool.

Goals (deployable regime):

{chr(10).join(_goal_lines(rows))}

Decision thresholds chosen on val, per seed: `auc_rounded_val_thr` is the test rounded AUC
(balanced accuracy) at the threshold `thr_auc_rounded` that maximises balanced accuracy on
val, `f1_val_thr` the test F1 at the threshold `thr_f1` that maximises F1 on val, next to the
models' own decision (`auc_rounded`, `f1`). `*_oracle` chooses the threshold on test itself:
not a result, the upper bound of any threshold rule for that model's scores.

{_tuned_table(rows)}

{figures}

Sampling spread on the test set (std of AUC_rounded and F1 over {n_boot} resamples of the
test tracks, first seed), the hyper-parameters val chose, and seeds:

{boot}
{cv_section(cv)}
### Where the models fail (deployable regime, test windows)

Balanced accuracy by time to event (last observed frame 30-45 or 46-60 frames before the
event), by scene (signalised: a traffic signal at the crossing, JAAD `signalized` S or CS;
designated: JAAD `designated` D; both annotated for behaviour pedestrians only, so on JAAD_all
these columns cover the behaviour pedestrians) and recall of the positives whose own
crossing label is (already crossing) or is not yet 1 in an observed frame. These per-frame
labels serve the analysis only; no model reads them.

{_analysis(rows)}

Sizes of the groups (test windows, tracks, positive windows):
{_group_sizes(facts_by_subset)}

{chr(10).join(_findings(rows, facts_by_subset))}

"""


def data_facts(splits_by_subset):
    """Counts of the windows (positive shares, analysis groups), for the report."""
    out = {}
    for subset in ("all", "beh"):
        splits = splits_by_subset[subset]
        shares = {}
        for split in ("train", "val", "test"):
            ws = load_windows(splits[split], "deployable")
            shares[split] = (float(ws.y["crossing"].mean()), len(set(zip(
                ws.meta["video_id"], ws.meta["ped_id"]))))
        facts = window_facts(ws, splits["test"])
        y = ws.y["crossing"]
        keys = np.array([f"{v}/{p}" for v, p in zip(ws.meta["video_id"], ws.meta["ped_id"])])
        groups = {"tte 30-45": facts["tte"] <= 45, "tte 46-60": facts["tte"] > 45,
                  "behaviour peds": facts["behaviour"] == 1,
                  "signalised": facts["signalised"] == 1,
                  "not signalised": facts["signalised"] == 0,
                  "designated": facts["designated"] == 1,
                  "not designated": facts["designated"] == 0,
                  "positives not yet crossing": (y == 1) & (facts["crossing_now"] == 0),
                  "positives already crossing": (y == 1) & (facts["crossing_now"] == 1)}
        out[subset] = {
            "n": len(ws), "positives": int(y.sum()),
            "positive_share": {k: v[0] for k, v in shares.items()},
            "tracks": {k: v[1] for k, v in shares.items()},
            "already_crossing_share": float(facts["crossing_now"][y == 1].mean()),
            "groups": {g: {"windows": int(m.sum()), "tracks": len(set(keys[m])),
                           "positive_windows": int(y[m].sum())} for g, m in groups.items()}}
    return out


def main_pie(args):
    """The PIE run of :func:`main` (``--dataset pie``)."""
    cols = ["model", "subset", "regime", "inputs", "acc", "balanced_acc", "auc",
            "auc_rounded", "f1", "precision", "recall", "source"]
    published = [{"model": f"{m} (published)", "subset": s, "regime": "published",
                  "inputs": i, "acc": f"{a:.2f}", "auc_rounded": f"{r:.2f}", "f1": f"{f:.2f}",
                  "source": src}
                 for m, s, i, a, r, f, src in PUBLISHED_PIE]
    splits = _pie.load_splits(args.pie)
    if splits is None:
        _pie.report_absent("pie_crossing", args.pie, published, cols, {}, args.quick)
        return
    if args.quick:
        splits["test"] = splits["val"]
    seeds = tuple(range(1 if args.quick else args.seeds))
    n_boot = 20 if args.quick else 200
    rows, left_out = [], []
    with Run() as timer:
        for model in models(args.quick):
            try:
                rows += run({"beh": splits}, seeds=seeds, quick=args.quick, n_boot=n_boot,
                            entries=[model], runs=RUNS_PIE, dataset="pie")
            except ValueError as exc:  # it reads a column PIE lacks
                left_out.append(f"{model.name} ({exc})")
                print(f"left out on PIE: {left_out[-1]}")
    wall = timer.wall_s
    table = [{**{c: r[c] for c in cols[:4]}, **{c: _cell(r, c) for c in cols[4:-1]}}
             for r in rows] + published
    md = (f"PIE, the set split (train set01, 02, 04; val set05, 06; test set03), "
          f"`SlidingWindow.crossing_benchmark(dataset=\"pie\")`: 16 observed frames ending "
          f"30-60 frames before `crossing_point`, overlap 0.6 (stride 6), tracks >= 76 "
          f"frames; seeds {len(seeds)}. The models and regimes of the JAAD_beh runs, without "
          f"the inputs PIE lacks (`vehicle`, `designated`); left out: "
          f"{'; '.join(left_out) or 'none'}.\n\n{markdown_table(table, cols)}\n")
    print(md)
    if not args.quick:
        write_results("pie_crossing", {"rows": public_rows(rows), "published": published,
                                       "left_out": left_out, "wall_s": wall})
        write_section("pie_crossing", md, wall)


def main(argv=None):
    p = parser(__doc__, quick="a third of the tracks, one seed, 2 epochs, val scored instead "
                              "of test; prints, writes nothing")
    p.add_argument("--archive", type=Path, default=JAAD_ARCHIVE)
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--dataset", choices=("jaad", "pie"), default="jaad")
    p.add_argument("--pie", default=str(_pie.DEFAULT), help="PIE annotations folder")
    args = p.parse_args(argv)
    if args.dataset == "pie":
        return main_pie(args)
    seeds = tuple(range(1 if args.quick else args.seeds))
    n_boot = 20 if args.quick else 200
    with Run() as timer:
        splits = {s: {sp: load_jaad(args.archive, subset=s, split=sp)
                      for sp in ("train", "val", "test")} for s in ("all", "beh")}
        if args.quick:  # develop on val: the test split is scored by the full run only
            for s in splits.values():
                s["test"] = s["val"]
        rows = run(splits, seeds=seeds, quick=args.quick, n_boot=n_boot)
        cv = cv_rows(splits, rows, quick=args.quick)
    print(f"wall {timer.wall_s:.0f} s")
    if not args.quick:
        report(rows, data_facts(splits), timer.wall_s, seeds, n_boot, cv=cv)


if __name__ == "__main__":
    main()
