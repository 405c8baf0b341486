"""VRUNet speed: one video frame of 10 pedestrians (every output), and training throughput.

The frame budget at 30 fps is 33.3 ms. Latency is measured on the
estimator's ``predict_all`` (input checks, mean scene mask, forward pass,
pixels out) with and without mirror averaging (``flip_average``), through
skorch's ``forward`` as it was predicted before the direct path, and, in the
same run, on the bare torch module with prepared tensors, so the wrapper's
overhead is a ratio. The quality side of ``flip_average``: one VRUNet of
``jaad_trajectory.py``'s multi-task row (MLP decoder, box + ego action, gait,
attention and crossing heads; its training windows at stride 14 instead of 2, to fit
in minutes on a shared machine) predicts JAAD's test windows with and without it.
``--before REF`` also times the defaults of git commit ``REF``'s VRUNet (fitted
alike, in a child process), in turn with the others. Run::

    python -m benchmarks.bench_vrunet [--quick] [--archive PATH] [--before REF]

(about 10 minutes on 2 cores; ``--quick`` is a smoke run that writes nothing).
"""

import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from benchmarks._common import (CPU_SETTINGS, Run, EGO_COLUMN, FRAME_BUDGET_MS,
                                JAAD_ARCHIVE, MASK_SIZE, MODALITIES, OBS_LEN, VRUNET_CPU,
                                VRUNET_MLP, export_library, frame_windows, training_set)
from benchmarks._common import parser as bench_parser
from benchmarks._report import markdown_table, write_results, write_section
from estimators import VRUNetEstimator
from estimators._base import BaseNetEstimator
from estimators.vrunet import bfloat16_runs_on
from vrufeat.datasets import load_jaad, make_pedestrians
from vrufeat.metrics import task_average_precision, trajectory_errors
from vrufeat.windows import SlidingWindow

N_PEDESTRIANS = 10
#: The action heads of jaad_trajectory.py's multi-task row.
MULTI_TASKS = ("gait", "attention", "crossing")


def clocked(fn):
    """``fn`` made to return the milliseconds it took."""
    def clock():
        start = time.perf_counter()
        fn()
        return 1000 * (time.perf_counter() - start)
    return clock


def timed(clocks, repeats):
    """Times (ms) of each clock (a function returning how long it took), called in turn so
    that all see the same machine load."""
    for clock in clocks:
        clock()  # warm-up (allocations, oneDNN kernel selection)
    times = np.array([[clock() for clock in clocks] for _ in range(repeats)]).T
    return [{"median_ms": float(np.median(t)), "p90_ms": float(np.percentile(t, 90)),
             "min_ms": float(np.min(t))} for t in times]


BEFORE = """
import contextlib, pickle, sys, time
sys.path.insert(0, sys.argv[1])  # the library of another commit, before this checkout's
import numpy as np
import torch
from skorch.helper import SliceDict
from estimators import VRUNetEstimator
torch.set_num_threads(1)
with open(sys.argv[2], "rb") as f:
    X_fit, y_fit, frame, modalities = pickle.load(f)
# The frame's one scene window, shared by its pedestrians as in this run (np.broadcast_to).
n = len(frame["box"])
frame = SliceDict(**dict(frame, scene=np.broadcast_to(frame["scene"],
                                                   (n,) + frame["scene"].shape)))
with contextlib.redirect_stdout(sys.stderr):  # stdout carries the times
    net = VRUNetEstimator(modalities=modalities, max_epochs=1, random_state=0).fit(X_fit,
                                                                                 y_fit)
for _ in sys.stdin:
    start = time.perf_counter()
    net.predict_all(frame)
    print(1000 * (time.perf_counter() - start), flush=True)
"""


class BeforeClock:
    """A clock of ``predict_all`` of git commit ``ref``'s VRUNet at its defaults, fitted
    as this run's in a child process (one torch thread), on the same frame (whose scene
    window its pedestrians share)."""

    def __init__(self, ref, folder, X_fit, y_fit, frame):
        code = export_library(ref, Path(folder) / "before", ("vrufeat", "estimators"))
        data = Path(folder) / "frame.pkl"
        # The scene window once: pickled, a broadcast one would become a copy per pedestrian.
        frame = dict(frame, scene=frame["scene"][0])
        data.write_bytes(pickle.dumps((X_fit, y_fit, frame, MODALITIES)))
        self.child = subprocess.Popen([sys.executable, "-c", BEFORE, str(code), str(data)],
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                      text=True)

    def __call__(self):
        self.child.stdin.write("\n")
        self.child.stdin.flush()
        line = self.child.stdout.readline()
        if not line:
            raise RuntimeError("the --before child stopped (its error is above)")
        return float(line)

    def close(self):
        self.child.stdin.close()
        self.child.wait()


class SkorchForward(VRUNetEstimator):
    """``VRUNetEstimator`` predicting through skorch's ``forward`` (the path before the
    direct one), with the module's own ``flip_average`` (set at fit)."""

    _forward = BaseNetEstimator._forward


