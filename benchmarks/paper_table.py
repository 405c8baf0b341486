"""The VRUNet paper's table of average precision per task, on JAAD and synthetic pedestrians.

Rows are model specs (``ROWS``): the observation lengths a model runs at and
a function that fits it on a :class:`benchmarks._paper.Split` and returns its rows,
each a name and one :class:`benchmarks._paper.Cell` per task. Adding a model is a
function and one line in ``ROWS``.
Test windows come from the JAAD default video split (synthetic: a seeded
split by video); any tuning uses ``GroupKFold`` by video inside train.

Run ``python -m benchmarks.paper_table`` (about 30 minutes on 2 shared cores) or
``--quick`` for a smoke run (a minute; writes nothing).
"""

import time

import numpy as np
import torch
from sklearn import config_context
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.model_selection import GridSearchCV, GroupKFold
from sklearn.pipeline import make_pipeline, make_union

from benchmarks._common import Run, parser
from benchmarks._paper import (COLUMNS, LINEAR_ROW, LINEAR_TASKS, OBS_LENS, QUICK, TASKS, Cell,
                               Settings, attention_model, distraction_model, feature_inputs,
                               fit_task, gait_model, linear_model, predict_task, scene, splits,
                               test_cell)
from benchmarks._report import (chance_line, legend_below, markdown_table, write_figure,
                                write_results, write_section)
from estimators import (ActionStates, CrossingSVM, GaitClassifier, VRUNetEstimator, known_labels,
                        observed_labels)
from estimators.nn import ResNet1d
from vrufeat.boxes import BoxFeatures
from vrufeat.leakage import check_inputs
from vrufeat.metrics import make_task_scorer, task_average_precision
from vrufeat.pose import ArmAngles, HeadKeypoints, LegGeometry
from vrufeat.temporal import TemporalPooling


#: The paper's table (AP %, DESIGN.md section 5), on its random window split.
PAPER = [
    {"model": "AlexNet-Crop (JAAD)", "gait": 83.45, "attention": 80.23},
    {"model": "Context (JAAD)", "crossing": 62.73},
    {"model": "Modular 0.5 s", "gait": 91.32, "attention": 87.5, "distraction": 86.45,
     "orientation": 83.52, "crossing": 66.87},
    {"model": "Modular 1 s", "gait": 93.27, "attention": 89.35, "distraction": 87.43,
     "orientation": 83.27, "crossing": 67.34},
    {"model": "VRUNet 1 s", "gait": 79.35, "attention": 78.27, "distraction": 81.23,
     "orientation": 82.37, "crossing": 73.47},
]


# -- estimators -------------------------------------------------------------------


# -- fitting and scoring ------------------------------------------------------------


def tuned_svm(states_train, y, groups):
    """CrossingSVM with C chosen by GroupKFold over the train videos.

    Metadata routing also gives the videos to the SVM's fit: its probability
    calibration folds keep videos whole.
    """
    with config_context(enable_metadata_routing=True):
        search = GridSearchCV(CrossingSVM(class_weight="balanced").set_fit_request(groups=True),
                              {"C": [0.3, 1.0, 3.0]}, cv=GroupKFold(n_splits=3),
                              scoring=make_task_scorer("crossing"))
        return search.fit(states_train, y, groups=groups)


# -- rows ---------------------------------------------------------------------------

