"""Speed and memory of the feature transformers against a per-frame loop, a copy and a read.

Also the throughput against the input size (a figure, with the ``plots`` extra).
``SceneMaskEncoder`` is timed with both engines (numba's needs the ``fast`` extra; without
it only numpy's rows are measured, and the report says so).

Usage: python -m benchmarks.bench_features [--quick] [--frames N] [--scene-samples N]
"""

import math
import os
import time
import tracemalloc

import numpy as np

from benchmarks._common import Run, parser
from benchmarks._report import (legend_below, markdown_table, write_figure, write_results,
                                write_section)
from vrufeat.datasets import KEYPOINTS, make_pedestrians
from vrufeat.pose import ArmAngles, HeadKeypoints, LegGeometry
from vrufeat.scene import (LABEL_MAPS, SCENE_CLASSES, SceneContextEncoder,
                           SceneMaskEncoder)
from vrufeat.temporal import StackFrames, TemporalImputer, TemporalPooling
from vrufeat.windows import SlidingWindow


K = {name: i for i, name in enumerate(KEYPOINTS)}
#: SceneMaskEncoder's engines to time: numba's where it is installed (``"auto"`` finds it).
ENGINES = ("numpy",) + (("numba",) if SceneMaskEncoder().fit().engine_ == "numba" else ())
OBS_LEN = 30
#: Frames of the per-frame Python loops (timed, then extrapolated to the full input).
LOOP_FRAMES = 20_000
#: Input sizes of the throughput sweep: frames of pose, and (height, width) of scene masks.
SWEEP_FRAMES = (3_000, 30_000, 300_000)
SWEEP_SIZES = ((90, 160), (180, 320), (360, 640), (720, 1280))


def times_in_turn(funcs, repeats):
    """Wall times of each of ``funcs`` (an array each) in ``repeats`` rounds that call each in turn.

    After one warm-up call of each. Taking turns, the calls of one round meet about the
    same load of a shared machine, whose load changes from one round to the next.
    """
    for func in funcs.values():
        func()
    times = {name: [] for name in funcs}
    for _ in range(repeats):
        for name, func in funcs.items():
            t = time.perf_counter()
            func()
            times[name].append(time.perf_counter() - t)
    return {name: np.array(ts) for name, ts in times.items()}


def best_time(func, repeats):
    """Best wall time of ``repeats`` calls, after one warm-up call."""
    return times_in_turn({"func": func}, repeats)["func"].min()


def peak_extra_mb(func, output_nbytes):
    """Peak memory numpy allocates during ``func()`` beyond its output, in MB."""
    tracemalloc.start()
    func()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return max(peak - output_nbytes, 0) / 1e6


# Straightforward per-frame loops: the baselines, and an independent check of the results.

def _point(frame, name):
    x, y, v = frame[K[name]]
    return (x, y) if v > 0 else None


def _vector(a, b):
    return None if a is None or b is None else (b[0] - a[0], b[1] - a[1])


def _between(u, v):
    if u is None or v is None:
        return math.nan
    cross, dot = abs(u[0] * v[1] - u[1] * v[0]), u[0] * v[0] + u[1] * v[1]
    return math.nan if cross == 0 and dot == 0 else math.atan2(cross, dot)


def _torso(frame):
    pts = [_point(frame, k) for k in ("l_shoulder", "r_shoulder", "l_hip", "r_hip")]
    if None in pts:
        return math.nan, None, None
    sc = ((pts[0][0] + pts[1][0]) / 2, (pts[0][1] + pts[1][1]) / 2)
    hc = ((pts[2][0] + pts[3][0]) / 2, (pts[2][1] + pts[3][1]) / 2)
    length = math.dist(sc, hc)
    return (length or math.nan), sc, hc


def leg_loop(frames):
    out = []
    for f in frames.tolist():
        scale, _, hc = _torso(f)
        row = []
        for side in ("r", "l"):
            knee, ankle = _point(f, f"{side}_knee"), _point(f, f"{side}_ankle")
            row.append(math.nan if knee is None or ankle is None
                       else math.dist(knee, ankle) / scale)
        for side in ("r", "l"):
            knee = _point(f, f"{side}_knee")
            row.append(_between(_vector(knee, _point(f, f"{side}_hip")),
                                _vector(knee, _point(f, f"{side}_ankle"))))
        hips = _point(f, "l_hip"), _point(f, "r_hip")
        centre = ((hips[0][0] + hips[1][0]) / 2, (hips[0][1] + hips[1][1]) / 2) \
            if None not in hips else (math.nan, math.nan)
        out.append(row + [centre[0] / 1920, centre[1] / 1080])
    return np.array(out, dtype=np.float32)


