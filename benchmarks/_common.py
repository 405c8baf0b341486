"""What more than one benchmark uses: the harness of a run, and the settings they share.

Benchmarks are scripts run from the project root as modules (``python -m
benchmarks.<name>``), so that ``benchmarks`` is a package they import from
without editing ``sys.path``. Every one of them parses its command line with
:func:`parser` and runs inside :class:`Run` (one thread, wall time, load
average).
"""

import argparse
import io
import os
import subprocess
import tarfile
import time
from pathlib import Path

import numpy as np

from vrufeat.datasets import Track, TrackSet
from vrufeat.tasks import N_CLASSES, TASKS

#: The JAAD annotation archive: ``$VRUFEAT_JAAD``, else ``../shared/data`` beside the project.
JAAD_ARCHIVE = Path(os.environ.get("VRUFEAT_JAAD") or Path(__file__).resolve().parents[2]
                    / "shared" / "data" / "JAAD-annotations.tar.xz")


def parser(doc, quick="a smoke run that writes nothing"):
    """The argument parser of a benchmark: its docstring as help, and ``--quick``.

    Parameters
    ----------
    doc : str
        The benchmark's module docstring; its first line is the description,
        the rest the epilog of ``--help``.
    quick : str, default="a smoke run that writes nothing"
        Help of ``--quick``, which every benchmark has.

    Returns
    -------
    argparse.ArgumentParser

    Examples
    --------
    >>> from benchmarks._common import parser
    >>> parser("Time a thing.\\n\\nLonger text.").parse_args(["--quick"]).quick
    True
    """
    first, _, rest = doc.strip().partition("\n")
    p = argparse.ArgumentParser(description=first, epilog=rest.strip() or None,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help=quick)
    return p


class Run:
    """One benchmark run: its thread limits, wall time and the load average around it.

    The machine is shared, so a run uses ``threads`` threads for torch and for
    the BLAS/OpenMP pools (threadpoolctl); change it with ``Run(threads=n)``.
    Worker processes set their own (one each, as joblib's loky does).

    Parameters
    ----------
    threads : int, default=1
        Threads of torch and of the native thread pools inside the run.

    Attributes
    ----------
    wall_s : float
        Seconds from entering to leaving (so far, inside the block).
    load : tuple of float
        1-minute load average when the run started and (after it) when it ended.

    Examples
    --------
    >>> from benchmarks._common import Run
    >>> with Run() as run:
    ...     pass
    >>> run.wall_s >= 0, len(run.load)
    (True, 2)
    >>> run.load_note().startswith("Load average")
    True
    """

    def __init__(self, threads=1):
        self.threads = threads

    def __enter__(self):
        import torch
        from threadpoolctl import threadpool_limits

        self._torch_threads = torch.get_num_threads()
        torch.set_num_threads(self.threads)
        self._limits = threadpool_limits(limits=self.threads)
        self.load = (os.getloadavg()[0],)
        self._start = time.perf_counter()
        self.__dict__.pop("_end", None)
        return self

    def __exit__(self, *exc):
        import torch

        self._end = time.perf_counter()
        self.load = (self.load[0], os.getloadavg()[0])
        self._limits.unregister()
        torch.set_num_threads(self._torch_threads)
        return False

    @property
    def wall_s(self):
        return getattr(self, "_end", time.perf_counter()) - self._start

    def load_note(self):
        """One sentence for RESULTS.md: the load average around the run, on a shared machine."""
        after = f", {self.load[1]:.1f} after" if len(self.load) > 1 else ""
        return (f"Load average {self.load[0]:.1f} before{after} (1 min; the machine is "
                f"shared with other jobs, so timings are noisy), {self.threads} thread(s).")


