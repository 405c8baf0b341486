"""Pose that transfers: mediapipe on the real people of vtest.avi against synthetic pose.

mediapipe (``vrufeat.video.MediaPipePose``) runs on the PETS09-S2L1 ground-truth
boxes of ``vtest.avi`` frames 0-399 (cached under ``~/.cache/vrufeat``); the
statistics of its pose are set beside those of ``make_pedestrians`` with
``pose_noise="classic"`` (today's) and ``"mediapipe"`` (calibrated on them); the
pose-only gait and orientation models trained on each are scored against labels
derived from the boxes alone.

Run from the repository root: ``python -m benchmarks.pose_transfer [--quick]``.
"""

import time
from pathlib import Path

import numpy as np

from benchmarks._common import Run, at_fps
from benchmarks._common import parser as bench_parser
from benchmarks._report import (chance_line, markdown_table, write_figure, write_results,
                                write_section)
from estimators import AttentionOrientationClassifier, GaitClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import balanced_accuracy_score
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from vrufeat.augment import augment
from vrufeat.datasets import Track, TrackSet, fetch_vtest, make_pedestrians
from vrufeat.datasets._synthetic import FPS
from vrufeat.pose import HeadKeypoints, LegGeometry
from vrufeat.temporal import TemporalImputer, TemporalPooling
from vrufeat.windows import SlidingWindow

NAME = "pose_transfer"
GT = Path("..") / "shared" / "data" / "pets09-s2l1" / "gt.txt"
#: Walking-vs-standing rule (ground speed over 1 s at 10 fps) and orientation margin.
RULE = {"half": 5, "standing_below": 0.3, "walking_above": 0.7, "diagonal": 10}
CACHE = Path.home() / ".cache" / "vrufeat" / "pets09_gt_mediapipe.npz"


def gt_boxes(path):
    """Ground truth ``(video frame, id, x1, y1, x2, y2, ground x, ground y)``.

    MOT frame f is video frame f - 1; ground coordinates are metres.
    """
    gt = np.loadtxt(path, delimiter=",", ndmin=2)
    x, y, w, h = gt[:, 2:6].T
    return np.column_stack([gt[:, 0] - 1, gt[:, 1], x, y, x + w, y + h, gt[:, 7:9]])


def gt_pose(video, gt_file, cache=CACHE):
    """mediapipe pose on every ground-truth box, cached: rows of ``gt_boxes`` and (n, 17, 3)."""
    rows = gt_boxes(gt_file)
    if cache.exists():
        saved = np.load(cache)
        if np.array_equal(saved["rows"], rows[:, :6]):
            return rows, saved["pose"]
    from vrufeat.video import MediaPipePose, read_frames
    estimator = MediaPipePose()
    pose = np.zeros((len(rows), 17, 3), dtype=np.float32)
    stop = int(rows[:, 0].max()) + 1
    for frame, image in read_frames(video, stop=stop):
        here = np.flatnonzero(rows[:, 0] == frame)
        if len(here):
            pose[here] = estimator.estimate(image, rows[here, 2:6])
    cache.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(cache, rows=rows[:, :6], pose=pose)
    return rows, pose


def displacement(points, half):
    """``points[t + half] - points[t - half]`` per frame, NaN within ``half`` of the ends."""
    d = np.full(points.shape, np.nan)
    if len(points) > 2 * half:
        d[half:-half] = points[2 * half:] - points[:-2 * half]
    return d


def speeds(rows, half, fps):
    """Ground speed (m/s) and foot-point speed (box heights/s) over ``2 * half`` frames."""
    seconds = 2 * half / fps
    foot = np.column_stack([(rows[:, 2] + rows[:, 4]) / 2, rows[:, 5]])
    height = rows[:, 5] - rows[:, 3]
    ground = np.hypot(*displacement(rows[:, 6:8], half).T) / seconds
    image = np.hypot(*displacement(foot, half).T) / height / seconds
    return ground, image, displacement(foot, half)