def modular(split):
    """The paper's modular system: one model per task, XNG on per-frame predicted states.

    Also the same XNG with the box kinematics of each frame appended (beyond the paper).
    """
    context_names = split.train.context_names
    cells = {}
    X = split.test.X
    gait = fit_task(gait_model(split), split, "gait")
    cells["gait"] = test_cell(split, "gait", predict_task(gait, X, "gait"),
                              f"{feature_inputs(split)}, ResNet-10"
                              + (", legs also swapped" if split.has_pose else ""))
    att = fit_task(attention_model(split), split, ("attention", "orientation"))
    for task in ("attention", "orientation"):
        cells[task] = test_cell(split, task, predict_task(att, X, task),
                                f"{feature_inputs(split)}, ResNet-10 (joint)")
    if split.has_pose:
        dist = fit_task(distraction_model(split), split, "distraction")
        cells["distraction"] = test_cell(split, "distraction", dist.predict_proba(X),
                                         "pose (ArmAngles mean), RBF SVC")
    else:
        cells["distraction"] = Cell(None, "n/a (no pose)")

    # XNG: the action models are refitted inside ActionStates on half-windows, so that
    # every one of the last frames has a state computed from the frames up to it. The
    # SVM learns from out-of-fold states (3 folds by video), as it sees on test.
    window = split.obs_len // 2 + 1
    models = {"gait": gait_model(split), "attention": attention_model(split)}
    if split.has_pose:
        models["distraction"] = distraction_model(split)
    states = ActionStates(**models, context=[scene(split), BoxFeatures()], window=window, cv=3)
    train = known_labels(split.train, "crossing")
    Z_train = states.fit_transform(train.X, train.y, groups=train.groups)
    Z_test = states.transform(split.test.X)
    names = states.feature_names_
    n_box = len(BoxFeatures().fit(train.X).get_feature_names_out())
    used = ["box", *context_names] + (["pose"] if split.has_pose else [])
    check_inputs(used, subset="beh", regime="annotated")
    what = (f"states ({', '.join(models)}) of the last {states.n_frames_} frames, "
            f"each from {window} frames, + scene (light/sign, crosswalk, lane width)")
    xng = {}
    for key, cols, inputs in [("plain", slice(0, len(names) - n_box), what),
                              ("box", slice(None), what + " + box kinematics")]:
        svm = tuned_svm(Z_train[..., cols], train.y["crossing"], train.groups)
        xng[key] = test_cell(split, "crossing", svm.predict_proba(Z_test[..., cols]),
                             f"{inputs} (C={svm.best_params_['C']})")
    cells["crossing"] = xng["plain"]
    return {"Modular": cells, "Modular, XNG + box kinematics": {"crossing": xng["box"]}}


def modular_oracle(split):
    """XNG from the annotated states of the observed frames: the modular upper bound."""
    train = observed_labels(known_labels(split.train, "crossing"), split.tracks_train)
    test = observed_labels(split.test, split.tracks_test)
    states = ActionStates(oracle=True, context=scene(split)).fit(train.X)
    Z_train, Z_test = states.transform(train.X), states.transform(test.X)
    svm = tuned_svm(Z_train, train.y["crossing"], train.groups)
    check_inputs(["labels", *split.train.context_names], subset="beh", regime=None)
    return {"Modular, oracle states": {"crossing": test_cell(
        split, "crossing", svm.predict_proba(Z_test),
        f"annotated states (gait, attention, orientation, distraction) of all "
        f"{split.obs_len} frames + scene (C={svm.best_params_['C']})")}}


def pooled_features(split):
    parts = [make_pipeline(BoxFeatures(), TemporalPooling()),
             make_pipeline(scene(split), TemporalPooling(stats=("mean", "last")))]
    if split.has_pose:
        parts += [make_pipeline(f, TemporalPooling()) for f in
                  (LegGeometry(), HeadKeypoints(), ArmAngles())]
    return make_union(*parts)


def hgb_baseline(split):
    """What a user would try first: gradient boosting on temporal statistics."""
    what = ("pooled stats of box kinematics + scene" + (" + pose features" if split.has_pose
                                                         else "") + ", HistGradientBoosting")
    cells = {}
    for task in TASKS:
        if task == "distraction" and not split.has_pose:
            cells[task] = Cell(None, "n/a (no pose)")
            continue
        model = make_pipeline(pooled_features(split),
                              HistGradientBoostingClassifier(random_state=0))
        model = fit_task(model, split, task)
        cells[task] = test_cell(split, task, model.predict_proba(split.test.X), what)
    return {"HGB on pooled stats": cells}


def linear_baseline(split):
    """The ResNets' linear baseline: logistic regression on their pooled, standardised inputs."""
    cells = {}
    for task in LINEAR_TASKS:
        linear = fit_task(linear_model(split, task), split, task)
        cells[task] = test_cell(split, task, linear.predict_proba(split.test.X),
                                f"{feature_inputs(split)} pooled, logistic regression")
    return {LINEAR_ROW: cells}


