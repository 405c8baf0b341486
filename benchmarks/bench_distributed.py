"""The same searches with n_jobs=1, n_jobs=2 (loky) and on a 2-worker Dask LocalCluster.

Two searches: 8 candidates x 3 folds of a modular Pipeline (box features,
temporal pooling, gradient boosting) and a small VRUNetEstimator grid
(4 candidates x 3 folds). Each runs under the three backends in the same
process; wall times are ratios to ``n_jobs=1``, and every backend must give
the same ``cv_results_``. The Dask path's per-task overhead is measured on
no-op tasks (joblib batches them as it would a search's). Torch uses one
thread per process in every mode (what the workers get), so the ratios
compare parallelism, not thread counts. Run::

    python -m benchmarks.bench_distributed [--quick]

(about 10 minutes on 2 shared cores; ``--quick`` is a smoke run that writes nothing).
"""

import time

import joblib
import numpy as np
from distributed import LocalCluster
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.model_selection import GridSearchCV, GroupKFold
from sklearn.pipeline import make_pipeline

from benchmarks._common import Run, parser
from benchmarks._report import markdown_table, write_results, write_section
from estimators import VRUNetEstimator
from vrufeat.boxes import BoxFeatures
from vrufeat.datasets import make_pedestrians
from vrufeat.distributed import connect, dask_backend
from vrufeat.metrics import make_task_scorer
from vrufeat.temporal import TemporalPooling
from vrufeat.windows import LastFrames, SlidingWindow


N_NOOP = 200


def searches(quick):
    """``(name, make_search(n_jobs), X, y, groups)`` of the two searches."""
    tracks = make_pedestrians(12 if quick else 24, n_videos=6 if quick else 12, random_state=0)
    ws = SlidingWindow(15, 10, stride=3).transform(tracks)
    keep = ws.y["gait"] >= 0
    modular = make_pipeline(LastFrames(15), BoxFeatures(), TemporalPooling(),
                            HistGradientBoostingClassifier(max_iter=20 if quick else 50,
                                                           early_stopping=False,
                                                           random_state=0))
    modular_grid = {"histgradientboostingclassifier__learning_rate": [0.05, 0.1, 0.2, 0.3],
                    "histgradientboostingclassifier__max_depth": [3, None]}
    net = VRUNetEstimator(modalities=("pose", "box"), filters=16, hidden=16, head_hidden=16,
                          lstm_layers=1, lr=1e-3, batch_size=64,
                          max_epochs=1, flip_average=True, random_state=0)
    net_grid = {"hidden": [8, 16], "lr": [1e-3, 3e-3]}

    def make_modular(n_jobs):
        return GridSearchCV(modular, modular_grid, cv=GroupKFold(3), scoring="average_precision",
                            n_jobs=n_jobs, refit=False)

    def make_net(n_jobs):
        return GridSearchCV(net, net_grid, cv=GroupKFold(3), n_jobs=n_jobs, refit=False,
                            scoring=make_task_scorer("crossing", "average_precision"),
                            error_score="raise")

    return [("modular pipeline, 8 x 3 folds", make_modular, ws.X[keep], ws.y["gait"][keep],
             ws.groups[keep]),
            ("VRUNet, 4 x 3 folds", make_net, ws.X, ws.y, ws.groups)]


def timed(fn):
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def noop(i):
    return i


def warm_up():
    """Import what the searches run (done once per worker process, before any timing)."""
    import estimators  # noqa: F401
    import sklearn.ensemble  # noqa: F401
    import vrufeat.windows  # noqa: F401


def noop_overhead(client):
    """Seconds per no-op task: joblib sequential, loky (2) and Dask."""
    calls = [joblib.delayed(noop)(i) for i in range(N_NOOP)]
    out = {}
    for mode, ctx in (("n_jobs=1", lambda: joblib.parallel_backend("sequential")),
                      ("loky, n_jobs=2", lambda: joblib.parallel_backend("loky", n_jobs=2)),
                      ("Dask, 2 workers", lambda: dask_backend(client))):
        with ctx():
            joblib.Parallel(n_jobs=-1 if mode.startswith("Dask") else None)(calls[:20])  # warm
            _, wall = timed(lambda: joblib.Parallel(
                n_jobs=-1 if mode.startswith("Dask") else None)(calls))
        out[mode] = wall / N_NOOP
    return out


def main(quick=False):
    with Run() as run:
        rows, overhead, cluster_s = measure(quick)
    report(rows, overhead, cluster_s, run, quick)


def measure(quick):
    """Rows per search (its times with each backend), the per-task overheads, cluster start."""
    (cluster, client), cluster_s = timed(_start_cluster)
    # Both pools start and import before any timing: the ratios compare the runs.
    client.run(warm_up)
    joblib.Parallel(n_jobs=2)(joblib.delayed(warm_up)() for _ in range(4))
    rows = []
    try:
        for name, make, X, y, groups in searches(quick):
            base, base_s = timed(lambda: make(1).fit(X, y, groups=groups))
            n_fits = len(base.cv_results_["params"]) * 3
            row = {"search": name, "fits": n_fits, "n_jobs=1 (s)": base_s}
            results = {}
            results["loky"], row["loky 2 (s)"] = timed(lambda: make(2).fit(X, y, groups=groups))
            with dask_backend(client):
                results["dask"], row["Dask 2 (s)"] = timed(
                    lambda: make(-1).fit(X, y, groups=groups))
            row["loky / n_jobs=1"] = row["loky 2 (s)"] / base_s
            row["Dask / n_jobs=1"] = row["Dask 2 (s)"] / base_s
            row["same results"] = all(
                np.array_equal(r.cv_results_["mean_test_score"],
                               base.cv_results_["mean_test_score"])
                for r in results.values())
            rows.append(row)
        overhead = noop_overhead(client)
    finally:
        client.close()
        cluster.close()
    return rows, overhead, cluster_s


def report(rows, overhead, cluster_s, run, quick):
    """Print the tables; unless ``quick``, write them to the JSON and RESULTS.md."""

    columns = ["search", "fits", "n_jobs=1 (s)", "loky 2 (s)", "Dask 2 (s)", "loky / n_jobs=1",
               "Dask / n_jobs=1", "same results"]
    fmt = {c: "{:.1f}" for c in columns[2:5]} | {c: "{:.2f}" for c in columns[5:7]}
    table = markdown_table(rows, columns, fmt)
    over_rows = [{"backend": k, "ms per no-op task": v * 1e3} for k, v in overhead.items()]
    over_table = markdown_table(over_rows, ["backend", "ms per no-op task"],
                                {"ms per no-op task": "{:.2f}"})
    text = (f"{table}\n\nPer-task overhead ({N_NOOP} no-op tasks through joblib, batched as "
            f"joblib batches them):\n\n{over_table}\n\nStarting the 2-worker LocalCluster "
            f"(scheduler, 2 worker processes, torch imported on each) took {cluster_s:.1f} s, "
            "not counted above, nor is starting the loky pool (both pools import what the "
            f"searches use before any timing). {run.load_note()} One torch thread per "
            "process in every mode.")
    print(text)
    if not quick:
        write_results("bench_distributed", {"searches": rows, "noop_overhead_s": overhead,
                                            "cluster_start_s": cluster_s,
                                            "load_average": run.load})
        write_section("bench_distributed", text, run.wall_s)


def _start_cluster():
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           host="127.0.0.1", dashboard_address="127.0.0.1:0")
    return cluster, connect(cluster, torch_threads=1)


if __name__ == "__main__":
    main(parser(__doc__).parse_args().quick)
