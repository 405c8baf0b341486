"""The demo's VRUNetEstimator against its baselines by grouped CV over the sample's train videos.

``make demo`` scores on the bundled JAAD sample's test videos; its VRUNet settings
(``estimators.demo.demo_vrunet``) were chosen here instead, by grouped 3-fold
cross-validation over the train videos only (groups: the windows' videos), at the
demo's windows (behaviour pedestrians, 30 observed frames, horizon 30, stride 5) and
epochs (30), with two seeds (five where said below). Beside them: the demo's
baselines (pooled boxes with gradient boosting for gait and crossing,
``GaitClassifier`` for gait, ``ConstantVelocity`` for the trajectory), the demo's
three earlier VRUNet settings, and logistic regression on the temporal statistics of
VRUNet's own box features (what ``box_stats`` feeds its heads: how much of each task a
linear read-out of them gets). The demo's settings, and the same with crossing
weighted 4 and batches of 16 (the best on crossing of the settings tried), run five
seeds. Boosting and the third and current VRUNet settings are also scored over 4
folds, whose models train on about 3/4 of the videos instead of 2/3. Run::

    python -m benchmarks.demo_vrunet_cv [--quick]

(about 20 minutes on 2 shared cores).
"""

import numpy as np
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import GroupKFold
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from benchmarks._common import Run
from benchmarks._common import parser as bench_parser
from benchmarks._report import markdown_table, write_results, write_section
from estimators import ConstantVelocity, VRUNetEstimator
from estimators._vrunet_data import box_features
from estimators.demo import _gait_resnet, _pooled_boxes, demo_vrunet
from vrufeat.datasets import load_sample
from vrufeat.metrics import task_average_precision, trajectory_errors
from vrufeat.temporal import TemporalPooling
from vrufeat.windows import SlidingWindow

NAME = "demo_vrunet_cv"
CLASS_TASKS = ("gait", "crossing")
EPOCHS = 30
#: Seeds of the networks: their spread is as large as the settings' differences.
SEEDS = (0, 1)
#: The demo's settings and the crossing-weighted ones get more seeds: their crossing APs
#: differ from boosting's by less than the spread over seeds.
MORE_SEEDS = (0, 1, 2, 3, 4)
GBM = "pooled boxes + gradient boosting"
RESNET = "GaitClassifier (ResNet-10)"
LINEAR = "logistic regression on pooled VRUNet box features"
CV = "ConstantVelocity"
#: The baselines of each task in ``make demo``.
BASELINES = {"gait": (GBM, RESNET), "crossing": (GBM,), "mse_1.0": (CV,)}
DEMO = "VRUNet (demo settings)"


def _first_vrunet(seed):
    """The demo's first settings: boxes and context, balanced classes, LSTM decoder, flip."""
    return VRUNetEstimator(modalities=("box", "context"), max_epochs=EPOCHS, lr=1e-3,
                           filters=64, hidden=64, class_weight="balanced",
                           flip_average=True, random_state=seed)


def _third_vrunet(seed):
    """The demo's third settings: the current ones without the box's shape, with every
    frame's place and heads 128 wide."""
    return demo_vrunet(EPOCHS, seed).set_params(box_shape=False, box_place="every",
                                                head_hidden=128)


def _second_vrunet(seed):
    """The demo's second settings: the third ones without box_stats and cosine, width 64."""
    return _third_vrunet(seed).set_params(box_stats=False, lr_schedule="plateau",
                                          filters=64, hidden=64)


THIRD = "VRUNet (third demo: no box_shape, every frame's place, heads 128)"
CROSSING_WEIGHTED = "VRUNet (demo settings, crossing weight 4, batch 16)"
VRUNETS = {"VRUNet (first demo: box + context, balanced)": _first_vrunet,
           "VRUNet (second demo: width 64, plateau, no box_stats)": _second_vrunet,
           THIRD: _third_vrunet,
           DEMO: lambda seed: demo_vrunet(EPOCHS, seed),
           CROSSING_WEIGHTED: lambda seed: demo_vrunet(EPOCHS, seed).set_params(
               batch_size=16, task_weights={"crossing": 4.0})}
#: Folds of the second, smaller CV (more train videos per fold) and its models.
MORE_FOLDS = 4
MORE_FOLDS_MODELS = ((GBM, (0,)), (THIRD, SEEDS), (DEMO, SEEDS))


def _pooled_vrunet_features(windows):
    feats = box_features(windows.X["box"].astype(np.float64), windows.X["image_size"])
    return TemporalPooling().fit_transform(feats)


