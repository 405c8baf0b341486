"""Detection and tracking on vtest.avi (MOT15 PETS09-S2L1) scored against its ground truth.

Video frames 0-399 (MOT frames 1-400; frames 400-794 are held out and never read here)
go through ``VideoPredictor`` with each detector / tracker setting, detection on every
k-th frame and ``ByteTracker.coast()`` in between, and for some settings mediapipe pose
every m-th frame; tracks are scored with py-motmetrics (MOTA, IDF1, recall, precision,
id switches, fragmentations) at IoU 0.5, beside the per-stage times.

The last setting adds a model, so that the whole front end is timed: VRUNet on boxes
and context, fitted on the bundled JAAD sample (30 fps, 1920x1080) and converted to the
video's 10 fps and 768x576 by the stream.

Run from the repository root: ``python -m benchmarks.video_mot [--quick]`` (needs the
``video`` and ``mot`` extras and the ground truth, see ``--gt``).
"""

import time
from pathlib import Path

import cv2
import numpy as np

from benchmarks._common import VRUNET_CPU, Run
from benchmarks._common import parser as bench_parser
from benchmarks._report import markdown_table, write_figure, write_results, write_section
from estimators import VRUNetEstimator
from vrufeat.datasets import fetch_vtest, load_sample
from vrufeat.video import (ByteTracker, ForegroundDetector, HOGDetector, VideoPredictor,
                           mot_metrics, read_frames, read_mot_ground_truth)
from vrufeat.video._background import DEFAULT_HOG
from vrufeat.windows import SlidingWindow

NAME = "video_mot"
GT = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "pets09-s2l1" / "gt.txt"
N_FRAMES = 400  # the frames with public ground truth
FORMER_TRACKER = dict(high_score=0.6, max_age=10, buffer=0.0)  # ByteTracker before tuning

# name -> detector factory
DETECTORS = {
    "HOG (former default)": lambda: HOGDetector(),
    "HOG 1.5x, person box": lambda: HOGDetector(**dict(DEFAULT_HOG, scale=1.05)),
    "Daimler 1.25x, person box": lambda: HOGDetector(
        upscale=1.25, model="daimler", hit_threshold=1.0, group_threshold=0,
        nms_threshold=0.3, person_box="auto"),
    "foreground (KNN) + HOG (default)": lambda: ForegroundDetector(),
    "foreground (MOG2) + HOG": lambda: ForegroundDetector(method="mog2"),
    "foreground (KNN) + HOG scale 1.05": lambda: ForegroundDetector(
        HOGDetector(**dict(DEFAULT_HOG, scale=1.05))),
}
# name -> tracker factory
TRACKERS = {
    "ByteTracker (former default)": lambda: ByteTracker(**FORMER_TRACKER),
    "ByteTracker (default)": lambda: ByteTracker(),
}
DEFAULT = ("foreground (KNN) + HOG (default)", "ByteTracker (default)")
# (detector, tracker, detect_every, pose_every or None[, with the model]): the first is
# the starting point
SETTINGS = [
    ("HOG (former default)", "ByteTracker (former default)", 1, None),
    ("HOG 1.5x, person box", "ByteTracker (default)", 5, None),
    ("Daimler 1.25x, person box", "ByteTracker (default)", 5, None),
    ("foreground (MOG2) + HOG", "ByteTracker (default)", 1, None),
    (DEFAULT[0], "ByteTracker (former default)", 1, None),
    (*DEFAULT, 1, None),
    ("foreground (KNN) + HOG scale 1.05", "ByteTracker (default)", 1, None),
    (*DEFAULT, 2, None),
    (*DEFAULT, 3, None),
    (*DEFAULT, 1, 1),
    (*DEFAULT, 1, 5),
    (*DEFAULT, 2, 5),
    (*DEFAULT, 1, 5, True),
]
QUICK = [0, 5, 10, 12]  # indices of SETTINGS run with --quick
COLUMNS = ["setting", "detector", "tracker", "detect_every", "pose_every", "model", "MOTA",
           "IDF1", "recall", "precision", "IDs", "frag", "FP", "misses", "ids", "decode_ms",
           "detect_ms", "track_ms", "pose_ms", "predict_ms", "fps", "cpu_ms", "cpu_fps"]
FORMATS = {"MOTA": "{:.3f}", "IDF1": "{:.3f}", "recall": "{:.3f}", "precision": "{:.3f}",
           "decode_ms": "{:.1f}", "detect_ms": "{:.1f}", "track_ms": "{:.2f}",
           "pose_ms": "{:.1f}", "predict_ms": "{:.1f}", "fps": "{:.1f}", "cpu_ms": "{:.1f}",
           "cpu_fps": "{:.1f}"}


def fit_model(quick):
    """VRUNet on boxes and context, fitted on the bundled JAAD sample's train videos."""
    windows = SlidingWindow.paper(obs_len=15).set_params(stride=5).transform(
        load_sample(subset="beh", split="train"))
    net = VRUNetEstimator(modalities=("box", "context"),
                          **dict(VRUNET_CPU, max_epochs=1 if quick else 5))
    return net.fit(windows.X, windows.y)