def box_labels(rows, fps, half, standing_below, walking_above, diagonal):
    """Gait and orientation of one person from its ground-truth boxes alone (no pose).

    Gait from the ground speed (the ground truth's metres) over ``2 * half``
    frames: 0 below ``standing_below`` m/s, 1 above ``walking_above``, -1
    between and within ``half`` frames of the ends. Orientation, for walking
    frames only, from the image displacement of the box's foot point: mostly
    sideways gives right (3) or left (2), mostly down the image (towards this
    elevated camera) front (0), up back (1); -1 within ``diagonal`` degrees of
    a 45-degree diagonal.
    """
    ground, _, d = speeds(rows, half, fps)
    gait = np.full(len(rows), -1, dtype=np.int8)
    gait[ground < standing_below] = 0
    gait[ground > walking_above] = 1
    angle = np.degrees(np.arctan2(np.abs(d[:, 1]), np.abs(d[:, 0])))  # 0 sideways, 90 vertical
    orient = np.where(angle < 45, np.where(d[:, 0] > 0, 3, 2), np.where(d[:, 1] > 0, 0, 1))
    orient = np.where((gait == 1) & (np.abs(angle - 45) > diagonal), orient, -1)
    return gait, orient.astype(np.int8)


def real_tracks(rows, pose, image_size, fps, rule):
    """One Track per ground-truth person with mediapipe pose and box-derived labels."""
    tracks = []
    for pid in np.unique(rows[:, 1]):
        i = np.flatnonzero(rows[:, 1] == pid)
        i = i[np.argsort(rows[i, 0])]
        gait, orient = box_labels(rows[i], fps, **rule)
        tracks.append(Track("vtest", f"gt{int(pid)}", rows[i, 0].astype(int), rows[i, 2:6],
                            image_size=image_size, pose=pose[i],
                            labels={"gait": gait, "orientation": orient}))
    return TrackSet(tracks)


GROUPS = {"head": [0, 1, 2, 3, 4], "shoulders": [5, 6], "elbows": [7, 8],
          "wrists": [9, 10], "hips": [11, 12], "knees": [13, 14], "ankles": [15, 16]}


def _segments(track, fps):
    """Relative keypoints ``(T, 17, 2)`` in box heights (NaN where the person is missed)."""
    box, pose = track.box, track.pose
    h = (box[:, 3] - box[:, 1])[:, None]
    rel = np.stack([(pose[..., 0] - box[:, :1]) / h, (pose[..., 1] - box[:, 1:2]) / h], -1)
    rel[pose[..., 2] <= 0] = np.nan
    return rel


def _gait_frequency(rel, walking, min_len):
    """Peak frequency (cycles per frame) of the signed ankle separation on walking runs."""
    out = []
    edges = np.flatnonzero(np.diff(np.r_[0, walking.astype(int), 0]))
    for a, b in zip(edges[::2], edges[1::2]):
        sep = rel[a:b, 15] - rel[a:b, 16]
        ok = ~np.isnan(sep).any(axis=1)
        if b - a < min_len or ok.mean() < 0.5:
            continue
        t = np.arange(b - a)
        sep = np.column_stack([np.interp(t, t[ok], sep[ok, k]) for k in range(2)])
        sep = sep - sep.mean(axis=0)
        axis = np.linalg.svd(sep, full_matrices=False)[2][0]  # the legs' main swing direction
        s = sep @ axis
        freq = np.fft.rfftfreq(8 * len(s))
        power = np.abs(np.fft.rfft(s * np.hanning(len(s)), 8 * len(s))) ** 2
        band = (freq >= 0.02) & (freq <= 0.4)
        out.append(freq[band][np.argmax(power[band])])
    return out


