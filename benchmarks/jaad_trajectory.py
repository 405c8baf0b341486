"""JAAD trajectory benchmark: 15 observed, 45 predicted frames (PIE / BiTraP / SGNet protocol).

``subset="all"`` (groups dropped), default split, tracks of at least 61
frames, windows with stride 7 on val and test (``SlidingWindow.trajectory_benchmark``).
Tracks are split at gaps in their frame numbers, so test has 13,606 windows where the
reference code's 13,624 (the published figures' test set) include 20 that span a gap
(the docstring of ``SlidingWindow.trajectory_benchmark`` counts them).
Training windows come from the train split with stride 2 (denser windows of
the same tracks). Val selects the configuration; test is predicted once per
row. Models: the constant-velocity baseline, VRUNet (box + context) with the
paper's LSTM trajectory decoder, VRUNet (box + ego action) with the fully connected
one (``traj_decoder="mlp"``), also with action heads (the multi-task effect),
and ``BoxTrajectoryRegressor`` (box, box + ego action).
Errors are broken down by horizon, ego-vehicle action and pedestrian
distance (box height). With ``--dataset pie`` the same protocol runs on PIE
(``load_pie``, its set split; PIE's published setting is the same windows), the
ego-action rows replaced by the OBD ego speed (``ego_speed=True``), next to
PIE's published figures; without PIE's annotations it says where to put them,
prints those figures marked as not reproduced here and exits. Run::

    python -m benchmarks.jaad_trajectory [--quick] [--archive PATH] [--dataset pie --pie PATH]

(11 to 20 minutes on 2 cores with ``--n-jobs 2``; ``--quick`` is a smoke run that writes
nothing).
"""


import numpy as np
from joblib import Parallel, delayed

from benchmarks import _pie
from benchmarks._common import (EGO_COLUMN, JAAD_ARCHIVE, TRAIN_STRIDE, VRUNET_CPU, VRUNET_MLP,
                                Run, parser)
from benchmarks._report import (figure_legend, markdown_table, write_figure, write_results,
                                write_section)
from estimators import BoxTrajectoryRegressor, ConstantVelocity, VRUNetEstimator
from vrufeat.datasets import CONTEXT, load_jaad
from vrufeat.metrics import trajectory_errors
from vrufeat.windows import SlidingWindow


METRICS = ("mse_0.5", "mse_1.0", "mse_1.5", "c_mse", "cf_mse")
#: Published JAAD results (MSE 0.5/1.0/1.5 s, C_MSE, CF_MSE), as DESIGN.md section 5 cites them.
PUBLISHED = {"Linear": (233, 857, 2303, 1565, 6111), "PIEtraj": (110, 399, 1248, 1183, 4780),
             "BiTraP-D": (93, 378, 1206, 1105, 4565), "SGNet-ED": (82, 328, 1049, 996, 4076)}
#: Published PIE results, each with where it was checked: PIEtraj's and BiTraP-D's in the
#: Papers with Code listings of their papers; Linear's and SGNet-ED's were written from
#: memory of the BiTraP and SGNet tables and no source here confirms them.
PUBLISHED_PIE = {
    "PIEtraj": ((58, 200, 636, 596, 2477),
                "Rasouli et al. 2019 (PIE), as "
                "hyper.ai/en/papers/pie-a-large-scale-dataset-and-models-for lists it"),
    "BiTraP-D": ((41, 161, 511, 481, 1949),
                 "Yao et al. 2021 (BiTraP), as "
                 "paperswithcode2.com/paper/157554 lists it"),
    "Linear": ((123, 477, 1365, 950, 3983), "unverified"),
    "SGNet-ED": ((34, 133, 442, 413, 1761), "unverified"),
}
GOAL = "Goal: MSE_1.5 < 850, CF_MSE < 3300."
VEHICLE = ("stopped", "moving slow", "moving fast", "decelerating", "accelerating")
HEIGHT_BINS = (0, 50, 100, 200, np.inf)
VRUNET_EPOCHS = 8
#: The action heads of the multi-task row (the labels JAAD has for every pedestrian).
MULTI_TASKS = ("gait", "attention", "crossing")
#: Name of the multi-task row: VRUNet with action heads.
MULTI_ROW = f"VRUNet multi-task ({', '.join(MULTI_TASKS)} heads)"
#: Test windows drawn in the example-paths figure.
N_EXAMPLES = 4