def run_setting(path, detector, tracker, n_frames, detect_every, pose_every, model=None):
    """The front end (``VideoPredictor``, with or without a model) over the frames.

    Returns ``{frame: (boxes, ids)}`` of every box drawn, the same without the
    tracks the pose marks likely false, and ms per frame of each stage.
    """
    video = VideoPredictor(model, detector=detector, tracker=tracker,
                           pose_estimator=None if pose_every is None else "mediapipe",
                           detect_every=detect_every, pose_every=pose_every or 1)
    drawn, verified = {}, {}
    cpu = time.process_time()
    for result in video.frames(path, stop=n_frames, progress=False):
        ids = np.asarray(result.ids, dtype=np.int64)
        drawn[result.frame] = (result.boxes, ids)
        keep = ~result.likely_false
        verified[result.frame] = (result.boxes[keep], ids[keep])
    cpu_ms = 1000 * (time.process_time() - cpu) / video.n_frames_
    ms = {stage: 1000 * s / video.n_frames_ for stage, s in video.timings_.items()
          if stage in ("decode", "detect", "track", "pose", "predict")}
    return drawn, verified, ms, cpu_ms


def draw_frame(image, truth, tracks, title):
    """A figure drawer: the frame, ground truth in white, tracks coloured by id."""
    def draw(fig):
        ax = fig.subplots()
        ax.imshow(cv2.cvtColor(image, cv2.COLOR_BGR2RGB))
        for (x1, y1, x2, y2), i in zip(*truth):
            ax.add_patch(_rect(x1, y1, x2, y2, "white", "--"))
        cmap = __import__("matplotlib").colormaps["tab10"]
        for (x1, y1, x2, y2), i in zip(*tracks):
            ax.add_patch(_rect(x1, y1, x2, y2, cmap(int(i) % 10), "-"))
            ax.text(x1, y1 - 3, str(int(i)), color=cmap(int(i) % 10), fontsize=8,
                    weight="bold")
        ax.set_title(title, fontsize=9)
        ax.set_axis_off()
    return draw


def _rect(x1, y1, x2, y2, colour, style):
    from matplotlib.patches import Rectangle
    return Rectangle((x1, y1), x2 - x1, y2 - y1, fill=False, edgecolor=colour,
                     linestyle=style, linewidth=1.5)


def draw_speed(rows):
    from matplotlib.ticker import ScalarFormatter

    rows = [r for r in rows if not r["setting"].endswith("v")]  # same speed as unverified

    def draw(fig):
        ax = fig.subplots()
        fps = [r["cpu_fps"] for r in rows]
        ax.scatter(fps, [r["MOTA"] for r in rows], marker="o", label="MOTA")
        ax.scatter(fps, [r["IDF1"] for r in rows], marker="^", label="IDF1")
        for r in rows:
            ax.annotate(r["setting"], (r["cpu_fps"], r["MOTA"]), fontsize=7,
                        xytext=(3, 3), textcoords="offset points")
        ax.axhline(0.65, color="grey", linestyle=":", linewidth=1)
        ax.axvline(10, color="grey", linestyle=":", linewidth=1)
        ax.set_xscale("log")
        ax.xaxis.set_major_formatter(ScalarFormatter())
        ax.xaxis.set_minor_formatter(ScalarFormatter())
        ax.tick_params(axis="x", which="minor", labelsize=7)
        ax.set_xlabel("frames per second of CPU time (decode, detect, track; pose, model "
                      "where run)")
        ax.set_ylabel("score on frames 0-399")
        ax.legend(fontsize=8)
    return draw


def main():
    parser = bench_parser(__doc__, quick="a smoke test: settings 0, 5 and 10 (start, default, "
                          "default with pose) on frames 0-99, printed, nothing recorded")
    parser.add_argument("--gt", type=Path, default=GT, help="PETS09-S2L1 gt.txt")
    parser.add_argument("--still", type=int, default=250, help="frame drawn (0-399)")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    with Run(threads=1) as run:
        record(args, run)