def pose_stats(tracks, fps):
    """What a pose estimator gives on these tracks, in box heights: the numbers to match.

    Jitter is the second difference ``p[t] - (p[t - 1] + p[t + 1]) / 2`` of
    the keypoints relative to the box, on standing frames (``gait == 0``),
    as its 50th, 90th and 99th percentiles (its heavy tail is the estimator's
    badly fitted frames).
    """
    rels, vis, boxes, walking_freq = [], [], [], []
    jitter = {g: [] for g in GROUPS}
    for t in tracks:
        rel = _segments(t, fps)
        rels.append(rel)
        vis.append(t.pose[..., 2])
        boxes.append(t.box)
        standing = (t.labels["gait"] == 0)[1:-1]
        resid = np.abs(rel[1:-1] - (rel[:-2] + rel[2:]) / 2)[standing]
        for g, idx in GROUPS.items():
            jitter[g].append(resid[:, idx].reshape(-1))
        walking_freq += _gait_frequency(rel, t.labels["gait"] == 1, int(3 * fps))
    rel, vis, box = np.concatenate(rels), np.concatenate(vis), np.concatenate(boxes)
    found = vis.max(axis=1) > 0
    rel, vis = rel[found], vis[found]
    h = box[:, 3] - box[:, 1]

    def dist(a, b):
        return float(np.nanmedian(np.hypot(*(rel[:, a] - rel[:, b]).T)))

    def mid(a, b):
        return (rel[:, a] + rel[:, b]) / 2

    stats = {
        "person_missed": float(1 - found.mean()),
        "box_height_px_p5_p50_p95": np.percentile(h, [5, 50, 95]).tolist(),
        "box_aspect_w_over_h": float(np.median((box[:, 2] - box[:, 0]) / h)),
        "box_height_per_foot_row_px": float(np.polyfit(box[:, 3], h, 1)[0]),
        "shoulder_width": dist(5, 6), "hip_width": dist(11, 12),
        "torso": float(np.nanmedian(np.hypot(*(mid(5, 6) - mid(11, 12)).T))),
        "thigh": (dist(11, 13) + dist(12, 14)) / 2, "shank": (dist(13, 15) + dist(14, 16)) / 2,
        "nose_below_top": float(np.nanmedian(rel[:, 0, 1])),
        "ankles_above_bottom": float(np.nanmedian(1 - mid(15, 16)[:, 1])),
        "gait_cycles_per_frame": float(np.median(walking_freq)) if walking_freq else np.nan,
    }
    for g, idx in GROUPS.items():
        r = np.concatenate(jitter[g])
        r = r[~np.isnan(r)]
        stats[f"jitter_{g}_p50_p90_p99"] = np.quantile(r, [.5, .9, .99]).tolist()
        stats[f"visibility_{g}"] = float(vis[:, idx].mean())
        stats[f"missing_{g}"] = float((vis[:, idx] <= 0).mean())
    return stats


def task_models(task, image_size, epochs):
    """The pose-only network of ``task`` and logistic regression on the same pooled features."""
    features = (LegGeometry(image_size=image_size) if task == "gait"
                else HeadKeypoints())
    net = dict(max_epochs=epochs, lr=1e-3, width=16, class_weight="balanced", random_state=0)
    network = (GaitClassifier(**net) if task == "gait"
               else AttentionOrientationClassifier(tasks=("orientation",), **net))
    name = ("GaitClassifier (LegGeometry)" if task == "gait"
            else "AttentionOrientationClassifier (HeadKeypoints)")
    return {
        name: make_pipeline(features, TemporalImputer(), network),
        "logistic regression (pooled)": make_pipeline(
            features, TemporalImputer(), TemporalPooling(), StandardScaler(),
            LogisticRegression(class_weight="balanced", max_iter=2000)),
    }


def synthetic_windows(n_tracks, pose_noise, image_size, fps, obs_len, seed):
    """Windows of synthetic pedestrians filmed at the real video's size and frame rate."""
    factor = max(1, round(FPS / fps))
    tracks = at_fps(make_pedestrians(n_tracks, image_size=image_size, pose_noise=pose_noise,
                                     random_state=seed), factor)
    return SlidingWindow(obs_len=obs_len, horizon=0, stride=2).transform(tracks)


def score(model, train, test, task):
    """Fit on the known labels of ``train``; balanced accuracy on the known labels of ``test``."""
    known = train.y[task] >= 0
    model.fit(train.X[known], train.y[task][known])
    keep = test.y[task] >= 0
    return balanced_accuracy_score(test.y[task][keep], model.predict(test.X[keep]))


