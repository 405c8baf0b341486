"""Gait average precision against the number of training videos: ResNets, linear, boosting.

The paper table's gait models learn from 35 synthetic videos; on them, under grouped
cross-validation (``benchmarks.paper_table_cv``), the default ``GaitClassifier`` tied logistic
regression on the pooled leg geometry. This asks whether that is a small-data effect,
and what learning from both legs' order (``mirror=LegGeometry.LEG_SWAP``) adds.
All models read the same input, the paper's leg geometry (``LegGeometry`` then
``TemporalImputer``), as in ``benchmarks.paper_table``:

- ``resnets``: ``GaitClassifier`` with its defaults, ``random_state`` 0 and 1;
- ``resnets + leg swap``: the same, also trained on every window with the right and
  left leg exchanged (the paper table's gait model on pose);
- ``linear``: the paper table's linear row (logistic regression on the standardised
  ``TemporalPooling`` statistics);
- ``boosting``: ``HistGradientBoostingClassifier`` on the same statistics.

They train on the windows of the first 35, 70, 140 and all of the videos of
``make_pedestrians(800, random_state=7)`` (nested sets) and are scored on the windows of
independent videos, ``make_pedestrians(300, random_state=8)``. The ``oracle`` is the
test windows' labels before the generator's label noise (the same pedestrians with
``label_noise=0``) taken as the score: the AP a model that knew each pedestrian's true
gait would reach on the noisy labels. Run::

    python -m benchmarks.gait_learning_curve [--quick] [--n-jobs 2]

(about 20 minutes on 2 cores; ``--quick`` is a smoke run on a few videos with
``paper_table``'s quick settings that writes nothing).
"""


import numpy as np
import torch
from joblib import Parallel, delayed
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.pipeline import make_pipeline

from benchmarks import _paper as paper
from benchmarks._common import Run, parser
from benchmarks._report import (chance_line, figure_legend, markdown_table, write_figure,
                                write_results, write_section)
from vrufeat.datasets import make_pedestrians
from vrufeat.metrics import task_average_precision
from vrufeat.pose import LegGeometry
from vrufeat.temporal import TemporalPooling

TRAIN_TRACKS, TEST_TRACKS = 800, 300
#: Training videos of each point of the curve; None is all of them.


VIDEOS = (35, 70, 140, None)
SEEDS = (0, 1)
SWAP = "resnets + leg swap"
RESNETS = ("resnets", SWAP)
MODELS = (*RESNETS, "linear", "boosting")
COLORS = {"resnets": "C0", SWAP: "C4", "linear": "C2", "boosting": "C1"}
#: The differences the text reports: first minus second.
PAIRS = (("resnets", "linear"), (SWAP, "linear"), (SWAP, "resnets"), ("boosting", SWAP))
COLUMNS = ["obs", "videos", "windows", "model", "ap", "oracle"]


def first_videos(windows, n_videos):
    """The windows of the first ``n_videos`` videos in order of appearance (all for None).

    Examples
    --------
    >>> from vrufeat.datasets import make_pedestrians
    >>> ws = paper.windows(15, 10).transform(make_pedestrians(9, random_state=0))
    >>> len(set(first_videos(ws, 2).groups))
    2
    """
    groups = np.asarray(windows.groups)
    _, first = np.unique(groups, return_index=True)
    order = groups[np.sort(first)]
    keep = order if n_videos is None else order[:n_videos]
    if n_videos is not None and len(keep) < n_videos:
        raise ValueError(f"{n_videos} videos asked for, the windows have {len(order)}")
    return windows[np.flatnonzero(np.isin(groups, keep))]


def oracle_ap(y, y_clean):
    """AP of the labels before label noise, used as the score, against the noisy labels.

    Windows where either label is unknown (``-1``) are left out.

    Examples
    --------
    >>> import numpy as np
    >>> round(oracle_ap(np.array([1, 1, 0, 0, -1]), np.array([1, 0, 0, 0, 1])), 3)
    0.75
    """
    known = (y >= 0) & (y_clean >= 0)
    clean = y_clean[known].astype(float)
    return task_average_precision("gait", y[known], np.c_[1 - clean, clean])