def _classifier(name, seed):
    if name == GBM:
        return _pooled_boxes()
    if name == RESNET:
        return _gait_resnet(EPOCHS, seed)
    return make_pipeline(StandardScaler(), LogisticRegression(max_iter=5000))


def _score_fold(name, train, test, seed=0):
    """AP per class task and MSE_1.0 of one model on one fold (absent where not trained)."""
    row = {"model": name}
    if name in (GBM, RESNET, LINEAR):
        for task in CLASS_TASKS if name != RESNET else ("gait",):
            a, b = train.y[task] >= 0, test.y[task] >= 0
            Xtr, Xte = ((_pooled_vrunet_features(train)[a], _pooled_vrunet_features(test)[b])
                        if name == LINEAR else (train.X[a], test.X[b]))
            model = _classifier(name, seed).fit(Xtr, train.y[task][a])
            row[task] = task_average_precision(task, test.y[task][b], model.predict_proba(Xte))
        return row
    if name == CV:
        pred = ConstantVelocity().fit(train.X, train.y).predict_trajectory(test.X)
        row["mse_1.0"] = trajectory_errors(test.y["trajectory"], pred)["mse_1.0"]
        return row
    model = VRUNETS[name](seed)
    out = model.fit(train.X, train.y).predict_all(test.X)
    for task in CLASS_TASKS:
        proba = out["proba"][list(model.tasks_).index(task)]
        row[task] = task_average_precision(task, test.y[task], proba)
    row["mse_1.0"] = trajectory_errors(test.y["trajectory"], out["trajectory"])["mse_1.0"]
    return row


def _spread(values, fmt):
    """``mean ± std (min-max)`` of the per-fold values, or "-" where the model has none."""
    if not values:
        return "-"
    return (f"{np.mean(values):{fmt}} ± {np.std(values):{fmt}} "
            f"({min(values):{fmt}}-{max(values):{fmt}})")


def _verdict(means):
    """Per task: where the demo's VRUNet stands against the task's baselines (CV means)."""
    names = {"gait": "gait AP", "crossing": "crossing AP", "mse_1.0": "trajectory MSE_1.0"}
    parts, lost = [], []
    for key, baselines in BASELINES.items():
        ours = means[DEMO, key]
        sign = -1 if key == "mse_1.0" else 1  # lower is better for the MSE
        worst = min(baselines, key=lambda b: sign * means[b, key])
        fmt = ".0f" if key == "mse_1.0" else ".3f"
        weakest = sign * ours < sign * means[worst, key]
        if weakest:
            lost.append(names[key])
        parts.append(f"{names[key]} {ours:{fmt}} against {means[worst, key]:{fmt}} of the "
                     f"weakest baseline ({worst}){' - the weakest' if weakest else ''}")
    return parts, lost


def main():
    args = bench_parser(__doc__, quick="the first fold and seed of each model, printed, "
                        "nothing recorded").parse_args()
    with Run() as run:  # one torch / BLAS / OpenMP thread
        record(args.quick, run)