def speed_figure(rows, fps):
    """Histograms of the two speeds the gait rule could use, thresholds marked."""
    ground, image = [], []
    for pid in np.unique(rows[:, 1]):
        i = np.flatnonzero(rows[:, 1] == pid)
        g, im, _ = speeds(rows[i[np.argsort(rows[i, 0])]], RULE["half"], fps)
        ground.append(g)
        image.append(im)
    ground, image = np.concatenate(ground), np.concatenate(image)

    def draw(fig):
        left, right = fig.subplots(1, 2)
        left.hist(ground[~np.isnan(ground)], bins=np.arange(0, 2.6, 0.1), color="tab:blue")
        for x in (RULE["standing_below"], RULE["walking_above"]):
            left.axvline(x, color="k", ls="--")
        left.set(xlabel="ground speed over 1 s (m/s)", ylabel="frames",
                 title="ground truth's metres (the rule)")
        right.hist(image[~np.isnan(image)], bins=np.arange(0, 1.6, 0.05), color="tab:gray")
        right.set(xlabel="foot-point speed (box heights/s)", title="image (not used)")
    return write_figure(NAME, "speed", draw, "Speed of the 10 ground-truth people per frame "
                        "of vtest.avi 0-399: in metres two modes (standing, walking), "
                        "thresholds dashed; in box heights no valley", size=(8, 3.2))


def walker_speeds(rows, fps):
    """Range of each person's median ground and image speed over their walking frames."""
    ground, image = [], []
    for pid in np.unique(rows[:, 1]):
        i = np.flatnonzero(rows[:, 1] == pid)
        g, im, _ = speeds(rows[i[np.argsort(rows[i, 0])]], RULE["half"], fps)
        walking = g > RULE["walking_above"]
        ground.append(np.median(g[walking]))
        image.append(np.median(im[walking]))
    return min(ground), max(ground), min(image), max(image)


def stats_figure(stats):
    """Jitter percentiles and visibility per keypoint group: real against both generators."""
    names = list(stats)

    def draw(fig):
        axes = fig.subplots(1, 3)
        x = np.arange(len(GROUPS))
        for k, name in enumerate(names):
            for ax, q in zip(axes[:2], (1, 2)):
                ax.bar(x + 0.27 * (k - 1), [stats[name][f"jitter_{g}_p50_p90_p99"][q]
                                            for g in GROUPS], 0.27, label=name)
            axes[2].bar(x + 0.27 * (k - 1), [stats[name][f"visibility_{g}"] for g in GROUPS],
                        0.27, label=name)
        for ax, title in zip(axes, ("jitter p90 (box heights)", "jitter p99 (box heights)",
                                    "mean visibility")):
            ax.set_xticks(x, list(GROUPS), rotation=60)
            ax.set_title(title)
        fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncols=3,
                   fontsize=8)
    return write_figure(NAME, "stats", draw, "Keypoint jitter (second difference on standing "
                        "frames) and visibility: mediapipe on vtest.avi against the generator",
                        size=(10, 3.8))


def score_figure(rows):
    def draw(fig):
        axes = fig.subplots(1, 2)
        for ax, task in zip(axes, ("gait", "orientation")):
            sub = [r for r in rows if r["task"] == task]
            trains = list(dict.fromkeys(r["training data"] for r in sub))
            models = list(dict.fromkeys(r["model"] for r in sub))
            x = np.arange(len(trains))
            for k, m in enumerate(models):
                ax.bar(x + 0.4 * (k - 0.5), [next(r["balanced_accuracy"] for r in sub
                                                   if r["model"] == m and r["training data"] == t)
                                              for t in trains], 0.4, label=m)
            chance_line(ax, sub[0]["chance"], label=f"chance (1/{round(1 / sub[0]['chance'])})")
            ax.set_xticks(x, trains, rotation=15, fontsize=7)
            ax.set(title=task, ylabel="balanced accuracy on vtest.avi", ylim=(0, 1))
            ax.legend(fontsize=6)
    return write_figure(NAME, "scores", draw, "Pose-only models trained on synthetic "
                        "pedestrians, scored on the real people of vtest.avi", size=(9, 3.6))