def estimator_variants(net):
    """``{row name: estimator}``: the defaults, each ``flip_average`` and dtype, skorch's path."""
    default = VRUNetEstimator().flip_average
    variants = {f"predict_all, defaults (flip_average={default})": clone_with(
        net, flip_average=default)}
    for flip in (True, False):
        for dtype in dtypes():
            variants[f"predict_all, flip_average={flip}, {dtype}"] = clone_with(
                net, flip_average=flip, inference_dtype=dtype)
    skorch = clone_with(net)
    skorch.__class__ = SkorchForward
    variants["predict_all through skorch's forward, flip_average=True (before)"] = skorch
    return variants


def latency_rows(repeats, before=None):
    """Times of one frame's prediction by each variant, by the bare module (torch threads
    as set by the caller) and, given a git commit ``before``, by that commit's defaults."""
    rng = np.random.default_rng(0)
    X_fit, y_fit = training_set(8, rng)
    # flip_average=True at fit: the module's own setting, which skorch's path reads.
    net = VRUNetEstimator(modalities=MODALITIES, max_epochs=1, flip_average=True,
                          random_state=0).fit(X_fit, y_fit)
    frame = frame_windows(N_PEDESTRIANS, rng)
    module = net.net_.module_.eval()
    inputs, _ = net._prepare(frame, reset=False, need_box=True)
    tensors = {k: torch.as_tensor(v) for k, v in inputs.items() if k != "scene_table"}
    tensors["scene"] = torch.as_tensor(inputs["scene_table"])[tensors["scene_id"]]
    estimators = estimator_variants(net)

    def bare(dtype):
        def run():
            with torch.inference_mode(), torch.autocast(
                    "cpu", dtype=torch.bfloat16, enabled=dtype == "bfloat16"):
                module(**tensors, flip_average=False)
        return run

    clocks = [clocked(lambda e=e: e.predict_all(frame)) for e in estimators.values()]
    clocks += [clocked(bare(dtype)) for dtype in dtypes()]
    with tempfile.TemporaryDirectory() as tmp:
        if before:
            clocks.append(BeforeClock(before, tmp, X_fit, y_fit, frame))
        try:
            times = timed(clocks, repeats)
        finally:
            if before:
                clocks[-1].close()
    raw = dict(zip(dtypes(), times[len(estimators):]))
    rows = [{"what": name, **t, "vs_budget": t["median_ms"] / FRAME_BUDGET_MS,
             "vs_bare_module": t["median_ms"] / raw[est.inference_dtype]["median_ms"]}
            for (name, est), t in zip(estimators.items(), times)]
    rows += [{"what": f"bare module forward, one pass, {dtype}", **t,
              "vs_budget": t["median_ms"] / FRAME_BUDGET_MS, "vs_bare_module": 1.0}
             for dtype, t in raw.items()]
    if before:
        t = times[-1]
        rows.append({"what": f"predict_all, defaults, before ({before})", **t,
                     "vs_budget": t["median_ms"] / FRAME_BUDGET_MS,
                     "vs_bare_module": t["median_ms"] / raw["float32"]["median_ms"]})
    return rows


def flip_quality_rows(archive, quick, train_stride=14):
    """JAAD test errors and APs of one fitted multi-task VRUNet, without and with
    ``flip_average``, and the time each takes to predict the test windows."""
    tracks = {s: load_jaad(archive, split=s) for s in ("train", "test")}
    train = SlidingWindow.trajectory_benchmark().set_params(stride=train_stride).transform(
        tracks["train"])
    test = SlidingWindow.trajectory_benchmark().transform(tracks["test"])
    if quick:
        train, test = train[np.arange(0, len(train), 20)], test[np.arange(0, len(test), 20)]
    net = VRUNetEstimator(modalities=("box", "context"), context_columns=(EGO_COLUMN,),
                          tasks=MULTI_TASKS, **{**VRUNET_CPU, **VRUNET_MLP,
                                                **({"max_epochs": 1} if quick else {})})
    net.fit(train.X, train.y)
    rows = []
    for flip in (False, True):
        net.set_params(flip_average=flip)
        start = time.perf_counter()
        out = net.predict_all(test.X)
        row = {"flip_average": flip, "train_windows": len(train), "test_windows": len(test),
               "predict_s": time.perf_counter() - start,
               **trajectory_errors(test.y["trajectory"], out["trajectory"])}
        for task, proba in zip(net.tasks_, out["proba"]):
            row[f"ap_{task}"] = task_average_precision(task, test.y[task], proba)
        rows.append(row)
    return rows


def _before_note(latency):
    """How the defaults compare with a ``before`` row, if there is one."""
    before = [r for r in latency if ", before (" in r["what"]]
    if not before:
        return ""
    ratio = latency[0]["median_ms"] / before[0]["median_ms"]
    return (f"; `{before[0]['what']}` is that commit's library, fitted alike in a child "
            f"process (one torch thread), and today's defaults take {ratio:.2f}x its time")


