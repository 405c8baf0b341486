"""Streaming latency: StreamPredictor.update per frame against the batch predict of its windows.

For 1, 10 and 50 pedestrians in view, VRUNet at the paper's widths and at
the CPU settings, all four modalities (pose, box, scene masks shared by the
frame, context), 30 observed and 30 predicted frames: each timed frame
calls ``update`` (ring buffers, one batch through ``predict_all``) and, in
turn on the same machine load, ``predict_all`` on the same windows cut as
arrays (the batch path, the baseline). For 10 pedestrians at paper widths
the exported ONNX network (``estimators.onnx.OnnxVRUNet``) is timed on the
same windows beside torch. Run::

    python -m benchmarks.bench_stream [--quick]

(a few minutes; ``--quick`` is a smoke run that writes nothing).
"""

import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from skorch.helper import SliceDict

from benchmarks._common import (CPU_SETTINGS, FRAME_BUDGET_MS, MASK_SIZE, MODALITIES,
                                OBS_LEN, Run, parser, training_set)
from benchmarks._report import markdown_table, write_results, write_section
from estimators import VRUNetEstimator
from vrufeat.stream import StreamPredictor


PEDESTRIANS = (1, 10, 50)
WIDTHS = {"paper widths": {}, "CPU settings": CPU_SETTINGS}


def video(n_peds, n_frames, rng):
    """Per-frame boxes, poses, context of ``n_peds`` walking pedestrians, and masks."""
    t = np.arange(n_frames)
    x1 = rng.uniform(0, 1700, (n_peds, 1)) + t * rng.normal(0, 2, (n_peds, 1))
    y1 = rng.uniform(400, 600, (n_peds, 1)) + 0 * t
    h = rng.uniform(60, 300, (n_peds, 1)) + 0 * t
    box = np.stack([x1, y1, x1 + h / 2.5, y1 + h], axis=2).astype(np.float32)
    pose = np.concatenate([rng.uniform(0, 1000, (n_peds, n_frames, 17, 2)),
                           rng.uniform(0, 1, (n_peds, n_frames, 17, 1))], axis=3)
    context = rng.integers(0, 3, (n_peds, n_frames, 5)).astype(np.int8)
    masks = rng.integers(0, 19, (n_frames,) + MASK_SIZE, dtype=np.uint8)
    return box, pose.astype(np.float32), context, masks


def batch_windows(data, frame):
    """The windows ending at ``frame``, cut as arrays (the batch path's input)."""
    box, pose, context, masks = data
    seen = slice(frame - OBS_LEN + 1, frame + 1)
    n = len(box)
    return SliceDict(box=box[:, seen], pose=pose[:, seen], context=context[:, seen],
                     scene=np.broadcast_to(masks[seen], (n, OBS_LEN) + MASK_SIZE))


def stream_rows(nets, repeats):
    rows, rng = [], np.random.default_rng(1)
    for width, net in nets.items():
        for n in PEDESTRIANS:
            data = video(n, OBS_LEN + repeats + 1, rng)
            box, pose, context, masks = data
            stream = StreamPredictor(net)
            ids = list(range(n))

            def update(frame):
                return stream.update(frame, ids, box[:, frame], pose[:, frame],
                                     context[:, frame], masks[frame])

            for frame in range(OBS_LEN):       # fill the buffers
                out = update(frame)
            reference = net.predict_all(batch_windows(data, OBS_LEN - 1))
            np.testing.assert_allclose(out[0]["trajectory"], reference["trajectory"][0],
                                       atol=1e-2)
            times = {"update": [], "batch": []}
            for frame in range(OBS_LEN, OBS_LEN + repeats):
                start = time.perf_counter()
                update(frame)
                times["update"].append(1000 * (time.perf_counter() - start))
                start = time.perf_counter()
                net.predict_all(batch_windows(data, frame))
                times["batch"].append(1000 * (time.perf_counter() - start))
            upd, bat = (float(np.median(times[k])) for k in ("update", "batch"))
            rows.append({"model": width, "pedestrians": n, "update_ms": upd,
                         "update_p90_ms": float(np.percentile(times["update"], 90)),
                         "batch_ms": bat, "update_vs_batch": upd / bat,
                         "vs_budget": upd / FRAME_BUDGET_MS})
            print(rows[-1], flush=True)
    return rows