def head_loop(frames):
    out = []
    for f in frames.tolist():
        scale, sc, _ = _torso(f)
        row = []
        for name in KEYPOINTS[:7]:
            x, y, v = f[K[name]]
            if v > 0 and sc is not None:
                row += [(x - sc[0]) / scale, (y - sc[1]) / scale, v]
            else:
                row += [math.nan, math.nan, v]
        out.append(row)
    return np.array(out, dtype=np.float32)


def arm_loop(frames):
    out = []
    for f in frames.tolist():
        p = {k: _point(f, k) for k in KEYPOINTS[5:11]}
        lower = [_vector(p[f"{s}_elbow"], p[f"{s}_wrist"]) for s in "lr"]
        upper = [_vector(p[f"{s}_shoulder"], p[f"{s}_elbow"]) for s in "lr"]
        out.append([_between(_vector(p[f"{s}_elbow"], p[f"{s}_shoulder"]), lower[i])
                    for i, s in enumerate("lr")] + [_between(*lower), _between(*upper)])
    return np.array(out, dtype=np.float32)


def context_loop(frames, columns):
    idx = {c: i for i, c in enumerate(columns)}
    out = []
    for f in frames.tolist():
        sources = [f[idx[c]] for c in ("traffic_light", "ped_sign", "stop_sign")]
        signal = 1.0 if any(s > 0 for s in sources) else (
            math.nan if any(s < 0 for s in sources) else 0.0)
        cross = math.nan if f[idx["ped_crossing"]] < 0 else float(f[idx["ped_crossing"]] >= 1)
        lanes = math.nan if f[idx["num_lanes"]] < 0 else float(f[idx["num_lanes"]] >= 3)
        out.append([signal, cross, lanes])
    return np.array(out, dtype=np.float32)


def imputer_loop(windows):
    out = windows.copy()
    for w in out:
        for f in range(w.shape[1]):
            series, last = w[:, f], math.nan
            for t in range(len(series)):
                last = series[t] = last if math.isnan(series[t]) else series[t]
            for t in range(len(series) - 2, -1, -1):
                if math.isnan(series[t]):
                    series[t] = series[t + 1]
            series[np.isnan(series)] = 0.0
    return out


def pooling_loop(windows):
    rows = []
    for w in windows:
        with np.errstate(invalid="ignore"):
            rows.append(np.concatenate([np.nanmean(w, 0), np.nanstd(w, 0), np.nanmin(w, 0),
                                        np.nanmax(w, 0), np.nanmean(np.diff(w, axis=0), 0)]))
    return np.array(rows)


def stack_loop(windows):
    return np.array([np.concatenate(list(w[-15:])) for w in windows])


def scene_naive(masks):
    """The issue's straightforward encoding (the input already has the output size)."""
    classes = [LABEL_MAPS["cityscapes"][c][0] for c in SCENE_CLASSES]
    return np.stack([(masks == c).mean(axis=1) for c in classes], axis=1)


def synthetic_windows(n_frames):
    """Windows of realistic poses and context, tiled to ``n_frames`` frames."""
    ws = SlidingWindow(OBS_LEN, 0, 5, attributes=("num_lanes",)).transform(
        make_pedestrians(40, random_state=0))
    reps = math.ceil(n_frames / (len(ws) * OBS_LEN))
    n = n_frames // OBS_LEN
    pose = np.concatenate([ws.X["pose"]] * reps)[:n]
    context = np.concatenate([ws.X["context"]] * reps)[:n]
    return pose, context, ws.context_names


def reads(X):
    """Two reads of all of ``X``'s bytes, ``np.sum`` and ``np.count_nonzero``, by result key."""
    return {"sum_rate": lambda: np.sum(X), "count_nonzero_rate": lambda: np.count_nonzero(X)}