def record(quick, run):
    """Score every model by grouped CV and (unless ``quick``) record the section."""
    windows = SlidingWindow.paper(obs_len=30).set_params(stride=5).transform(
        load_sample(subset="beh", split="train"))
    n_videos = len(np.unique(windows.groups))
    runs = [(GBM, (0,)), (RESNET, SEEDS), (LINEAR, (0,)), (CV, (0,)),
            *((name, MORE_SEEDS if name in (DEMO, CROSSING_WEIGHTED) else SEEDS)
              for name in VRUNETS)]
    rows, means, on_hard, per_seed = _cross_validate(windows, 3, runs, quick)
    if quick:
        return
    more_rows, more_means, _, _ = _cross_validate(windows, MORE_FOLDS, MORE_FOLDS_MODELS,
                                                  quick)
    write_results(NAME, {"folds": 3, "windows": len(windows), "videos": int(n_videos),
                         "rows": rows, f"rows_{MORE_FOLDS}_folds": more_rows})
    parts, lost = _verdict(means)
    summary = (f"The demo's VRUNet is the weakest model on {', '.join(lost)} here"
               if lost else "The demo's VRUNet is not the weakest model on any task here")
    gait_reason = (
        " Gait is not won on these inputs: on the fold whose held-out videos include "
        "video_0001 (105 windows of walkers and standers in one scene) the gait AP is "
        + ", ".join(f"{ap:.3f} for {name}" for name, ap in on_hard.items())
        + " (mean over seeds): most of the networks' shortfall and spread on gait is "
        "that fold, where a linear read-out of the same box statistics fails too."
        if "gait AP" in lost else "")
    ours, weighted = per_seed[DEMO, "crossing"], per_seed[CROSSING_WEIGHTED, "crossing"]
    boosting = means[GBM, "crossing"]
    crossing_reason = (
        " Crossing is not won on these inputs by any setting tried: the demo VRUNet's "
        f"crossing AP (mean over the folds) is {_seed_range(ours)} over seeds "
        f"{MORE_SEEDS}, {np.sum(ours > boosting)} of them above boosting's "
        f"{boosting:.3f} (deterministic); of about 50 settings tried (task weights, "
        "dropout, widths, epochs, learning rates, batch sizes, trajectory weights), the "
        f"best on crossing, crossing weight 4 with batch 16, is {_seed_range(weighted)} "
        f"at gait AP {means[CROSSING_WEIGHTED, 'gait']:.3f}, {np.sum(weighted > boosting)} "
        f"of its {len(weighted)} seeds above boosting: with about "
        f"{round(n_videos * 2 / 3)} training videos per fold, no setting is reliably "
        "above boosting on crossing."
        + f" Over {MORE_FOLDS} folds (each model trained on about {MORE_FOLDS - 1}/{MORE_FOLDS} "
        "of the videos, second table) crossing AP "
        "and gait AP are " + ", ".join(
            f"{more_means[name, 'crossing']:.3f} and {more_means[name, 'gait']:.3f} for {name}"
            for name, _ in MORE_FOLDS_MODELS) + "."
        if "crossing AP" in lost else "")
    write_section(NAME, (
        f"Grouped 3-fold CV over the JAAD sample's {n_videos} train videos "
        f"({len(windows)} windows, stride 5, 30 epochs; every model reads the same "
        "windows' boxes and nothing else): mean ± std (min-max) over folds and seeds of "
        "gait and crossing AP and the 1 s trajectory MSE (px^2); networks with seeds "
        f"{SEEDS} or {MORE_SEEDS}. The demo's VRUNet settings were chosen from such runs "
        f"(`estimators.demo.demo_vrunet`). {summary}: " + "; ".join(parts) + "."
        + gait_reason + crossing_reason + "\n\n"
        + markdown_table(rows, ["model", "seeds", *CLASS_TASKS, "mse_1.0"])
        + f"\n\nThe same windows over {MORE_FOLDS} grouped folds:\n\n"
        + markdown_table(more_rows, ["model", "seeds", *CLASS_TASKS, "mse_1.0"])), run.wall_s)


def _cross_validate(windows, n_folds, runs, quick):
    """Rows of the table, means per ``(model, key)``, gait AP on the hard fold and the
    means over the folds per seed (per ``(model, key)``), of the ``(model, seeds)`` of
    ``runs`` over ``n_folds`` grouped folds."""
    folds = list(GroupKFold(n_folds).split(np.zeros(len(windows)), groups=windows.groups))
    # The fold whose held-out videos include video_0001 (see the gait note below).
    hard = next(i for i, (_, b) in enumerate(folds) if "video_0001" in windows.groups[b])
    rows, means, on_hard, per_seed = [], {}, {}, {}
    for name, seeds in runs:
        seeds_run = seeds[:1 if quick else None]
        per_fold = [_score_fold(name, windows[a], windows[b], seed)
                    for seed in seeds_run for a, b in folds[:1 if quick else None]]
        if "gait" in per_fold[0] and not quick:
            on_hard[name] = float(np.mean([f["gait"] for f in per_fold[hard::len(folds)]]))
        row = {"model": name, "seeds": ", ".join(map(str, seeds))}
        for key in (*CLASS_TASKS, "mse_1.0"):
            values = [f[key] for f in per_fold if key in f]
            row[key] = _spread(values, ".0f" if key == "mse_1.0" else ".3f")
            if values:
                means[name, key] = float(np.mean(values))
                per_seed[name, key] = np.reshape(values, (len(seeds_run), -1)).mean(axis=1)
        rows.append(row)
        print(row, flush=True)
    return rows, means, on_hard, per_seed


def _seed_range(values):
    """``mean (min-max)`` of the per-seed values."""
    return f"{np.mean(values):.3f} ({min(values):.3f}-{max(values):.3f})"


if __name__ == "__main__":
    main()
