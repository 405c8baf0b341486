"""Calibration of the default models' probabilities on held-out JAAD videos.

The demo's and the README's models (pooled boxes + gradient boosting, the
box ResNet gait model, VRUNet on boxes and context) are fitted on the JAAD
behaviour pedestrians of the default train videos and their probabilities of
walking (gait) and of crossing at the horizon (crossing) are binned on the
test videos: the expected calibration error (ECE, the mean absolute gap
between the mean probability and the share of positives over 10 equal-width
bins, weighted by the windows in each) and a reliability curve per model.
The share of positives as a constant probability is the baseline (ECE 0 by
construction on its own data, but no discrimination: its Brier score is
the one to beat).

Windows: the paper's (``SlidingWindow.paper(obs_len=15)``, 1 s horizon),
stride 20 on train and test. Run: ``python -m benchmarks.calibration``
(``--quick``: one epoch, a third of the training videos, prints only).
"""

import time
from pathlib import Path

import numpy as np
from sklearn.calibration import calibration_curve
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.metrics import brier_score_loss, roc_auc_score
from sklearn.pipeline import make_pipeline

from benchmarks._common import Run
from benchmarks._common import parser as bench_parser
from benchmarks._report import (diagonal_line, figure_legend, markdown_table, write_figure,
                                write_results, write_section)
from estimators import GaitClassifier, VRUNetEstimator
from vrufeat.boxes import BoxFeatures
from vrufeat.datasets import load_jaad
from vrufeat.temporal import TemporalPooling
from vrufeat.windows import SlidingWindow

NAME = "calibration"
DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "data" / "JAAD-annotations.tar.xz"
TASKS = ("gait", "crossing")
N_BINS = 10


def expected_calibration_error(y, p, n_bins=N_BINS):
    """ECE of probabilities ``p`` of the positive class against labels ``y`` (0/1).

    Equal-width bins over [0, 1]; each bin's gap between its mean probability
    and its share of positives, weighted by its share of the windows.

    Examples
    --------
    >>> import numpy as np
    >>> from benchmarks.calibration import expected_calibration_error
    >>> expected_calibration_error(np.array([0, 1, 1, 1]), np.array([0.25, 0.75, 0.75, 0.75]))
    0.25
    """
    y, p = np.asarray(y, dtype=float), np.asarray(p, dtype=float)
    bins = np.minimum((p * n_bins).astype(int), n_bins - 1)
    gap = 0.0
    for b in np.unique(bins):
        inside = bins == b
        gap += inside.mean() * abs(p[inside].mean() - y[inside].mean())
    return float(gap)


def _models(max_epochs, seed):
    """``{name: (tasks, make)}``: each model, the tasks it predicts and a factory."""
    def vrunet(**balance):
        return lambda: VRUNetEstimator(modalities=("box", "context"), tasks=TASKS,
                                       max_epochs=max_epochs, lr=1e-3, filters=64, hidden=64,
                                       flip_average=True, random_state=seed, **balance)

    return {
        "pooled boxes + gradient boosting": (TASKS, lambda: make_pipeline(
            BoxFeatures(), TemporalPooling(), HistGradientBoostingClassifier(random_state=seed))),
        "GaitClassifier (boxes, balanced)": (("gait",), lambda: make_pipeline(
            BoxFeatures(), GaitClassifier(max_epochs=max_epochs, lr=1e-3, width=32,
                                          class_weight="balanced", random_state=seed))),
        "VRUNet (boxes + context, balanced)": (TASKS, vrunet(class_weight="balanced")),
        "VRUNet (boxes + context)": (TASKS, vrunet()),
    }


def _probabilities(tasks, make, train, test):
    """``{task: P(positive) on the test windows}`` of one model (multi-task: one fit)."""
    model = make()
    if isinstance(model, VRUNetEstimator):
        model.fit(train.X, train.y)
        proba = model.predict_proba(test.X)
        return {t: proba[model.tasks_.index(t)][:, 1] for t in tasks}
    out = {}
    for task in tasks:
        known = train.y[task] >= 0
        fitted = make().fit(train.X[known], train.y[task][known])
        out[task] = fitted.predict_proba(test.X)[:, list(fitted.classes_).index(1)]
    return out