def onnx_rows(net, repeats):
    try:
        from estimators.onnx import OnnxVRUNet
        runner = OnnxVRUNet(net.export_onnx(Path(tempfile.mkdtemp()) / "vrunet.onnx"),
                            n_threads=torch.get_num_threads())
    except ImportError as exc:
        print(f"ONNX left out: {exc}")
        return []
    data = video(10, OBS_LEN, np.random.default_rng(2))
    X = batch_windows(data, OBS_LEN - 1)
    a, b = net.predict_all(X), runner.predict_all(X)
    diff = max(float(np.abs(p - q).max()) for p, q in zip(a["proba"], b["proba"]))
    fns = {"torch": net.predict_all, "onnxruntime": runner.predict_all}
    for fn in fns.values():
        fn(X)
    times = {k: [] for k in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            start = time.perf_counter()
            fn(X)
            times[name].append(1000 * (time.perf_counter() - start))
    base = float(np.median(times["torch"]))
    return [{"runtime": name, "pedestrians": 10, "median_ms": float(np.median(t)),
             "p90_ms": float(np.percentile(t, 90)), "vs_torch": float(np.median(t)) / base,
             "vs_budget": float(np.median(t)) / FRAME_BUDGET_MS, "max_proba_diff": diff}
            for name, t in times.items()]


def main():
    args = parser(__doc__, quick="few repeats, a smoke run that writes nothing").parse_args()
    repeats = 3 if args.quick else 20
    # torch's default threads (the frame budget is for the whole process), native pools too.
    with Run(threads=torch.get_num_threads()) as run:
        X_fit, y_fit = training_set(8, np.random.default_rng(0))
        nets = {width: VRUNetEstimator(modalities=MODALITIES, max_epochs=1, flip_average=True,
                                       random_state=0, **params).fit(X_fit, y_fit)
                for width, params in WIDTHS.items()}
        stream = stream_rows(nets, repeats)
        onnx = onnx_rows(nets["paper widths"], repeats)
    (load_before, load_after), wall = run.load, run.wall_s
    if args.quick:
        print(stream, onnx)
        return
    threads = torch.get_num_threads()
    write_results("bench_stream", {
        "frame_budget_ms": FRAME_BUDGET_MS, "torch_threads": threads, "obs_len": OBS_LEN,
        "mask_size": MASK_SIZE, "load_average": [load_before, load_after],
        "stream": stream, "onnx": onnx, "repeats": repeats})
    ms = {c: "{:.1f}" for c in ("update_ms", "update_p90_ms", "batch_ms", "median_ms",
                                 "p90_ms")}
    ratios = {c: "{:.2f}" for c in ("update_vs_batch", "vs_budget", "vs_torch")}
    table = markdown_table(stream, ["model", "pedestrians", "update_ms", "update_p90_ms",
                                    "batch_ms", "update_vs_batch", "vs_budget"],
                           {**ms, **ratios})
    md = (f"`StreamPredictor.update` per frame (median of {repeats} frames) against "
          "`predict_all` on the same windows cut as arrays (the batch path), timed in turn "
          f"on each frame. VRUNet, all four modalities, {OBS_LEN} observed and 30 "
          f"predicted frames, {MASK_SIZE[0]}x{MASK_SIZE[1]} scene masks shared by the "
          f"frame (mean mask at 90x160), {threads} torch threads; `vs_budget` is the "
          f"median over the 30 fps budget of {FRAME_BUDGET_MS:.1f} ms. Load average "
          f"{load_before:.1f} before, {load_after:.1f} after (the machine is shared).\n\n"
          f"{table}\n")
    if onnx:
        md += ("\nThe same 10 pedestrians' windows at paper widths through the exported "
               "network (`OnnxVRUNet.predict_all`, input preparation in Python as in torch) "
               "beside torch's `predict_all`, timed in turn; `max_proba_diff` is the largest "
               "difference of their probabilities:\n\n"
               + markdown_table(onnx, ["runtime", "pedestrians", "median_ms", "p90_ms",
                                       "vs_torch", "vs_budget", "max_proba_diff"],
                                {**ms, **ratios, "max_proba_diff": "{:.1e}"}) + "\n")
    write_section("bench_stream", md, wall)
    print(md)


if __name__ == "__main__":
    main()