def vrunet(split):
    """VRUNet, one multi-task network (with its trajectory head) on the modalities present.

    The trajectory loss's weight is chosen on the validation windows (mean AP over the
    tasks), since the trajectory's mean squared error can outweigh every cross-entropy.
    """
    mods = tuple(m for m in ("pose", "box", "scene", "context") if m in split.train.X)
    check_inputs([m for m in mods if m != "context"] + list(split.train.context_names),
                 subset="beh", regime="annotated")
    s = split.settings
    train = known_labels(split.train, TASKS, how="any")
    tasks = tuple(t for t in TASKS if (train.y[t] >= 0).any())
    val = known_labels(split.val, tasks, how="any")
    fitted = {}
    for weight in s.vrunet_traj_weights:
        # Distraction is the rarest positive class (24% of synthetic windows): balanced.
        net = VRUNetEstimator(modalities=mods, tasks=tasks, max_epochs=s.vrunet_max_epochs,
                              lr=s.lr, early_stopping=True, patience=s.vrunet_patience,
                              lr_schedule=None, filters=2 * s.width, hidden=2 * s.width,
                              batch_size=64, class_weight={"distraction": "balanced"},
                              traj_weight=weight, flip_average=True, random_state=0)
        net.fit(train.X, train.y, X_val=val.X, y_val=val.y)
        val_ap = np.mean([task_average_precision(t, val.y[t], p)
                          for t, p in zip(net.tasks_, net.predict_proba(val.X))])
        fitted[weight] = (val_ap, net)
        print(f"  VRUNet {split.data} obs {split.obs_len}: traj_weight {weight} "
              f"val mean AP {val_ap:.3f}", flush=True)
    weight = max(fitted, key=lambda w: fitted[w][0])
    net = fitted[weight][1]
    proba = dict(zip(net.tasks_, net.predict_proba(split.test.X)))
    what = (f"{' + '.join(mods)} (context: scene, ego action, lane count), multi-task net, "
            f"traj_weight {weight} (val mean AP "
            + ", ".join(f"{w}: {fitted[w][0]:.3f}" for w in fitted) + ")")
    return {"VRUNet": {t: test_cell(split, t, proba[t], what) if t in proba
                       else Cell(None, "n/a (no labels)") for t in TASKS}}


#: (observation lengths, function returning {row name: {task: Cell}}). One line per model.
ROWS = [
    (OBS_LENS, modular),
    (OBS_LENS, modular_oracle),
    (OBS_LENS, hgb_baseline),
    (OBS_LENS, linear_baseline),
    ((30,), vrunet),
]


# -- data -----------------------------------------------------------------------


# -- speed ----------------------------------------------------------------------

def speed(split):
    """GaitClassifier's fit time per epoch against a plain torch loop, same module and data."""
    s = split.settings
    train = known_labels(split.train, "gait")
    X = BoxFeatures().fit_transform(train.X)
    y = train.y["gait"].astype(np.int64)
    # One network, as the plain loop trains (the default is an ensemble).
    params = dict(max_epochs=s.speed_epochs, width=s.width, lr=s.lr, n_members=1,
                  linear_weight=0.0, random_state=0)

    def wrapper():
        GaitClassifier(**params).fit(X, y)

    def plain():
        torch.manual_seed(0)
        module = ResNet1d(n_features=X.shape[2], n_outputs=2, width=s.width, stats=True)
        optimizer = torch.optim.Adam(module.parameters(), lr=s.lr)
        loss_fn = torch.nn.CrossEntropyLoss()
        Xt, yt = torch.from_numpy(X), torch.from_numpy(y)
        module.train()
        for _ in range(s.speed_epochs):
            for idx in torch.randperm(len(Xt)).split(32):
                optimizer.zero_grad()
                loss = loss_fn(module(Xt[idx]), yt[idx])
                loss.backward()
                optimizer.step()

    wrapper(), plain()  # warm-up (allocator, kernels), not timed
    # CPU time of this process (one torch thread) is what the wrapper adds; wall time on
    # the shared cores also counts other sessions' work, so both are kept.
    times = {(k, clock): [] for k in ("wrapper", "plain") for clock in ("cpu", "wall")}
    for rep in range(s.speed_repeats):  # alternate the order: load changes hit both alike
        order = (("plain", plain), ("wrapper", wrapper))
        for name, fn in order if rep % 2 == 0 else order[::-1]:
            cpu, wall = time.process_time(), time.perf_counter()
            fn()
            times[name, "cpu"].append(time.process_time() - cpu)
            times[name, "wall"].append(time.perf_counter() - wall)
    med = {k: float(np.median(v)) / s.speed_epochs for k, v in times.items()}
    return {"windows": len(X), "frames": split.obs_len, "features": X.shape[2],
            "width": s.width, "epochs": s.speed_epochs, "repeats": s.speed_repeats,
            **{f"{k}_{clock}_s_per_epoch": v for (k, clock), v in med.items()},
            "overhead_cpu": med["wrapper", "cpu"] / med["plain", "cpu"],
            "overhead_wall": med["wrapper", "wall"] / med["plain", "wall"],
            "times_s": {f"{k}_{clock}": v for (k, clock), v in times.items()}}


