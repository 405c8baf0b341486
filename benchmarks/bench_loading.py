"""Loading speed and memory of load_jaad against `xz -dc` of the same archive, in one run.

Also load_jaad parsing in its own process (``n_jobs=1``, the default before
``n_jobs=None`` took the idle cores), and load_pie's time per MB of XML against
load_jaad's (both from folders) on the test suite's PIE files with every
pedestrian copied 60 times (``tests/_pie_files.py``; PIE's annotations are not
on this machine). ``--before REF`` adds the same loads by the library of git
commit ``REF`` (exported to a temporary folder), in the same run.

Usage: python -m benchmarks.bench_loading [--archive PATH] [--repeats N] [--before REF]
"""

import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

from benchmarks._common import JAAD_ARCHIVE, export_library
from benchmarks._common import parser as bench_parser
from benchmarks._report import markdown_table, write_results, write_section

CHILD = """
import json, resource, sys, time
if sys.argv[5]:
    sys.path.insert(0, sys.argv[5])  # the library of another commit
from vrufeat import datasets
n_jobs = None if sys.argv[3] == "None" else int(sys.argv[3])
t, cpu = time.perf_counter(), time.process_time()
tracks = getattr(datasets, sys.argv[4])(sys.argv[1], cache=sys.argv[2] == "1", n_jobs=n_jobs)
wall, cpu = time.perf_counter() - t, time.process_time() - cpu
print(json.dumps({"wall_s": wall, "cpu_s": cpu, "peak_mb": resource.getrusage(
    resource.RUSAGE_SELF).ru_maxrss / 1024, "tracks": len(tracks)}))
"""


def _xz(path):
    """Wall and user CPU seconds of ``xz -dc path`` to /dev/null."""
    t, user = time.perf_counter(), os.times().children_user
    subprocess.run(["xz", "-dc", str(path)], stdout=subprocess.DEVNULL, check=True)
    return time.perf_counter() - t, os.times().children_user - user


def _load(path, cache, env, n_jobs=None, loader="load_jaad", code=""):
    out = subprocess.run([sys.executable, "-c", CHILD, str(path), "1" if cache else "0",
                          str(n_jobs), loader, str(code)], capture_output=True, text=True,
                         env=env, check=True)
    return json.loads(out.stdout)


def _megabytes(folder):
    return sum(f.stat().st_size for f in Path(folder).rglob("*.xml")) / 1e6


def write_scaled_pie(root, copies=60):
    """The test suite's PIE files (``tests/_pie_files.py``) with every pedestrian copied."""
    from tests import _pie_files

    original = list(_pie_files.PEDESTRIANS)
    _pie_files.PEDESTRIANS[:] = [dict(p, id=f"{p['id']}_c{k}") for k in range(copies)
                                 for p in original]
    try:
        return _pie_files.write_pie(root)
    finally:
        _pie_files.PEDESTRIANS[:] = original


def per_mb_rows(jaad_folder, pie_folder, repeats, env, code="", label="", n_jobs=None):
    """Cold load time per MB of XML of JAAD and PIE folders, alternating (by the library
    in ``code``, this one if empty; ``n_jobs`` of both loaders)."""
    loads = (("JAAD (folder)", "load_jaad", jaad_folder),
             ("PIE (scaled test files)", "load_pie", pie_folder))
    times = {name: [] for name, _, _ in loads}
    for _ in range(repeats):  # in turn, so that both see the same load
        for name, loader, folder in loads:
            times[name].append(_load(folder, False, env, n_jobs, loader, code)["wall_s"])
    rows = []
    for name, _, folder in loads:
        mb = _megabytes(folder)
        rows.append({"data": name + label, "xml_mb": mb, "cold_s": min(times[name]),
                     "s_per_mb": min(times[name]) / mb})
    for row in rows:
        row["vs_jaad"] = row["s_per_mb"] / rows[0]["s_per_mb"]
    return rows


def _has_load_pie(code, env):
    """Whether the library in ``code`` has ``load_pie`` (older commits have none)."""
    check = (f"import sys; sys.path.insert(0, {str(code)!r}); import vrufeat.datasets as d; "
             "print(hasattr(d, 'load_pie'))")
    return subprocess.run([sys.executable, "-c", check], capture_output=True, text=True,
                          env=env, check=True).stdout.strip() == "True"


def _baseline_python_peak(env):
    """Peak memory of a Python process that imports the loader and does nothing."""
    code = ("import resource, vrufeat.datasets; print(resource.getrusage("
            "resource.RUSAGE_SELF).ru_maxrss / 1024)")
    return float(subprocess.run([sys.executable, "-c", code], capture_output=True,
                                text=True, env=env, check=True).stdout)