def measure(name, est, X, loop, loop_input, n_items, unit, repeats, target=None,
            with_reads=False):
    """Time ``est.transform(X)`` against ``loop`` (on a subset) and a copy of ``X``.

    The copy (and with ``with_reads`` the two reads of ``X``) are timed in turn with
    ``transform``. The row has the best rate of each and, as ``fraction_of_*``, the
    median over the rounds of ``transform``'s speed relative to the other's in that round.
    """
    est.fit(X)
    funcs = {"rate": lambda: est.transform(X), "copy_rate": lambda: np.array(X, copy=True),
             **(reads(X) if with_reads else {})}
    times = times_in_turn(funcs, repeats)
    rates = {key: n_items / t.min() for key, t in times.items()}
    fractions = {key: float(np.median(t / times["rate"])) for key, t in times.items()}
    rate, copy_rate = rates["rate"], rates["copy_rate"]
    subset_items, loop_arg = loop_input
    t = time.perf_counter()
    expected = loop(loop_arg)
    loop_rate = subset_items / (time.perf_counter() - t)
    out = est.transform(X)
    got = out[:len(expected)] if unit == "samples" else out.reshape(-1, *expected.shape[1:])[
        :len(expected)]
    np.testing.assert_allclose(got, expected, rtol=2e-4, atol=2e-4, err_msg=name)
    row = {"transformer": name, "input": f"{X.shape}", "unit": unit, "rate": rate,
           "loop_rate": loop_rate, "loop_items": subset_items, "speedup_vs_loop": rate / loop_rate,
           "copy_rate": copy_rate, "fraction_of_copy": fractions["copy_rate"],
           "peak_extra_mb": peak_extra_mb(lambda: est.transform(X), out.nbytes),
           "output_mb": out.nbytes / 1e6}
    if with_reads:
        row.update(sum_rate=rates["sum_rate"], count_nonzero_rate=rates["count_nonzero_rate"],
                   fraction_of_sum=fractions["sum_rate"],
                   fraction_of_count_nonzero=fractions["count_nonzero_rate"])
    if target is not None:
        row["target"] = target
        row["target_met"] = rate >= target
    print(f"{name:22s} {rate:12.0f} {unit}/s  loop {loop_rate:10.0f}  copy {copy_rate:12.0f}",
          flush=True)
    return row