# -- report -------------------------------------------------------------------

#: Rows whose precision-recall curves are drawn, and their colours.
CURVE_ROWS = {"Modular": "C0", "VRUNet": "C3", LINEAR_ROW: "C2",
              "HGB on pooled stats": "C1"}


def draw_curves(curves):
    """``draw(fig)`` of one split's PR curves: a panel per task, a line per row in CURVE_ROWS.

    ``curves`` maps a row name to ``{task: (cell AP, (recall, precision, positive
    rate))}``; the positive rate of the test windows is the chance line.
    """
    def draw(fig):
        axes = fig.subplots(1, len(TASKS), sharey=True)
        for ax, task in zip(axes, TASKS):
            drawn = [(name, colour) for name, colour in CURVE_ROWS.items()
                     if task in curves.get(name, {})]
            for name, colour in drawn:
                ap, (recall, precision, _) = curves[name][task]
                ax.plot(recall, precision, color=colour, drawstyle="steps-post",
                        label=f"{name.split(' on ')[0]} ({ap:.3f})")
            ax.set(title=task.upper() + (" (pooled 1-vs-rest)" if task == "orientation" else ""),
                   xlabel="recall", xlim=(0, 1), ylim=(0, 1.02))
            if drawn:  # the same test windows for every row
                chance_line(ax, curves[drawn[0][0]][task][1][2])
                legend_below(ax, fontsize=7, title="AP", title_fontsize=7)
            else:
                ax.text(0.5, 0.5, "no model for this task\non this data", ha="center",
                        va="center", transform=ax.transAxes)
        axes[0].set_ylabel("precision")
    return draw


def figures(curves):
    """Draw the PR curves of every split; return the Markdown that embeds them."""
    parts = []
    for (data, obs_len), by_row in curves.items():
        parts.append(write_figure(
            "paper_table", f"pr_{data}_{obs_len}", draw_curves(by_row),
            f"Test precision-recall curves, {data}, obs {obs_len}; dashed: chance "
            "(the test windows' positive rate)", size=(16, 4.6)))
    return ("\n### Precision-recall curves\n\nOn the test windows, one line per main row "
            "(legend: the cell's AP). Modular: the ResNets (GAIT, ATTN, ORNT), the SVC (DIST) "
            "and the XNG SVM; Linear: logistic regression on the ResNets' pooled inputs. "
            "ORNT's curve pools its four one-vs-rest problems; its AP averages them.\n\n"
            + "\n\n".join(parts) + "\n")


def fmt(cell):
    if cell is None:
        return "-"
    return "n/a" if cell.ap is None else f"{cell.ap:.3f}"


def versus_linear(rows):
    """One sentence: in how many cells the modular ResNets beat their linear baseline."""
    ap = {(r["model"], r["data"], r["obs_len"], t): r[COLUMNS[t]] for r in rows for t in TASKS}
    cells = [(d, o, t, v, ap[LINEAR_ROW, d, o, t]) for (m, d, o, t), v in ap.items()
             if m == "Modular" and t in LINEAR_TASKS
             and ap.get((LINEAR_ROW, d, o, t)) is not None]
    lost = [f"{d} obs {o} {t}: {m:.3f} vs {lin:.3f}" for d, o, t, m, lin in cells if m <= lin]
    return (f"The ResNets beat the linear row in {len(cells) - len(lost)} of {len(cells)} "
            f"cells" + (f" (not in {'; '.join(lost)})." if lost else ".")
            + " `paper_table_cv.py` compares the two by grouped CV over the train videos.")