def candidates(quick, dataset="jaad"):
    """``(row name, inputs, estimator)``, fitted in parallel (VRUNet first: the longest)."""
    lstm = {**VRUNET_CPU, "max_epochs": 1 if quick else VRUNET_EPOCHS}
    mlp = {**VRUNET_CPU, **VRUNET_MLP, **({"max_epochs": 1} if quick else {})}
    bt = {"max_epochs": 2, "random_state": 0} if quick else {"random_state": 0}
    if dataset == "pie":  # no ego action in PIE; its OBD speed instead
        context = mlp_context = "box + context (traffic objects, ego speed)"
        # PIE's context has no ego action (always unknown): the traffic objects alone
        objects = tuple(j for j in range(len(CONTEXT)) if j != EGO_COLUMN)
        vr_context = mlp_vr_context = dict(modalities=("box", "context"), ego_speed=True,
                                           context_columns=objects)
        bt_ego = ("box + ego speed", BoxTrajectoryRegressor(ego_column=None, ego_speed=True,
                                                            **bt))
    else:
        context, mlp_context = "box + context (scene, ego action)", "box + ego action"
        vr_context = dict(modalities=("box", "context"))
        mlp_vr_context = dict(vr_context, context_columns=(EGO_COLUMN,))
        bt_ego = ("box + ego action", BoxTrajectoryRegressor(**bt))
    # VRUNet on boxes alone, and the LSTM decoder with action heads, are left out: the
    # LSTM decoder's fits are the bulk of the run.
    return [
        ("VRUNet trajectory head, LSTM decoder", context,
         VRUNetEstimator(tasks=(), **vr_context, **lstm)),
        ("VRUNet trajectory head, MLP decoder", mlp_context,
         VRUNetEstimator(tasks=(), **mlp_vr_context, **mlp)),
        (f"{MULTI_ROW}, MLP decoder", mlp_context,
         VRUNetEstimator(tasks=MULTI_TASKS, **mlp_vr_context, **mlp)),
        ("BoxTrajectoryRegressor", "box", BoxTrajectoryRegressor(ego_column=None, **bt)),
        ("BoxTrajectoryRegressor", *bt_ego),
    ]


def _fit(estimator, X, y):
    with Run() as run:  # a worker process: one thread
        estimator.fit(X, y)
    return estimator, run.wall_s


def errors_of(model, ws):
    return trajectory_errors(ws.y["trajectory"], model.predict_trajectory(ws.X))


def breakdown(pred, ws, name):
    """Errors of predictions ``pred`` of windows ``ws`` by horizon, ego action and box height."""
    true = ws.y["trajectory"]
    sq = np.square(pred - true).mean(axis=2)  # (n, 45): MSE over the corners per frame
    rows = [{"model": name, "group": "horizon", "value": f"frame {f} ({f / 30:.1f} s)",
             "n": len(ws), "mse_frame": float(sq[:, f - 1].mean())} for f in (15, 30, 45)]
    vehicle = ws.X["context"][:, -1, list(ws.context_names).index("vehicle")]
    height = ws.X["box"][:, -1, 3] - ws.X["box"][:, -1, 1]
    groups = [("ego action", VEHICLE[v] if v >= 0 else "unknown", vehicle == v)
              for v in np.unique(vehicle)]
    for lo, hi in zip(HEIGHT_BINS[:-1], HEIGHT_BINS[1:]):
        label = f"height {lo}-{hi:.0f} px" if np.isfinite(hi) else f"height >= {lo} px"
        groups.append(("distance", label, (height >= lo) & (height < hi)))
    for group, value, mask in groups:
        if mask.sum() == 0:
            continue
        e = trajectory_errors(true[mask], pred[mask])
        rows.append({"model": name, "group": group, "value": value, "n": int(mask.sum()),
                     "mse_1.5": e["mse_1.5"], "cf_mse": e["cf_mse"]})
    return rows