def label_wrong(y, y_clean):
    """Fraction of the windows with both labels known whose label the noise changed."""
    known = (y >= 0) & (y_clean >= 0)
    return float(np.mean(y[known] != y_clean[known]))


def model(kind, split, seed=0):
    """The gait model ``kind`` (a ``MODELS`` entry) on ``split``'s leg geometry, unfitted."""
    if kind == "linear":
        return paper.linear_model(split, "gait")
    resnet = paper.gait_model(split)
    if kind == "boosting":
        return make_pipeline(resnet[:-1], TemporalPooling(),
                             HistGradientBoostingClassifier(random_state=0))
    resnet[-1].set_params(random_state=seed, mirror=LegGeometry.LEG_SWAP if kind == SWAP
                          else None)
    return resnet


def _score(split, kind, seed):
    torch.set_num_threads(1)  # a worker process: one thread
    fitted = paper.fit_task(model(kind, split, seed), split, "gait")
    return task_average_precision("gait", split.test.y["gait"],
                                  fitted.predict_proba(split.test.X))


def curve(settings, train_tracks, test_tracks, clean_test_tracks, videos, seeds, n_jobs):
    """Rows of test AP per observation length, training videos and model; the oracles."""
    jobs, oracles = [], {}
    for obs in paper.OBS_LENS:
        train_all = paper.windows(obs, settings.train_stride).transform(train_tracks)
        test = paper.windows(obs, settings.test_stride).transform(test_tracks)
        clean = paper.windows(obs, settings.test_stride).transform(clean_test_tracks)
        known = test.y["gait"][test.y["gait"] >= 0]
        oracles[obs] = {"ap": oracle_ap(test.y["gait"], clean.y["gait"]),
                        "label_wrong": label_wrong(test.y["gait"], clean.y["gait"]),
                        "positives": float(np.mean(known == 1))}  # a random ranking's AP
        for n in videos:
            train = first_videos(train_all, n)
            split = paper.Split("synthetic", obs, train, test, None, None, settings, None)
            n_videos = len(np.unique(np.asarray(train.groups)))
            for kind in MODELS:
                for seed in (seeds if kind in RESNETS else (0,)):
                    jobs.append(((obs, n_videos, len(train), kind, seed), split))
    jobs.sort(key=lambda job: (job[0][3] != SWAP, job[0][3] not in RESNETS, -job[0][2]))
    aps = Parallel(n_jobs=n_jobs)(delayed(_score)(split, key[3], key[4]) for key, split in jobs)
    by_point = {}
    for ((obs, n_videos, n_windows, kind, _), _), ap in zip(jobs, aps):
        by_point.setdefault((obs, n_videos, n_windows, kind), []).append(float(ap))
    rows = [{"obs": obs, "videos": n_videos, "windows": n_windows, "model": kind,
             "ap": float(np.mean(v)), "ap_per_seed": v}
            for (obs, n_videos, n_windows, kind), v in sorted(by_point.items())]
    return rows, oracles


def differences(rows):
    """One sentence per observation length: the AP differences of ``PAIRS`` at each size."""
    ap = {(r["obs"], r["videos"], r["model"]): r["ap"] for r in rows}
    parts = []
    for obs in sorted({r["obs"] for r in rows}):
        sizes = sorted({r["videos"] for r in rows if r["obs"] == obs})
        pairs = "; ".join(
            f"{a} minus {b} " + ", ".join(f"{ap[obs, n, a] - ap[obs, n, b]:+.3f}" for n in sizes)
            for a, b in PAIRS)
        parts.append(f"Obs {obs}, at {', '.join(map(str, sizes))} videos: {pairs}.")
    return " ".join(parts)