def main():
    parser = bench_parser(__doc__, quick="20 synthetic tracks, one epoch: a smoke run that "
                          "writes nothing")
    parser.add_argument("--gt", type=Path, default=GT, help="PETS09-S2L1 gt.txt")
    parser.add_argument("--synthetic", type=int, default=150, help="synthetic training tracks")
    parser.add_argument("--epochs", type=int, default=10)
    parser.add_argument("--obs-len", type=int, default=10, help="observed frames (at 10 fps)")
    args = parser.parse_args()
    if args.quick:
        args.synthetic, args.epochs = 20, 1
    with Run() as run:  # one torch / BLAS / OpenMP thread
        md, payload = measure(args)
    if not args.quick:
        print(md)
        write_results(NAME, {**payload, "wall_s": run.wall_s, "load_average": list(run.load)})
        write_section(NAME, md, run.wall_s)


def measure(args):
    """The statistics, scores and figures of the benchmark: ``(markdown, payload)``."""
    from vrufeat.video import video_info
    path = fetch_vtest()
    info = video_info(path)
    fps, size = info["fps"], tuple(info["image_size"])
    rows, pose = gt_pose(path, args.gt)
    real = real_tracks(rows, pose, size, fps, RULE)
    test = SlidingWindow(obs_len=args.obs_len, horizon=0, stride=1).transform(real)
    labels = {task: np.bincount(test.y[task] + 1, minlength=5 if task == "orientation" else 3)
              for task in ("gait", "orientation")}
    factor = max(1, round(FPS / fps))
    stats = {"vtest.avi (mediapipe)": pose_stats(real, fps)}
    train = {}
    for noise in ("classic", "mediapipe"):
        tracks = at_fps(make_pedestrians(args.synthetic, image_size=size, pose_noise=noise,
                                         random_state=0), factor)
        stats[f"pose_noise={noise!r}"] = pose_stats(tracks, fps)
        train[f"pose_noise={noise!r}"] = SlidingWindow(
            obs_len=args.obs_len, horizon=0, stride=2).transform(tracks)
    train["'mediapipe' + flip, shift"] = augment(train["pose_noise='mediapipe'"], flip=True,
                                                 shift=0.3, random_state=0)
    scores = []
    for data, windows in train.items():
        for task, n_classes in (("gait", 2), ("orientation", 4)):
            for model_name, model in task_models(task, size, args.epochs).items():
                start = time.perf_counter()
                scores.append({"task": task, "training data": data, "model": model_name,
                               "balanced_accuracy": score(model, windows, test, task),
                               "chance": 1 / n_classes, "train_windows": len(windows),
                               "fit_s": time.perf_counter() - start})
                print(scores[-1], flush=True)
    stat_rows = [{"statistic": k, **{name: _fmt(v[k]) for name, v in stats.items()}}
                 for k in stats["vtest.avi (mediapipe)"]]
    if args.quick:  # the scores printed as they come are the smoke run's output
        return None, {"scores": scores}
    figures = [speed_figure(rows, fps), stats_figure(stats), score_figure(scores)]
    md = _markdown(args, info, labels, stats, stat_rows, scores, figures, len(test),
                   walker_speeds(rows, fps))
    return md, {"rule": RULE, "labels": {k: v.tolist() for k, v in labels.items()},
                "stats": stats, "scores": scores}


def _fmt(value):
    if isinstance(value, list):
        return " / ".join(f"{v:.3g}" for v in value)
    return f"{value:.3g}"