def draw_horizon(curves):
    """Figure: test MSE (squared pixels, over the corners) at each predicted frame, per model."""
    def draw(fig):
        ax = fig.subplots()
        for label, curve in curves.items():
            ax.plot(np.arange(1, len(curve) + 1) / 30, curve, label=label)
        ax.set(xlabel="time after the last observed frame (s)", yscale="log",
               ylabel="MSE (px²)", title="Trajectory error against the horizon (test)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="small")
    return draw


def example_windows(ws, n, rng):
    """``n`` test windows of distinct videos whose pedestrian moves at least 60 px."""
    centre = lambda b: (b[..., :2] + b[..., 2:]) / 2  # noqa: E731
    moved = np.linalg.norm(centre(ws.y["trajectory"][:, -1]) - centre(ws.X["box"][:, -1]),
                           axis=1)
    chosen, videos = [], set()
    for i in rng.permutation(np.flatnonzero(moved >= 60)):
        if ws.groups[i] not in videos:
            videos.add(ws.groups[i])
            chosen.append(int(i))
        if len(chosen) == n:
            break
    return np.array(chosen)


def draw_paths(ws, index, predictions):
    """Figure: observed, true and predicted box centres of some windows, a panel each.

    Each panel is zoomed on its pedestrian (y down, as in the image); a dot marks
    where each path ends (the last observed or predicted frame).
    """
    def centres(b):
        return (b[..., :2] + b[..., 2:]) / 2

    #: (colour, line style, width) of the truth and of each predictor, in that order.
    styles = [("C2", "-", 2.0), ("C0", "-.", 1.5), ("C1", "--", 1.5), ("0.45", ":", 1.5)]

    def draw(fig):
        axes = fig.subplots(1, len(index), squeeze=False)[0]
        for ax, i in zip(axes, index):
            height = np.ptp(ws.X["box"][i][-1, 1::2])  # at the last observed frame
            paths = [("observed", ws.X["box"][i], ("k", "-", 2.0)),
                     *zip(["true future", *predictions],
                          [ws.y["trajectory"][i], *(p[i] for p in predictions.values())],
                          styles)]
            for name, path, (colour, style, width) in paths:
                xy = centres(path)
                ax.plot(*xy.T, color=colour, ls=style, lw=width, label=name)
                ax.plot(*xy[-1], "o", color=colour, ms=4)
            points = np.concatenate([centres(path) for _, path, _ in paths])
            middle = (points.min(0) + points.max(0)) / 2
            half = max(np.ptp(points, axis=0).max() / 2 * 1.15, 20)
            ax.set(xlim=(middle[0] - half, middle[0] + half),
                   ylim=(middle[1] + half, middle[1] - half), aspect="equal",
                   xlabel="x (px)", title=f"{ws.groups[i]}, box {height:.0f} px tall")
            ax.grid(True, alpha=0.3)
        axes[0].set_ylabel("y (px)")
        figure_legend(fig, ncols=3)
    return draw


def published_rows(dataset):
    """The published rows of ``dataset``'s table, each with its source."""
    if dataset == "pie":
        return [{"model": k, "inputs": "published", **dict(zip(METRICS, v)), "source": src}
                for k, (v, src) in PUBLISHED_PIE.items()]
    return [{"model": k, "inputs": "published", **dict(zip(METRICS, v)),
             "source": "DESIGN.md section 5"} for k, v in PUBLISHED.items()]


def load_tracks(args):
    """``{split: TrackSet}`` of the data set, or None where PIE's annotations are absent."""
    if args.dataset == "pie":
        return _pie.load_splits(args.pie)
    return {split: load_jaad(args.archive, subset="all", split=split)
            for split in ("train", "val", "test")}


def cut_windows(tracks, dataset, quick, rng):
    """Train (stride ``TRAIN_STRIDE``), val and test windows of the trajectory protocol."""
    def windows(split, stride=None):
        sw = SlidingWindow.trajectory_benchmark(dataset)
        if stride is not None:
            sw.set_params(stride=stride)
        ws = sw.transform(tracks[split])
        if quick:
            ws = ws[np.sort(rng.choice(len(ws), min(len(ws), 600), replace=False))]
        return ws

    return windows("train", TRAIN_STRIDE), windows("val"), windows("test")


def fit_models(train, val, args):
    """``(name, inputs, fitted model, fit seconds)``: constant velocity first, then the rest.

    The constant-velocity baseline's averaging window is chosen on val; the other
    models are fitted in parallel. Also returns the baseline's val errors.
    """
    cv_val = {n: errors_of(ConstantVelocity(n_frames=n).fit(train.X, train.y), val)
              for n in (None, 10, 5)}
    best_n = min(cv_val, key=lambda n: cv_val[n]["mse_1.5"])
    cv = ConstantVelocity(n_frames=best_n).fit(train.X, train.y)
    specs = candidates(args.quick, args.dataset)
    fitted = Parallel(n_jobs=args.n_jobs)(
        delayed(_fit)(est, train.X, train.y) for _, _, est in specs)
    models = [(f"ConstantVelocity (last {best_n or 15} frames)", "box", cv, 0.0)]
    models += [(name, inputs, est, wall) for (name, inputs, _), (est, wall)
               in zip(specs, fitted)]
    return models, cv_val


def score(models, val, test):
    """One row per model (test and val errors, error per frame) and its test predictions."""
    rows, predictions = [], []
    for model_name, inputs, model, wall in models:
        pred = model.predict_trajectory(test.X)
        predictions.append(pred)
        row = {"model": model_name, "inputs": inputs, "fit_s": wall}
        row.update(trajectory_errors(test.y["trajectory"], pred))
        row.update({f"val_{k}": v for k, v in errors_of(model, val).items()})
        row["mse_per_frame"] = np.square(pred - test.y["trajectory"]).mean(axis=(0, 2)).tolist()
        rows.append(row)
        print({k: (round(v) if isinstance(v, float) else v) for k, v in row.items()
               if k != "mse_per_frame"}, flush=True)
    return rows, predictions


def best_on_val(rows, prefix=""):
    """Index of the row (past constant velocity) named ``prefix...`` with the lowest val MSE_1.5."""
    return min((i for i in range(1, len(rows)) if rows[i]["model"].startswith(prefix)),
               key=lambda i: rows[i]["val_mse_1.5"])


def analyse(rows, predictions, test):
    """Mark the row selected on val; the error breakdown, the multi-task sentence, the figures'
    rows (``{row index: label}``) and the selected row's label."""
    best = best_on_val(rows)
    rows[best]["selected_on_val"] = True
    label = f"{rows[best]['model']} ({rows[best]['inputs']})"
    single, multi = (next(i for i, r in enumerate(rows) if r["model"] == name)
                     for name in ("VRUNet trajectory head, MLP decoder",
                                  f"{MULTI_ROW}, MLP decoder"))
    vrunet, dedicated = best_on_val(rows, "VRUNet"), best_on_val(rows, "BoxTraj")
    # The best VRUNet beside the best model: where the multi-task network loses.
    details = breakdown(predictions[best], test, label)
    if vrunet != best:
        details += breakdown(predictions[vrunet], test,
                             f"{rows[vrunet]['model']} ({rows[vrunet]['inputs']})")
    details += breakdown(predictions[0], test, rows[0]["model"])
    effect = (f"Multi-task effect (MLP decoder, {rows[multi]['inputs']}; test MSE_1.5 / "
              f"CF_MSE): trajectory head alone {rows[single]['mse_1.5']:.0f} / "
              f"{rows[single]['cf_mse']:.0f}, with the {', '.join(MULTI_TASKS)} heads "
              f"{rows[multi]['mse_1.5']:.0f} / {rows[multi]['cf_mse']:.0f} "
              f"({rows[multi]['mse_1.5'] / rows[single]['mse_1.5']:.3f}x).")
    shown = {vrunet: f"{rows[vrunet]['model']} ({rows[vrunet]['inputs']})",
             dedicated: f"BoxTrajectoryRegressor ({rows[dedicated]['inputs']})",
             0: "constant velocity"}
    return details, effect, shown, label


def draw_figures(name, rows, predictions, test, shown):
    """The horizon and example-path figures; their RESULTS.md Markdown."""
    return "\n\n".join([
        write_figure(name, "horizon", draw_horizon(
            {f"{r['model']} ({r['inputs']})": r["mse_per_frame"] for r in rows}),
            "Test MSE at each predicted frame (log scale), every model", size=(8.0, 4.5)),
        write_figure(name, "paths", draw_paths(
            test, example_windows(test, N_EXAMPLES, np.random.default_rng(0)),
            {label: predictions[i] for i, label in shown.items()}),
            f"Box centres of {N_EXAMPLES} test windows of different videos (seeded draw "
            "among pedestrians moving >= 60 px), each panel zoomed on its pedestrian: "
            "0.5 s observed (black), 1.5 s true future (green), the best VRUNet on val "
            "(blue dash-dot), the best BoxTrajectoryRegressor on val (orange dashed), "
            "constant velocity (grey dotted); dots: the last frame of each path",
            size=(12, 4.4))])


def main(argv=None):
    p = parser(__doc__, quick="smoke run on a subset; writes nothing")
    p.add_argument("--archive", default=str(JAAD_ARCHIVE), help="JAAD annotations")
    p.add_argument("--dataset", choices=("jaad", "pie"), default="jaad")
    p.add_argument("--pie", default=str(_pie.DEFAULT), help="PIE annotations folder")
    p.add_argument("--n-jobs", type=int, default=4, help="parallel fits")
    args = p.parse_args(argv)
    name, dataset = f"{args.dataset}_trajectory", args.dataset.upper()
    published = published_rows(args.dataset)
    with Run() as run:
        tracks = load_tracks(args)
        if tracks is None:
            _pie.report_absent(name, args.pie, published, ["model", "inputs", *METRICS, "source"],
                               {c: "{:.0f}" for c in METRICS}, args.quick)
            return
        train, val, test = cut_windows(tracks, args.dataset, args.quick,
                                       np.random.default_rng(0))
        print(f"windows: train {len(train)} (stride {TRAIN_STRIDE}), val {len(val)}, "
              f"test {len(test)}", flush=True)
        models, cv_val = fit_models(train, val, args)
        rows, predictions = score(models, val, test)
        details, effect, shown, label = analyse(rows, predictions, test)
    figures = "" if args.quick else draw_figures(name, rows, predictions, test, shown)
    columns = ["model", "inputs", *METRICS, "val_mse_1.5", "fit_s", "source"]
    fmt = {c: "{:.0f}" for c in (*METRICS, "val_mse_1.5", "fit_s")}
    table = markdown_table(published + rows, columns, fmt)
    detail_table = markdown_table(details, ["model", "group", "value", "n", "mse_frame",
                                            "mse_1.5", "cf_mse"],
                                  {c: "{:.0f}" for c in ("mse_frame", "mse_1.5", "cf_mse")})
    split = "`subset=\"all\"`, default split" if args.dataset == "jaad" else \
        "the set split (train set01, 02, 04; val set05, 06; test set03)"
    md = (f"{dataset} {split}, 15 observed + 45 predicted frames; test "
          f"{len(test)} windows (stride 7), val {len(val)}, train {len(train)} (stride "
          f"{TRAIN_STRIDE}). Squared pixels; test columns, then `val_mse_1.5` (the "
          f"selection criterion). Selected on val: **{label}**. "
          f"{GOAL if args.dataset == 'jaad' else ''}\n\n{table}\n\n{effect}\n\n"
          f"Where the error comes from (test; MSE over the corners at single frames, and the "
          f"errors per ego-vehicle action at the last observed frame and per box height "
          f"there):\n\n{detail_table}\n\n{figures}\n")
    print(md)
    if args.quick:
        return
    write_results(name, {
        "protocol": f"{dataset} {split}, obs 15, pred 45, stride 7, tracks >= 61",
        "train_stride": TRAIN_STRIDE, "n_windows": {"train": len(train), "val": len(val),
                                                    "test": len(test)},
        "rows": rows, "published": published, "breakdown": details,
        "constant_velocity_val": {str(k): v for k, v in cv_val.items()}, "wall_s": run.wall_s})
    write_section(name, md, run.wall_s)


if __name__ == "__main__":
    main()