def record(args, run):
    """Score every setting (in ``run``, the benchmark's harness) and record the table."""
    path = fetch_vtest()
    n_frames = 100 if args.quick else N_FRAMES
    numbers = QUICK if args.quick else range(len(SETTINGS))
    truth = read_mot_ground_truth(args.gt)
    if max(truth) >= N_FRAMES:
        raise ValueError(f"{args.gt}: ground truth beyond frame {N_FRAMES - 1} is held out")
    rows, tracks_of = [], {}
    model = fit_model(args.quick)
    for number in numbers:
        det_name, trk_name, every, pose_every, *with_model = SETTINGS[number]
        drawn, verified, ms, cpu_ms = run_setting(
            path, DETECTORS[det_name](), TRACKERS[trk_name](), n_frames, every, pose_every,
            model if with_model else None)
        tracks_of[number] = drawn
        for pose_verified, tracks in ((False, drawn), (True, verified)):
            if pose_verified and pose_every is None:
                continue
            scores = mot_metrics(tracks, truth, frames=range(n_frames))
            rows.append({
                "setting": f"{number}" + ("v" if pose_verified else ""),
                "detector": det_name, "tracker": trk_name, "detect_every": every,
                "pose_every": "-" if pose_every is None else pose_every,
                "model": "VRUNet (box, context)" if with_model else "-",
                "MOTA": scores["mota"], "IDF1": scores["idf1"], "recall": scores["recall"],
                "precision": scores["precision"], "IDs": scores["id_switches"],
                "frag": scores["fragmentations"], "FP": scores["false_positives"],
                "misses": scores["misses"], "ids": scores["n_predicted_ids"],
                **{f"{k}_ms": v for k, v in ms.items()},
                "fps": 1000 / sum(ms.values()), "cpu_ms": cpu_ms, "cpu_fps": 1000 / cpu_ms,
                "scores": scores})
            print({k: v for k, v in rows[-1].items() if k != "scores"}, flush=True)
    best = next(i for i, r in enumerate(rows) if (r["detector"], r["tracker"]) == DEFAULT
                and r["detect_every"] == 1)
    best_number = int(rows[best]["setting"].rstrip("v"))
    if args.quick:  # a smoke test: the table only, nothing recorded
        print(markdown_table(rows, COLUMNS, FORMATS))
        return
    still = args.still
    image = next(img for _, img in read_frames(path, start=still, stop=still + 1))
    empty = (np.zeros((0, 4)), np.zeros(0))
    figures = [
        write_figure(NAME, "frame", draw_frame(
            image, truth.get(still, empty), tracks_of[best_number].get(still, empty),
            f"frame {still}: ground truth (white, dashed), tracks of setting {best_number}"),
            f"Frame {still} with ground truth (white, dashed) and the tracks of setting "
            f"{best_number} ({rows[best]['detector']}, {rows[best]['tracker']}, detect every "
            "frame)", size=(7.68, 5.76)),
        write_figure(NAME, "speed", draw_speed(rows),
                     "MOTA and IDF1 against frames per second of CPU time (cpu_fps); points "
                     "labelled by setting; dotted: the goals (0.65, 10 fps)")]
    md = (f"OpenCV's `vtest.avi` = MOT15 PETS09-S2L1, video frames 0-{n_frames - 1} "
          f"({sum(len(truth[f][1]) for f in truth if f < n_frames)} ground-truth boxes of "
          f"{len({int(i) for f in truth if f < n_frames for i in truth[f][1]})} people; "
          "frames 400-794 held out, never read). Each setting is `VideoPredictor`: "
          "detection on every `detect_every`-th frame, `ByteTracker.coast()` on the "
          "frames between, mediapipe pose on each track every `pose_every`-th frame where "
          "given; the last setting also runs VRUNet (box and context, 5 epochs on the "
          "bundled JAAD sample's train videos, 30 fps and 1920x1080, converted to the "
          "video's rate and size by the stream) on every track. Scored by py-motmetrics "
          "at IoU 0.5 (`vrufeat.video.mot_metrics`) on every "
          "box drawn; rows `Nv` drop the boxes of tracks whose pose marks them "
          "`likely_false`. `ids`: track ids drawn; `IDs`: id switches; `frag`: "
          "fragmentations. Times: ms per video frame of each stage, one OpenCV / torch "
          "thread, on a machine shared with other jobs ({run.load_note()}), so compare stages with "
          "decoding in the same row rather than across runs; fps = 1000 / (decode + detect "
          "+ track + pose + predict), wall clock. `cpu_ms`: CPU time of the process per frame (all "
          "its threads), less sensitive to the other jobs: `cpu_fps` = 1000 / `cpu_ms` is "
          "about what a quiet core gives. The former defaults (setting 0) are the starting "
          f"point: MOTA {rows[0]['MOTA']:.3f}, IDF1 {rows[0]['IDF1']:.3f} (its 64x128 "
          "windows are 2-3 times a person's area, so no box reaches IoU 0.5). Today's "
          f"defaults (setting {best_number}): MOTA {rows[best]['MOTA']:.3f}, IDF1 "
          f"{rows[best]['IDF1']:.3f}, {rows[best]['cpu_fps']:.0f} fps of CPU time without "
          "pose. No published PETS09-S2L1 result is quoted: none was read for these "
          "400 frames.\n\n"
          + markdown_table(rows, COLUMNS, FORMATS)
          + "\n\n" + "\n\n".join(figures) + "\n")
    print(md)
    write_results(NAME, {"n_frames": n_frames, "rows": rows, "best": best,
                         "wall_s": run.wall_s, "load_average": list(run.load)})
    write_section(NAME, md, run.wall_s)


if __name__ == "__main__":
    main()
