"""Grouped cross-validation over JAAD's train videos: choosing the trajectory settings.

JAAD's val split has 28 videos; on it VRUNet's trajectory head (MLP decoder, box + ego
action) looked as good as ``BoxTrajectoryRegressor`` (val MSE_1.5 750 against 738,
1.016x), and test then showed a gap of 1.088x (932 against 857). ``GroupKFold(5)`` over
the 170 train videos (34 videos per held-out fold, about 11,600 windows) holds out five
times as many videos per estimate. This script scores the dedicated model and
VRUNet's settings of ``VRUNET_VARIANTS`` that way, each with ``random_state=0`` and the windows of
``benchmarks/jaad_trajectory.py`` (train split, stride 2), and prints MSE_1.5 and CF_MSE
per fold with each configuration's ratio to the dedicated model on the same folds.
Val and test are not read. Run::

    python -m benchmarks.jaad_trajectory_cv [--quick] [--archive PATH] [--n-jobs 2] [--replot]

(about 50 minutes on 2 cores with ``--n-jobs 2``; ``--quick`` is a smoke run on a
subset that writes nothing; ``--replot`` draws the figure again from the recorded
numbers, where only its drawing changed).
"""


import numpy as np
from joblib import Parallel, delayed
from sklearn.model_selection import GroupKFold

from benchmarks._common import (EGO_COLUMN, JAAD_ARCHIVE, TRAIN_STRIDE, VRUNET_CPU, VRUNET_MLP,
                                Run, parser)
from benchmarks._report import (legend_below, markdown_table, read_results, write_figure,
                                write_results, write_section)
from estimators import BoxTrajectoryRegressor, VRUNetEstimator
from vrufeat.datasets import load_jaad
from vrufeat.metrics import trajectory_errors
from vrufeat.windows import SlidingWindow


N_FOLDS = 5
BASELINE = "BoxTrajectoryRegressor (box + ego action)"
#: VRUNet's trajectory head (box + ego action, MLP decoder): the settings compared, each
#: as changes to ``benchmarks._common.VRUNET_MLP``.
VRUNET_VARIANTS = {
    "box places at every frame (the paper's box input)": {"box_place": "every"},
    "box places at the last frame only": {"box_place": "last"},
    "box places at the last frame only, lr 3e-3 over 50 epochs":
        {"box_place": "last", "lr": 3e-3, "max_epochs": 50},
}


def configs(quick):
    """``(name, estimator)`` pairs: the dedicated model first, then VRUNet's variants."""
    epochs = {"max_epochs": 1} if quick else {}
    out = [(BASELINE, BoxTrajectoryRegressor(random_state=0, **epochs))]
    for label, change in VRUNET_VARIANTS.items():
        params = {**VRUNET_CPU, **VRUNET_MLP, **change, **epochs}
        out.append((f"VRUNet, {label}", VRUNetEstimator(
            tasks=(), modalities=("box", "context"), context_columns=(EGO_COLUMN,),
            **params)))
    return out


def _score(estimator, train, test):
    with Run() as run:  # a worker process: one thread
        estimator.fit(train.X, train.y)
    return (trajectory_errors(test.y["trajectory"], estimator.predict_trajectory(test.X)),
            run.wall_s)


def summarise(scores, names):
    """Rows per configuration: MSE_1.5 per fold, means, and ratios to the baseline's folds.

    ``scores[name]`` is the list of per-fold error dicts; the first name is the baseline.

    Examples
    --------
    >>> from benchmarks.jaad_trajectory_cv import summarise
    >>> scores = {"a": [{"mse_1.5": 10, "cf_mse": 40}, {"mse_1.5": 20, "cf_mse": 80}],
    ...           "b": [{"mse_1.5": 12, "cf_mse": 40}, {"mse_1.5": 18, "cf_mse": 80}]}
    >>> row = summarise(scores, ["a", "b"])[1]
    >>> row["mse_1.5"], round(row["ratio"], 3), row["folds_better"]
    (15.0, 1.05, 1)
    """
    base = np.array([s["mse_1.5"] for s in scores[names[0]]])
    rows = []
    for name in names:
        mse = np.array([s["mse_1.5"] for s in scores[name]])
        row = {"model": name, **{f"fold {k}": float(v) for k, v in enumerate(mse)},
               "mse_1.5": float(mse.mean()), "std": float(mse.std(ddof=1)),
               "cf_mse": float(np.mean([s["cf_mse"] for s in scores[name]])),
               "ratio": float(np.mean(mse / base)), "folds_better": int(np.sum(mse < base))}
        rows.append(row)
    return rows


def draw_folds(rows, n_folds, videos):
    """Figure: MSE_1.5 of each held-out fold (of about ``videos`` videos), per configuration."""
    def draw(fig):
        ax = fig.subplots()
        for row in rows:
            ax.plot(range(n_folds), [row[f"fold {k}"] for k in range(n_folds)], "o-",
                    label=f"{row['model']} (mean {row['mse_1.5']:.0f})")
        ax.set(xticks=range(n_folds), xlabel=f"held-out fold ({videos} train videos each)",
               ylabel="MSE_1.5 (px²)",
               title="Grouped 5-fold CV over JAAD's train videos")
        ax.grid(True, alpha=0.3)
        legend_below(ax, fontsize="small")
    return draw