def draw_curve(rows, oracles):
    """Figure: test AP against training videos, one panel per observation length."""
    def draw(fig):
        axes = fig.subplots(1, len(oracles), sharey=True, squeeze=False)[0]
        for ax, (obs, oracle) in zip(axes, sorted(oracles.items())):
            for kind in MODELS:
                pts = [r for r in rows if r["obs"] == obs and r["model"] == kind]
                x = [r["videos"] for r in pts]
                ax.plot(x, [r["ap"] for r in pts], "o-", color=COLORS[kind], label=kind)
                if kind in RESNETS:
                    for r in pts:
                        ax.plot([r["videos"]] * len(r["ap_per_seed"]), r["ap_per_seed"], ".",
                                color=COLORS[kind], alpha=0.5)
            ax.axhline(oracle["ap"], ls="-.", color="k", lw=1,
                       label="oracle (labels before noise)")
            chance_line(ax, oracle["positives"], label="chance (test positive rate)")
            ax.set(xscale="log", xlabel="training videos", title=f"obs {obs} frames")
            ax.set_xticks(x, [str(v) for v in x])
            ax.set_xticks([], minor=True)
            ax.grid(True, alpha=0.3)
        axes[0].set_ylabel("gait AP on independent test videos")
        figure_legend(fig, fontsize="small", ncols=3)
    return draw


def main(argv=None):
    p = parser(__doc__)
    p.add_argument("--n-jobs", type=int, default=2, help="parallel fits")
    args = p.parse_args(argv)
    settings = paper.QUICK if args.quick else paper.Settings()
    n_train, n_test = (24, 12) if args.quick else (TRAIN_TRACKS, TEST_TRACKS)
    videos = (2, None) if args.quick else VIDEOS
    seeds = SEEDS[:1] if args.quick else SEEDS
    with Run() as run:
        train = make_pedestrians(n_train, random_state=7)
        test = make_pedestrians(n_test, random_state=8)
        clean = make_pedestrians(n_test, random_state=8, label_noise=0.0)
        rows, oracles = curve(settings, train, test, clean, videos, seeds, args.n_jobs)
    wall = run.wall_s
    table_rows = [{**r, "oracle": oracles[r["obs"]]["ap"]} for r in rows]
    fmt = {"ap": "{:.3f}", "oracle": "{:.3f}"}
    sizes = sorted({r["videos"] for r in rows})
    md = (f"Synthetic pose, gait only. Train: the first "
          f"{', '.join(map(str, sizes[:-1]))} and all {sizes[-1]} videos of "
          f"`make_pedestrians({n_train}, random_state=7)`, windows of stride "
          f"{settings.train_stride}; test: `make_pedestrians({n_test}, random_state=8)`, "
          f"stride {settings.test_stride} (independent videos). Input of every model: "
          f"`LegGeometry` + `TemporalImputer`. `resnets`: `GaitClassifier` defaults, mean AP "
          f"over `random_state` {', '.join(map(str, seeds))}; `{SWAP}`: the same, also "
          f"trained on every window with the legs exchanged (`mirror=LegGeometry.LEG_SWAP`, the "
          f"paper table's gait model); `linear`: logistic regression "
          f"on the standardised `TemporalPooling` statistics (the paper table's linear row); "
          f"`boosting`: `HistGradientBoostingClassifier(random_state=0)` on the same "
          f"statistics. `oracle`: the AP of the test labels before label noise used as the "
          f"score (labels changed by the noise: "
          + ", ".join(f"{o['label_wrong']:.3f} at obs {obs}" for obs, o in oracles.items())
          + f"). {differences(rows)}\n\n{markdown_table(table_rows, COLUMNS, fmt)}\n\n")
    if not args.quick:
        md += write_figure("gait_learning_curve", "ap", draw_curve(rows, oracles),
                           "Gait AP on independent test videos against the number of "
                           "training videos, per model; dash-dot: the oracle, dashed: chance",
                           size=(9.0, 4.6))
    print(md)
    if args.quick:
        return rows, oracles
    write_results("gait_learning_curve", {"wall_s": wall, "rows": rows,
                                          "oracles": {str(k): v for k, v in oracles.items()}})
    write_section("gait_learning_curve", md, wall)
    print(f"done in {wall:.0f} s")
    return rows, oracles


if __name__ == "__main__":
    main()