def throughput_sweep(pose, scene_samples, repeats):
    """Rates of the pose transformers and SceneMaskEncoder against the size of their input."""
    rows = []
    for n_frames in SWEEP_FRAMES:
        X = pose[:n_frames // OBS_LEN]
        for est in (LegGeometry(), HeadKeypoints(), ArmAngles()):
            est.fit(X)
            rows.append({"transformer": type(est).__name__, "frames": len(X) * OBS_LEN,
                         "rate": len(X) * OBS_LEN / best_time(lambda: est.transform(X),
                                                              repeats)})
    rng = np.random.default_rng(1)
    for h, w in SWEEP_SIZES:
        masks = rng.integers(0, 19, (scene_samples, OBS_LEN, h, w), dtype=np.uint8)
        encoders = {f"rate_{e}": SceneMaskEncoder(size=(h, w), engine=e).fit(masks)
                    for e in ENGINES}
        times = times_in_turn({**{key: (lambda enc=enc: enc.transform(masks))
                                  for key, enc in encoders.items()}, **reads(masks)}, repeats)
        rows.append({"transformer": "SceneMaskEncoder", "frame_size": f"{h}x{w}",
                     "bytes_per_sample": masks[0].nbytes,
                     **{key: scene_samples / t.min() for key, t in times.items()}})
    return rows


def draw_sweep(sweep):
    """Figure: frames/s of the pose transformers, MB/s of the scene encoder and of two reads."""
    def draw(fig):
        pose_ax, scene_ax = fig.subplots(1, 2)
        for name in ("LegGeometry", "HeadKeypoints", "ArmAngles"):
            rs = [r for r in sweep if r["transformer"] == name]
            pose_ax.plot([r["frames"] for r in rs], [r["rate"] for r in rs], "o-", label=name)
        pose_ax.set(xscale="log", yscale="log", xlabel="frames per transform call",
                    ylabel="frames / s", title="Pose features")
        rs = [r for r in sweep if r["transformer"] == "SceneMaskEncoder"]
        mb = [r["bytes_per_sample"] / 1e6 for r in rs]
        for key, label, style in [*((f"rate_{e}", f"SceneMaskEncoder({e})", "o-")
                                    for e in ENGINES),
                                  ("sum_rate", "read: np.sum", "s--"),
                                  ("count_nonzero_rate", "read: np.count_nonzero", "^--")]:
            scene_ax.plot(mb, [m * r[key] for m, r in zip(mb, rs)], style, label=label)
        scene_ax.set(xscale="log", yscale="log", xlabel=f"frame size ({OBS_LEN} frames per sample)",
                     ylabel="input MB / s", title="Scene masks")
        scene_ax.set_xticks(mb, [r["frame_size"] for r in rs], minor=False)
        scene_ax.minorticks_off()
        for ax in (pose_ax, scene_ax):
            ax.grid(True, which="both", alpha=0.3)
            legend_below(ax, fontsize="small", ncols=2)
    return draw


#: ``--quick``: small inputs and one round, a smoke run of every row that writes nothing.
QUICK = dict(frames=30_000, scene_samples=4, naive_samples=2, scene_sweep_samples=2,
             repeats=1)


def pose_rows(pose, context, columns, repeats):
    """Rows of the pose, context and temporal transformers against their per-frame loops."""
    n_frames = pose.shape[0] * OBS_LEN
    sub = LOOP_FRAMES // OBS_LEN
    rows = []
    for est, loop in [(LegGeometry(), leg_loop), (HeadKeypoints(), head_loop),
                      (ArmAngles(), arm_loop)]:
        rows.append(measure(type(est).__name__, est, pose, loop,
                            (sub * OBS_LEN, pose[:sub].reshape(-1, 17, 3)), n_frames,
                            "frames", repeats, target=5_000_000))
    rows.append(measure("SceneContextEncoder", SceneContextEncoder(columns=columns), context,
                        lambda c: context_loop(c, columns),
                        (sub * OBS_LEN, context[:sub].reshape(-1, context.shape[-1])),
                        n_frames, "frames", repeats))
    legs = LegGeometry().fit_transform(pose)
    filled = TemporalImputer().fit_transform(legs)
    rows.append(measure("TemporalImputer", TemporalImputer(), legs, imputer_loop,
                        (sub * OBS_LEN, legs[:sub]), n_frames, "frames", repeats))
    rows.append(measure("TemporalPooling", TemporalPooling(), filled, pooling_loop,
                        (sub * OBS_LEN, filled[:sub]), n_frames, "frames", repeats))
    rows.append(measure("StackFrames(15)", StackFrames(15), filled, stack_loop,
                        (sub * OBS_LEN, filled[:sub]), n_frames, "frames", repeats))
    return rows


def scene_rows(n_samples, naive_n, repeats):
    """Rows of SceneMaskEncoder (each engine, 1 and 2 jobs) against the naive comparison."""
    rng = np.random.default_rng(0)
    masks = rng.integers(0, 19, (n_samples, OBS_LEN, 360, 640), dtype=np.uint8)
    rows = []
    for engine, n_jobs in [("numpy", 1), *((e, n) for e in ENGINES[1:] for n in (1, 2))]:
        row = measure(f"SceneMaskEncoder(engine={engine!r}, n_jobs={n_jobs})",
                      SceneMaskEncoder(n_jobs=n_jobs, engine=engine),
                      masks, scene_naive, (naive_n, masks[:naive_n]), n_samples,
                      "samples", repeats, target=500, with_reads=True)
        row["naive_rate"] = row.pop("loop_rate")
        row["speedup_vs_naive"] = row.pop("speedup_vs_loop")
        row["target_met"] = row["rate"] >= 500 and row["fraction_of_sum"] >= 0.5
        rows.append(row)
    return rows


def tables(rows):
    """The main table and the table of SceneMaskEncoder against reads of its input."""
    table_rows = []
    for r in rows:
        base = r.get("loop_rate", r.get("naive_rate"))
        table_rows.append({
            "transformer": r["transformer"], "input": r["input"],
            "rate": f"{r['rate']:,.0f} {r['unit']}/s",
            "baseline": f"{base:,.0f}/s", "speed-up": f"{r['rate'] / base:,.0f}x",
            "copy": f"{r['copy_rate']:,.0f}/s", "of copy": f"{r['fraction_of_copy']:.2f}",
            "peak extra MB": f"{r['peak_extra_mb']:.1f}",
            "target": "" if "target" not in r else (
                f"{r['target']:,} {r['unit']}/s" + (" + 0.5 of np.sum" if "naive_rate" in r else "")
                + (": met" if r["target_met"] else ": MISSED")),
        })
    table = markdown_table(table_rows, ["transformer", "input", "rate", "baseline", "speed-up",
                                        "copy", "of copy", "peak extra MB", "target"])
    scene = [{"transformer": r["transformer"], "rate": f"{r['rate']:,.0f}/s",
              "np.sum": f"{r['sum_rate']:,.0f}/s", "of np.sum": f"{r['fraction_of_sum']:.2f}",
              "np.count_nonzero": f"{r['count_nonzero_rate']:,.0f}/s",
              "of np.count_nonzero": f"{r['fraction_of_count_nonzero']:.2f}"}
             for r in rows if "sum_rate" in r]
    return table, markdown_table(scene, ["transformer", "rate", "np.sum", "of np.sum",
                                         "np.count_nonzero", "of np.count_nonzero"])


def notes(args, n_frames, loop_frames, naive_n, run, read_table):
    """What was measured and how, for RESULTS.md."""
    return (
        f"\n\nBest of {args.repeats} rounds after a warm-up, one thread "
        "(`benchmarks._common.Run`: torch and the OpenMP/BLAS pools) except the `n_jobs=2` "
        f"row. Pose and context: "
        f"{n_frames:,} frames in windows of {OBS_LEN} (synthetic pedestrians from "
        "`make_pedestrians`, tiled); temporal transformers on the `LegGeometry` features of "
        "those windows. `baseline`: a straightforward per-frame Python loop, timed on the "
        f"first {loop_frames:,} frames and extrapolated as a rate (it also checks the "
        "results); for `SceneMaskEncoder`, the issue's "
        "`np.stack([(m == c).mean(axis=1) for c in classes])` on the first "
        f"{naive_n} samples. Scene: {args.scene_samples} windows of {OBS_LEN} random class "
        "masks of 360x640 (Cityscapes train ids 0-18; the encoder's speed does not depend on "
        "the content), with its two engines: `numpy` (a comparison and a sum over time per "
        "class) and `numba` (the `fast` extra: the five classes counted in one read)"
        + ("" if "numba" in ENGINES else " (numba is not installed here: no numba rows)")
        + ". `copy`: `np.array(X, copy=True)` of the same input (a fresh output, "
        "like the transformers'); each round calls `transform` and then the copy (and for "
        "`SceneMaskEncoder` the two reads below), so that they meet the same load; `of copy` "
        "(and `of np.sum`, `of np.count_nonzero` below) is the median over the rounds of "
        "the transform's speed relative to the other's in that round, so it need not be the "
        "ratio of the best rates shown. "
        "`peak extra MB`: peak numpy allocation "
        "during `transform` beyond its output (tracemalloc). The machine's cores are shared "
        f"with other work (load average {run.load[0]:.1f} at the start and "
        f"{run.load[1]:.1f} at the end of this run, on "
        f"{os.cpu_count()} cores), so absolute rates vary between runs; the ratios are "
        "measured within one run.\n\n"
        "SceneMaskEncoder against a read of the same bytes, timed in turn with it "
        "(`np.sum` and `np.count_nonzero` of the whole input, samples/s):\n\n" + read_table)


def main():
    p = parser(__doc__, quick="small inputs, one round; writes nothing")
    p.add_argument("--frames", type=int, default=1_000_000)
    p.add_argument("--scene-samples", type=int, default=64)
    p.add_argument("--naive-samples", type=int, default=16)
    p.add_argument("--scene-sweep-samples", type=int, default=8)
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args()
    if args.quick:
        vars(args).update(QUICK)
    naive_n = min(args.naive_samples, args.scene_samples)
    with Run() as run:
        if not args.quick:
            # Touch memory once so that first-use page faults do not fall on the first
            # measurement.
            np.ones(1_000_000_000, dtype=np.uint8)
        pose, context, columns = synthetic_windows(args.frames)
        rows = pose_rows(pose, context, columns, args.repeats)
        rows += scene_rows(args.scene_samples, naive_n, args.repeats)
        sweep = throughput_sweep(pose, args.scene_sweep_samples, args.repeats)
    n_frames = pose.shape[0] * OBS_LEN
    loop_frames = LOOP_FRAMES // OBS_LEN * OBS_LEN
    table, read_table = tables(rows)
    print(table)
    if args.quick:
        return
    write_results("features", {"frames": n_frames, "scene_samples": args.scene_samples,
                               "loop_frames": loop_frames, "naive_samples": naive_n,
                               "repeats": args.repeats, "wall_s": run.wall_s,
                               "load_average_start": run.load[0],
                               "load_average": run.load[1], "rows": rows, "sweep": sweep})
    figure = write_figure("features", "throughput", draw_sweep(sweep),
                          "Throughput against input size, one thread: pose features (left; "
                          "frames/s) and SceneMaskEncoder beside two reads of the same "
                          f"masks (right; input MB/s, {args.scene_sweep_samples} samples per "
                          "call)", size=(10, 4))
    write_section("features", table + notes(args, n_frames, loop_frames, naive_n, run,
                                            read_table) + "\n\n" + figure, run.wall_s)


if __name__ == "__main__":
    main()