def report(rows, speed_row, settings, wall, write=True, curves=None):
    headers = ["model", "data", "obs", "GAIT", "ATTN", "DIST", "ORNT", "XNG"]
    table = []
    for r in rows:
        table.append({"model": r["model"], "data": r["data"], "obs": r["obs_len"],
                      **{h: "" if t not in r["inputs"] else "n/a" if r[COLUMNS[t]] is None
                         else f"{r[COLUMNS[t]]:.3f}" for h, t in zip(headers[3:], TASKS)}})
    paper = [{"model": p["model"], "data": "paper (random window split)",
              "obs": "", **{h: f"{p[t] / 100:.3f}" if t in p else ""
                            for h, t in zip(headers[3:], TASKS)}} for p in PAPER]
    inputs = [f"- {r['model']}, {r['data']}, obs {r['obs_len']}: "
              + "; ".join(f"{t.upper()}: {v}" for t, v in r["inputs"].items())
              for r in rows]
    s = settings
    rn = {**GaitClassifier().get_params(), **s.resnet}
    notes = (
        f"AP as fractions on the test windows (JAAD: default video split, behaviour "
        f"pedestrians; synthetic: `make_pedestrians({s.synthetic_tracks}, random_state=0)` "
        f"split 70/30 by video). Windows as `SlidingWindow.paper` (horizon 30, tracks > 1.5 s, "
        f"no full occlusion) with stride {s.train_stride} on train and {s.test_stride} on "
        f"test; XNG is the crossing state at t + 30. ORNT is one-vs-rest AP averaged over "
        f"the four classes. ResNet-10s: the estimators' defaults (width {rn['width']}, Adam "
        f"lr {rn['lr']}, {rn['max_epochs']} epochs, no early stopping) instead of the paper's "
        f"width 64, 100-150 epochs at lr 1e-4; by default each model is an ensemble of "
        f"{rn['n_members']} such networks and the logistic regression on their pooled inputs "
        f"(probability weight {rn['linear_weight']}); on pose, the gait model also learns "
        f"from every window with the right and left leg exchanged "
        f"(`mirror=LegGeometry.LEG_SWAP`). {versus_linear(rows)} VRUNet: filters "
        f"and hidden units {2 * s.width}, Adam lr {s.lr}, at most {s.vrunet_max_epochs} "
        f"epochs with early "
        f"stopping (patience {s.vrunet_patience}, best weights) on JAAD's val split, on "
        f"synthetic data on `make_pedestrians({s.synthetic_val_tracks}, random_state=1)` (videos "
        f"of their own), class-balanced distraction loss, the trajectory loss's weight chosen "
        f"among {', '.join(map(str, s.vrunet_traj_weights))} on those windows (mean AP over "
        f"the tasks); keypoints relative to the body, standardised. XNG SVM's C by "
        f"GroupKFold(3) over train videos; the SVM learns from out-of-fold action states "
        f"(`ActionStates.fit_transform`, 3 folds by video) and "
        f"its probability sigmoid from folds by video. The paper's rows used a "
        f"random 60/20/20 split over overlapping windows, so they are not comparable with "
        f"ours. No input leaks the label (checked with `vrufeat.leakage.check_inputs`: "
        f"no `cross`, no `motion_direction`); `num_lanes` (lane width of the scene encoding) "
        f"is an annotated attribute. Oracle rows use the annotated behaviour of the observed "
        f"frames: an upper bound, not a deployable model. 'XNG + box kinematics' is the "
        f"modular XNG with the per-frame box kinematics appended (beyond the paper).")
    sp = speed_row
    speed_rows = [{"": f"fit {clock} time per epoch (s)",
                   "GaitClassifier": f"{sp[f'wrapper_{clock}_s_per_epoch']:.2f}",
                   "plain torch loop": f"{sp[f'plain_{clock}_s_per_epoch']:.2f}",
                   "ratio": f"{sp[f'overhead_{clock}']:.3f}"} for clock in ("cpu", "wall")]
    speed_md = (
        f"\n### Speed\n\nGaitClassifier on JAAD train windows ({sp['windows']} windows of "
        f"{sp['frames']} frames x {sp['features']} box features, width {sp['width']}, batch "
        f"32, {sp['epochs']} epoch(s) per run, one torch thread; after a warm-up, "
        f"{sp['repeats']} runs of each in alternating order; medians):\n\n"
        + markdown_table(speed_rows, ["", "GaitClassifier", "plain torch loop", "ratio"])
        + "\n\nThe plain loop: the same `ResNet1d`, Adam and cross-entropy, shuffled index "
        "batches of the same tensors; the wrapper without early stopping. CPU time is this "
        "process's (what the wrapper adds); the 2 cores are shared with other work, so wall "
        "times of single runs vary by 10-30%.\n")
    later = [{"model": r["model"], "data": r["data"], "obs": r["obs_len"],
              "XNG AP, all windows": f"{r['crossing_ap']:.3f}",
              "XNG AP, not crossing at t": f"{r['crossing_ap_not_crossing_at_t']:.3f}",
              "windows (positives)": f"{r['crossing_n_not_crossing_at_t']} "
                                     f"({r['crossing_positives_not_crossing_at_t']:.0%})"}
             for r in rows if r.get("crossing_ap") is not None]
    limits_md = (
        "\n\nWhat limits XNG: most positives are already crossing at t and keep crossing; "
        "on the windows whose pedestrian is not yet crossing at t (the crossing state at t "
        "splits the evaluation, it is never an input) the task is to foresee a start "
        "within 1 s:\n\n" + markdown_table(later, list(later[0])) if later else "")
    md = (markdown_table(table + paper, headers) + "\n\n" + notes + limits_md
          + "\n\nInputs per cell:\n\n" + "\n".join(inputs) + "\n" + speed_md)
    if write and curves:
        md += figures(curves)
    if write:
        write_section("paper_table", md, wall)
    return md