def export_library(ref, folder, packages=("vrufeat",)):
    """The ``packages`` of git commit ``ref`` written under ``folder``; returns ``folder``.

    A benchmark's ``--before REF`` runs that code in a child process with
    ``folder`` first on its ``sys.path``, beside this checkout in the same run.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from benchmarks._common import export_library
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     (export_library("HEAD", Path(tmp)) / "vrufeat" / "__init__.py").is_file()
    True
    """
    root = Path(__file__).resolve().parents[1]
    archive = subprocess.run(["git", "archive", ref, *packages], cwd=root, check=True,
                             capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(folder, filter="data")
    return folder


# -- VRUNet speed: bench_vrunet and bench_stream ---------------------------------------

#: Milliseconds per frame at 30 frames per second.
FRAME_BUDGET_MS = 1000 / 30
OBS_LEN = 30
MASK_SIZE = (512, 1024)  # the paper's segmentation output, before resizing
MODALITIES = ("pose", "box", "scene", "context")
#: Narrower VRUNet widths that fit a CPU's frame budget.
CPU_SETTINGS = dict(filters=64, hidden=64, scene_filters=(32, 32, 64, 64), scene_fc=(256, 128))


def frame_windows(n_windows, rng, shared_scene=True, mask_size=MASK_SIZE):
    """Random windows of ``n_windows`` pedestrians seen in the same ``OBS_LEN`` frames.

    Examples
    --------
    >>> import numpy as np
    >>> from benchmarks._common import frame_windows
    >>> X = frame_windows(3, np.random.default_rng(0), mask_size=(8, 16))
    >>> X["box"].shape, X["scene"].shape
    ((3, 30, 4), (3, 30, 8, 16))
    """
    from skorch.helper import SliceDict

    x1 = rng.uniform(0, 1800, (n_windows, 1)) + np.arange(OBS_LEN) * rng.normal(0, 2, (
        n_windows, 1))
    y1 = rng.uniform(400, 600, (n_windows, 1)) + np.zeros(OBS_LEN)
    h = rng.uniform(60, 300, (n_windows, 1)) + np.zeros(OBS_LEN)
    box = np.stack([x1, y1, x1 + h / 2.5, y1 + h], axis=2).astype(np.float32)
    pose = np.concatenate([rng.uniform(0, 1000, (n_windows, OBS_LEN, 17, 2)),
                           rng.uniform(0, 1, (n_windows, OBS_LEN, 17, 1))], axis=3)
    context = rng.integers(0, 3, (n_windows, OBS_LEN, 5)).astype(np.int8)
    window = rng.integers(0, 19, (OBS_LEN,) + mask_size, dtype=np.uint8)
    scene = (np.broadcast_to(window, (n_windows,) + window.shape) if shared_scene
             else rng.integers(0, 19, (n_windows, OBS_LEN) + mask_size, dtype=np.uint8))
    return SliceDict(box=box, pose=pose.astype(np.float32), context=context, scene=scene)


def training_set(n_windows, rng, mask_size=MASK_SIZE):
    """``(X, y)``: :func:`frame_windows` with a scene each and random labels of every task.

    Examples
    --------
    >>> import numpy as np
    >>> from benchmarks._common import training_set
    >>> X, y = training_set(4, np.random.default_rng(0), mask_size=(8, 16))
    >>> sorted(y), y["trajectory"].shape
    (['attention', 'crossing', 'distraction', 'gait', 'orientation', 'trajectory'], (4, 30, 4))
    """
    from skorch.helper import SliceDict

    X = frame_windows(n_windows, rng, shared_scene=False, mask_size=mask_size)
    y = {t: rng.integers(0, N_CLASSES[t], n_windows).astype(np.int8) for t in TASKS}
    y["trajectory"] = np.repeat(X["box"][:, -1:], 30, axis=1)
    return X, SliceDict(**y)


# -- trajectories: jaad_trajectory and jaad_trajectory_cv -------------------------------

#: Stride of the training windows (the test windows keep the protocol's 7).
TRAIN_STRIDE = 2
#: VRUNet's CPU settings (DESIGN: the paper's 500 epochs at lr 1e-5 take days here).
#: Prediction averages over mirrors (``flip_average``; the library's default until
#: 2026-12-24, when these benchmarks' figures were measured).
VRUNET_CPU = dict(filters=64, hidden=64, lr=2e-3, batch_size=128, lr_schedule="cosine",
                  flip_average=True, random_state=0)
#: VRUNet with the fully connected decoder (about 8x cheaper per epoch on a CPU): 30
#: epochs, dropout instead of the L2 penalty, and on JAAD the vehicle's action as the only
#: context column. Chosen on val (MSE_1.5, one seed, trajectory head alone): 750; every
#: context column 809, dropout 0.2 764, L2 1e-4 811, lr 3e-3 over 50 epochs 783; the
#: decoder reading the box's place at every frame (before this setting's change) 806.
#: The box encoder reads the place at the last frame only: chosen by the grouped CV over
#: the train videos (``jaad_trajectory_cv``: 842 against 881 with every frame's), which
#: val's 28 videos could not decide.
VRUNET_MLP = dict(traj_decoder="mlp", dropout=0.1, traj_l2=0.0, max_epochs=30,
                  box_place="last")
#: JAAD's context column of the vehicle's action (``vrufeat.datasets.CONTEXT``).
EGO_COLUMN = 4


def at_fps(tracks, factor):
    """Every ``factor``-th frame of each track, renumbered: e.g. synthetic 30 fps at 10 fps.

    The tracks' ``fps`` is divided by ``factor`` too, so models fitted on them know
    their frame rate.
    """
    out = []
    for t in tracks:
        keep = np.arange(0, len(t), factor)
        out.append(Track(t.video_id, t.ped_id, t.frames[0] + np.arange(len(keep)),
                         t.box[keep], image_size=t.image_size, pose=t.pose[keep],
                         labels={k: v[keep] for k, v in t.labels.items()},
                         context={k: v[keep] for k, v in t.context.items()},
                         attributes=t.attributes,
                         fps=None if t.fps is None else t.fps / factor))
    return TrackSet(out, tracks.videos)