def main(argv=None):
    p = parser(__doc__, quick="smoke run on a subset; writes nothing")
    p.add_argument("--archive", default=str(JAAD_ARCHIVE), help="JAAD annotations")
    p.add_argument("--n-jobs", type=int, default=2, help="parallel fits")
    p.add_argument("--replot", action="store_true",
                   help="draw the figure again from the recorded results/"
                        "jaad_trajectory_cv.json, fitting nothing (RESULTS.md is kept)")
    args = p.parse_args(argv)
    if args.replot:
        _, groups = train_windows(args.archive)
        print(figure(read_results("jaad_trajectory_cv")["rows"], groups))
        return
    with Run() as run:
        windows, groups, folds, scores, rows = cross_validate(args)
    wall = run.wall_s
    md = markdown(windows, groups, folds, rows)
    if not args.quick:
        md += figure(rows, groups)
    print(md)
    if args.quick:
        return
    write_results("jaad_trajectory_cv", {
        "protocol": f"JAAD all, train split, stride {TRAIN_STRIDE}, GroupKFold({N_FOLDS}) "
                    "by video",
        "variants": VRUNET_VARIANTS, "rows": rows,
        "folds": scores, "wall_s": wall})
    write_section("jaad_trajectory_cv", md, wall)


def figure(rows, groups):
    """Draw the folds figure of the summary ``rows``; its RESULTS.md embed."""
    videos = len(np.unique(groups)) // N_FOLDS
    return write_figure("jaad_trajectory_cv", "folds", draw_folds(rows, N_FOLDS, videos),
                        "MSE_1.5 of each held-out fold of train videos, per configuration",
                        size=(8.0, 5.4))


def train_windows(archive):
    """The windows of JAAD's train split and their videos."""
    sw = SlidingWindow.trajectory_benchmark("jaad").set_params(stride=TRAIN_STRIDE)
    windows = sw.transform(load_jaad(archive, subset="all", split="train"))
    return windows, np.asarray(windows.groups)


def cross_validate(args):
    """The train windows, their videos, the folds, the per-fold errors and the summary rows."""
    windows, groups = train_windows(args.archive)
    if args.quick:
        keep = np.sort(np.random.default_rng(0).choice(len(windows), min(len(windows), 600),
                                                       replace=False))
        windows, groups = windows[keep], groups[keep]
    folds = list(GroupKFold(N_FOLDS).split(groups, groups=groups))
    specs = configs(args.quick)
    print(f"windows: {len(windows)} of {len(np.unique(groups))} train videos, "
          f"{N_FOLDS} folds", flush=True)
    # The longest fits first: VRUNet's, most epochs first.
    jobs = sorted(((i, k) for i in range(len(specs)) for k in range(N_FOLDS)),
                  key=lambda job: (job[0] == 0, -specs[job[0]][1].max_epochs))
    results = Parallel(n_jobs=args.n_jobs)(
        delayed(_score)(specs[i][1], windows[folds[k][0]], windows[folds[k][1]])
        for i, k in jobs)
    scores = {name: [None] * N_FOLDS for name, _ in specs}
    fit_s = {name: 0.0 for name, _ in specs}
    for (i, k), (errors, wall) in zip(jobs, results):
        scores[specs[i][0]][k] = errors
        fit_s[specs[i][0]] += wall
    names = [name for name, _ in specs]
    rows = summarise(scores, names)
    for row in rows:
        row["fit_s"] = fit_s[row["model"]] / N_FOLDS
    return windows, groups, folds, scores, rows


def markdown(windows, groups, folds, rows):
    """The section's text and table."""
    fold_cols = [f"fold {k}" for k in range(N_FOLDS)]
    columns = ["model", *fold_cols, "mse_1.5", "std", "cf_mse", "ratio", "folds_better",
               "fit_s"]
    fmt = {**{c: "{:.0f}" for c in (*fold_cols, "mse_1.5", "std", "cf_mse", "fit_s")},
           "ratio": "{:.3f}"}
    sizes = [len(test) for _, test in folds]
    return (f"JAAD `subset=\"all\"`, the train split's {len(windows)} windows (stride "
            f"{TRAIN_STRIDE}) of {len(np.unique(groups))} videos, `GroupKFold({N_FOLDS})` by "
            f"video ({min(sizes)}-{max(sizes)} held-out windows per fold), `random_state=0`. "
            f"MSE_1.5 per held-out fold, its mean and standard deviation over the folds, "
            f"CF_MSE's mean, `ratio` the mean over the folds of MSE_1.5 over the baseline's "
            f"(the first row) on the same fold, `folds_better` the folds where it is lower; "
            f"`fit_s` seconds per fit (one thread). VRUNet rows: trajectory head alone, box + "
            f"ego action, MLP decoder, `benchmarks.jaad_trajectory`'s settings "
            f"(`VRUNET_MLP`) with the change named.\n\n"
            f"{markdown_table(rows, columns, fmt)}\n\n")


if __name__ == "__main__":
    main()