NO_BF16 = " (no bfloat16 rows: this CPU runs no bfloat16 LSTM)"


def dtypes():
    """The inference precisions to time: bfloat16 only where this CPU runs it."""
    return ("float32", "bfloat16") if bfloat16_runs_on("cpu") else ("float32",)


def clone_with(net, **params):
    """A copy of the fitted ``net`` with other prediction parameters."""
    copy = pickle.loads(pickle.dumps(net))
    return copy.set_params(**params)


def throughput_rows(n_windows, epochs):
    rng = np.random.default_rng(1)
    rows = []
    cases = [("paper widths, pose+box+scene+context, obs 30, masks 90x160", MODALITIES, {},
              training_set(n_windows, rng, mask_size=(90, 160))),
             ("CPU settings, box+context, obs 15", ("box", "context"), CPU_SETTINGS,
              _synthetic_windows(n_windows))]
    for name, mods, widths, (X, y) in cases:
        net = VRUNetEstimator(modalities=mods, max_epochs=epochs, lr=1e-3, random_state=0,
                              **widths)
        start = time.perf_counter()
        net.fit(X, y)
        wall = time.perf_counter() - start
        per_epoch = float(np.mean(net.net_.history[:, "dur"]))
        rows.append({"what": name, "windows": len(X["box"]), "epochs": epochs,
                     "fit_s": wall, "windows_per_s": len(X["box"]) / per_epoch})
    return rows


def _synthetic_windows(n_windows):
    ws = SlidingWindow(15, 45, stride=2).transform(make_pedestrians(60, random_state=0))
    ws = ws[np.arange(min(n_windows, len(ws)))]
    return ws.X, ws.y


def main():
    parser = bench_parser(__doc__, quick="few repeats, a smoke run that writes nothing")
    parser.add_argument("--archive", type=Path, default=JAAD_ARCHIVE,
                        help="JAAD annotations, for the quality of flip_average")
    parser.add_argument("--before", metavar="REF",
                        help="also time the defaults of this git commit, in the same run")
    args = parser.parse_args()
    with Run(threads=1) as run:
        latency = latency_rows(5 if args.quick else 30, args.before)
        throughput = throughput_rows(64 if args.quick else 512, 1 if args.quick else 2)
        quality = flip_quality_rows(args.archive, args.quick)
    if args.quick:
        print(latency, throughput, quality)
        return
    payload = {"frame_budget_ms": FRAME_BUDGET_MS, "torch_threads": run.threads,
               "load_average": list(run.load), "latency": latency,
               "throughput": throughput, "flip_quality": quality, "mask_size": MASK_SIZE,
               "scene_size": (90, 160), "quick": args.quick}
    write_results("bench_vrunet", payload)
    table = markdown_table(latency, ["what", "median_ms", "p90_ms", "min_ms",
                                     "vs_budget", "vs_bare_module"],
                           {c: "{:.2f}" for c in ("median_ms", "p90_ms", "min_ms",
                                                  "vs_budget", "vs_bare_module")})
    train = markdown_table(throughput, ["what", "windows", "epochs", "fit_s", "windows_per_s"],
                           {"fit_s": "{:.1f}", "windows_per_s": "{:.0f}"})
    aps = [f"ap_{t}" for t in MULTI_TASKS]
    flips = markdown_table(quality, ["flip_average", "mse_0.5", "mse_1.0", "mse_1.5", "c_mse",
                                     "cf_mse", *aps, "predict_s"],
                           {"predict_s": "{:.1f}", **{c: "{:.3f}" for c in aps},
                            **{c: "{:.0f}" for c in ("mse_0.5", "mse_1.0", "mse_1.5",
                                                     "c_mse", "cf_mse")}})
    q = quality[0]
    md = (f"One video frame: {N_PEDESTRIANS} pedestrians, {OBS_LEN} observed frames, the "
          f"paper's widths, all four modalities, masks {MASK_SIZE[0]}x{MASK_SIZE[1]} shared by "
          "the frame's pedestrians (`np.broadcast_to`), mean mask at the default scene size "
          f"90x160; `vs_budget` is the median over the 30 fps budget of "
          f"{FRAME_BUDGET_MS:.1f} ms; the variants are timed in turn so that they share "
          f"the machine's load{NO_BF16 if len(dtypes()) == 1 else ''}{_before_note(latency)}. "
          f"{run.load_note()}\n\n"
          f"{table}\n\nTraining throughput:\n\n{train}\n\n"
          "What mirror averaging buys: one VRUNet of `jaad_trajectory.py`'s multi-task row "
          f"(MLP decoder, box + ego action, {', '.join(MULTI_TASKS)} heads), fitted once on "
          f"{q['train_windows']} JAAD train windows (stride 14; the benchmark's stride 2 "
          f"would take 7x longer), predicting the {q['test_windows']} test windows without "
          "and with `flip_average` (one torch thread; squared pixels, average precision):"
          f"\n\n{flips}\n")
    write_section("bench_vrunet", md, run.wall_s)
    print(md)


if __name__ == "__main__":
    main()