def run(settings, write=True):
    with Run() as timer:
        rows, speed_row, curves = fit_rows(settings)
    if write:
        write_results("paper_table", {"rows": rows, "speed": speed_row, "paper": PAPER,
                                      "settings": settings.__dict__, "wall_s": timer.wall_s})
    print(report(rows, speed_row, settings, timer.wall_s, write, curves))


def fit_rows(settings):
    """Every ``ROWS`` entry on every split: the table's rows, the speed row, the PR curves."""
    rows, speed_row, curves = [], None, {}
    for split in splits(settings):
        for obs_lens, fn in ROWS:
            if split.obs_len not in obs_lens:
                continue
            t0 = time.perf_counter()
            for name, cells in fn(split).items():
                row = {"model": name, "data": split.data, "obs_len": split.obs_len,
                       "inputs": {t: c.inputs for t, c in cells.items()},
                       "fit_s": time.perf_counter() - t0}
                # Every row has every task's AP: None where the model has no such cell.
                row.update({COLUMNS[t]: cells[t].ap if t in cells else None for t in TASKS})
                row.update({f"{t}_{k}": v for t, c in cells.items() for k, v in c.extra.items()})
                rows.append(row)
                if name in CURVE_ROWS:
                    curves.setdefault((split.data, split.obs_len), {})[name] = {
                        t: (c.ap, c.curve) for t, c in cells.items() if c.curve is not None}
                print(f"{name:32s} {split.data:9s} obs {split.obs_len:2d} " + " ".join(
                    f"{t[:4].upper()} {fmt(cells.get(t))}" for t in TASKS)
                    + f"  ({row['fit_s']:.0f} s)", flush=True)
        if split.data == "jaad" and split.obs_len == 15 and speed_row is None:
            speed_row = speed(split)
            print("speed: wrapper / plain torch loop = {overhead_cpu:.3f} (CPU time), "
                  "{overhead_wall:.3f} (wall)".format(**speed_row), flush=True)
    return rows, speed_row, curves


def main():
    args = parser(__doc__, quick="a short smoke run that writes no results").parse_args()
    run(QUICK if args.quick else Settings(), write=not args.quick)


if __name__ == "__main__":
    main()