def main():
    parser = bench_parser(__doc__, quick="one repeat, printed, nothing recorded")
    parser.add_argument("--archive", type=Path, default=JAAD_ARCHIVE)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--before", metavar="REF",
                        help="also time the library of this git commit, in the same run")
    args = parser.parse_args()
    if args.quick:
        args.repeats = 1
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, VRUFEAT_CACHE=str(Path(tmp) / "cache"))
        folder = Path(tmp) / "data"
        with tarfile.open(args.archive) as archive:
            archive.extractall(folder, filter="data")
        code = str(export_library(args.before, Path(tmp) / "before")) if args.before else ""
        rows = []
        inputs = [("archive (.tar.xz)", args.archive, None, ""),
                  ("folder", folder / "JAAD", None, ""),
                  ("archive (.tar.xz), n_jobs=1 (in this process)", args.archive, 1, "")]
        if args.before:
            inputs.append((f"archive (.tar.xz), before ({args.before})", args.archive, None,
                           code))
        for name, source, n_jobs, library in inputs:
            load_before = os.getloadavg()[0]
            # Its own cache: the entries of two libraries share their key.
            run_env = dict(env, VRUFEAT_CACHE=str(Path(tmp) / ("cache-before" if library
                                                                else "cache")))
            xz, cold = [], []
            for _ in range(args.repeats):  # in turn, so that both see the same load
                xz.append(_xz(args.archive))
                cold.append(_load(source, False, run_env, n_jobs, code=library))
            _load(source, True, run_env, code=library)  # fills the cache
            cached = [_load(source, True, run_env, code=library) for _ in range(args.repeats)]
            best_xz = min(wall for wall, _ in xz)
            best_cold = min(c["wall_s"] for c in cold)
            best_cpu = min(c["cpu_s"] for c in cold)
            xz_user = min(user for _, user in xz)
            rows.append({
                "input": name, "xz_s": best_xz, "cold_s": best_cold,
                "cold_over_xz": best_cold / best_xz, "xz_user_s": xz_user,
                "cold_cpu_s": best_cpu, "cpu_over_xz_user": best_cpu / xz_user,
                "cached_s": min(c["wall_s"] for c in cached),
                "peak_mb": max(c["peak_mb"] for c in cold + cached),
                "tracks": cold[0]["tracks"], "load_average": load_before})
        pie_folder = write_scaled_pie(Path(tmp) / "pie")
        per_mb = per_mb_rows(folder / "JAAD", pie_folder, args.repeats, env)
        per_mb += per_mb_rows(folder / "JAAD", pie_folder, args.repeats, env,
                              label=", n_jobs=1", n_jobs=1)
        if args.before and _has_load_pie(code, env):
            per_mb += per_mb_rows(folder / "JAAD", pie_folder, args.repeats, env, code,
                                  f", before ({args.before})")
        idle_mb = _baseline_python_peak(env)
    wall = time.perf_counter() - start
    if args.quick:
        print(rows, per_mb)
        return
    write_results("loading", {"rows": rows, "per_mb": per_mb, "python_import_peak_mb": idle_mb,
                              "repeats": args.repeats,
                              "targets": {"cold_over_xz": 8.0, "cached_s": 1.0,
                                          "peak_mb": 600, "pie_vs_jaad": 2.0}})
    table = markdown_table(rows, ["input", "xz_s", "cold_s", "cold_over_xz", "xz_user_s",
                                  "cold_cpu_s", "cpu_over_xz_user", "cached_s", "peak_mb",
                                  "tracks", "load_average"],
                           {"xz_s": "{:.2f}", "cold_s": "{:.2f}", "cold_over_xz": "{:.1f}x",
                            "xz_user_s": "{:.2f}", "cold_cpu_s": "{:.2f}",
                            "cpu_over_xz_user": "{:.1f}x", "cached_s": "{:.3f}",
                            "peak_mb": "{:.0f}", "load_average": "{:.1f}"})
    pie = markdown_table(per_mb, ["data", "xml_mb", "cold_s", "s_per_mb", "vs_jaad"],
                         {"xml_mb": "{:.1f}", "cold_s": "{:.2f}", "s_per_mb": "{:.4f}",
                          "vs_jaad": "{:.2f}x"})
    notes = (f"Best of {args.repeats} runs, each in a fresh process. `xz_s`: `xz -dc` of the "
             "same archive to /dev/null, measured in the same run, alternating with the "
             "loads (the baseline). `cold_s`: load_jaad(cache=False), default arguments "
             "unless the row says; `cold_cpu_s`: the CPU time of the loading process "
             "during that load (`time.process_time`: not the xz program it starts, nor "
             "forked parsers), against `xz_user_s`, the user CPU time of `xz -dc` (both "
             "less sensitive to the machine's load than wall times); a `before` row runs "
             "the library of that commit; `cached_s`: repeat load through the content-"
             f"keyed cache; `peak_mb`: peak RSS of the loading process (an idle Python that "
             f"imports vrufeat peaks at {idle_mb:.0f} MB); `load_average`: the machine's "
             "(shared) before the row. Targets: cold <= 8x xz, cached <= 1 s, peak < 600 MB."
             "\n\nload_pie against load_jaad per MB of annotation XML, both from folders, "
             "in the same run, with the default arguments and parsing in one process "
             "(`n_jobs=1`: the parsers' own speed; the scaled PIE files are 4 videos, one "
             "of them 49% of the XML, so parallel parsing cannot split them as evenly as "
             "JAAD's 346; target: PIE within 2x):")
    print(table)
    print(notes)
    print(pie)
    write_section("loading", table + "\n\n" + notes + "\n\n" + pie, wall)


if __name__ == "__main__":
    main()