def run(archive, max_epochs, seed, quick):
    windows = SlidingWindow.paper(obs_len=15).set_params(stride=20)
    train_tracks = load_jaad(archive, subset="beh", split="train")
    if quick:
        train_tracks = train_tracks.select_videos(train_tracks.video_ids[::3])
    train = windows.transform(train_tracks)
    test = windows.transform(load_jaad(archive, subset="beh", split="test"))
    rows, curves = [], {}
    for name, (tasks, make) in _models(max_epochs, seed).items():
        start = time.perf_counter()
        proba = _probabilities(tasks, make, train, test)
        fit_s = time.perf_counter() - start
        for task, p in proba.items():
            known = test.y[task] >= 0
            y, q = test.y[task][known], p[known]
            rows.append({"model": name, "task": task, "ECE": expected_calibration_error(y, q),
                         "Brier": brier_score_loss(y, q), "AUC": roc_auc_score(y, q),
                         "mean P": float(q.mean()), "positives": float(y.mean()),
                         "fit s": fit_s})
            curves[(name, task)] = calibration_curve(y, q, n_bins=N_BINS)
            print(f"{name:38s} {task:9s} ECE {rows[-1]['ECE']:.3f} Brier "
                  f"{rows[-1]['Brier']:.3f} AUC {rows[-1]['AUC']:.3f}")
    for task in TASKS:
        known = test.y[task] >= 0
        y = test.y[task][known]
        base = np.full(len(y), train.y[task][train.y[task] >= 0].mean())
        rows.append({"model": "share of positives in train (constant)", "task": task,
                     "ECE": expected_calibration_error(y, base),
                     "Brier": brier_score_loss(y, base), "AUC": 0.5,
                     "mean P": float(base[0]), "positives": float(y.mean()), "fit s": 0.0})
    return rows, curves, len(train), len(test)


def _draw(curves):
    names = list(dict.fromkeys(name for name, _ in curves))
    colours = {name: f"C{i}" for i, name in enumerate(names)}

    def draw(fig):
        axes = fig.subplots(1, len(TASKS), sharey=True)
        for ax, task in zip(axes, TASKS):
            diagonal_line(ax, "perfectly calibrated")
            for (name, t), (frac, mean) in curves.items():
                if t == task:
                    ax.plot(mean, frac, marker="o", markersize=3, color=colours[name],
                            label=name)
            ax.set(title=f"{task} (JAAD_beh test videos)", xlabel="mean predicted P",
                   xlim=(0, 1), ylim=(0, 1))
        axes[0].set_ylabel("share of positives")
        figure_legend(fig, fontsize="small", ncols=3)
    return draw


def main(argv=None):
    parser = bench_parser(__doc__)
    parser.add_argument("--archive", type=Path, default=DEFAULT)
    parser.add_argument("--max-epochs", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    with Run() as timed:  # one torch / BLAS / OpenMP thread
        rows, curves, n_train, n_test = run(args.archive, 1 if args.quick else args.max_epochs,
                                            args.seed, args.quick)
    if args.quick:
        return
    wall = timed.wall_s
    write_results(NAME, {"n_train_windows": n_train, "n_test_windows": n_test,
                         "max_epochs": args.max_epochs, "seed": args.seed, "rows": rows,
                         "curves": {f"{m} | {t}": {"share": c[0].tolist(), "mean_p": c[1].tolist()}
                                    for (m, t), c in curves.items()}})
    figure = write_figure(NAME, "reliability", _draw(curves),
                          "Reliability on the JAAD_beh test videos: share of positives "
                          "against mean predicted probability, 10 equal-width bins",
                          size=(9.6, 4.8))
    table = markdown_table(rows, ["model", "task", "ECE", "Brier", "AUC", "mean P", "positives"],
                           {c: "{:.3f}" for c in ("ECE", "Brier", "AUC", "mean P", "positives")})
    text = (f"{__doc__.split(chr(10) + chr(10))[0]}\n\nJAAD_beh default split, "
            f"{n_train} train and {n_test} test windows (paper windows, 15 observed "
            f"frames, stride 20), {args.max_epochs} epochs, seed {args.seed}. ECE over "
            f"{N_BINS} equal-width bins; lower is better for ECE and Brier.\n\n{table}\n\n"
            f"{figure}\n")
    write_section(NAME, text, wall)


if __name__ == "__main__":
    main()