def _markdown(args, info, labels, stats, stat_rows, scores, figures, n_test, walkers):
    g, o = labels["gait"], labels["orientation"]
    real, mp = stats["vtest.avi (mediapipe)"], stats["pose_noise='mediapipe'"]
    return (
        f"Real people: the 10 ground-truth people of PETS09-S2L1 (`gt.txt`, MOT frame f = "
        f"video frame f - 1) in OpenCV's `vtest.avi` frames 0-399 ({info['image_size'][0]}x"
        f"{info['image_size'][1]}, {info['fps']:g} fps as OpenCV reads it), mediapipe "
        "(`MediaPipePose()` defaults) on every ground-truth box, so that pose is measured on "
        "real people, not on false detections.\n\n"
        "**Labels without pose.** Gait from the ground truth's ground-plane coordinates "
        "(metres): speed over 1 s (frames t - 5 .. t + 5); standing below "
        f"{RULE['standing_below']} m/s, walking above {RULE['walking_above']} m/s, unknown "
        "between and at the track ends: the thresholds sit in the valley between the "
        "histogram's two modes (standing, walking; figure below). The "
        "speed in box heights per second has no such valley: in this raised view a person "
        "walking towards or away from the camera moves little in the image (over the "
        "walking frames, each person's median ground speed is "
        f"{walkers[0]:.2f}-{walkers[1]:.2f} m/s but their median image speed "
        f"{walkers[2]:.2f}-{walkers[3]:.2f} box heights/s), so it would call the slow ones "
        "standing. Orientation (walking frames only) from the direction of the box's "
        "foot point over the same second: mostly sideways = right (3) or left (2) by its "
        "sign; mostly down the image = towards this raised camera = front (0); up = back "
        f"(1); unknown within {RULE['diagonal']} degrees of a diagonal. Windows of "
        f"{args.obs_len} frames (stride 1, label at the last frame): {n_test}; gait "
        f"standing {g[1]} / walking {g[2]} / unknown {g[0]}; orientation front {o[1]} / "
        f"back {o[2]} / left {o[3]} / right {o[4]} / unknown {o[0]}.\n\n"
        + figures[0] + "\n\n"
        "**Pose statistics** (box heights unless named; jitter is the second difference of a "
        "keypoint relative to its box on standing frames, 50th / 90th / 99th percentile). "
        f"Synthetic: `make_pedestrians({args.synthetic}, image_size={info['image_size']}, "
        "pose_noise=..., random_state=0)`, one frame in 3 (30 fps to the video's 10):\n\n"
        + markdown_table(stat_rows, ["statistic"] + list(stats)) + "\n\n"
        "`pose_noise='mediapipe'` matches the estimator (misses, visibility, jitter and its "
        "tail, leg and hip proportions); it does not change the street: the synthetic "
        "camera is a car's, so people are smaller (median "
        f"{mp['box_height_px_p5_p50_p95'][1]:.0f} px against "
        f"{real['box_height_px_p5_p50_p95'][1]:.0f}) and grow faster down the image "
        f"({mp['box_height_per_foot_row_px']:.2f} against "
        f"{real['box_height_per_foot_row_px']:.2f} px per px of foot row) than under "
        "vtest's raised camera, and the stride frequency per frame is "
        f"{mp['gait_cycles_per_frame']:.3f} against {real['gait_cycles_per_frame']:.3f} "
        f"cycles ({2 * real['gait_cycles_per_frame'] * 10:.1f} steps/s at 10 fps; MOT lists "
        f"the sequence at 7 fps, at which it would be "
        f"{2 * real['gait_cycles_per_frame'] * 7:.1f}).\n\n"
        + figures[1] + "\n\n"
        "**Models** trained on the synthetic windows (obs "
        f"{args.obs_len}, stride 2, {args.epochs} epochs, width 16, balanced class "
        "weights, seed 0), balanced accuracy on the real windows' known labels, beside "
        "logistic regression on the pooled (mean, std, min, max, mean diff) features of the "
        "same input and chance. `flip, shift` adds the mirrored windows and copies moved by "
        "up to 30% of the image (`augment(flip=True, shift=0.3)`).\n\n"
        + markdown_table(scores, ["task", "training data", "model", "balanced_accuracy",
                                  "chance", "train_windows"],
                         {"balanced_accuracy": "{:.3f}", "chance": "{:.2f}"}) + "\n\n"
        + figures[2] + "\n")


if __name__ == "__main__":
    main()
