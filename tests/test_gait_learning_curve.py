"""Tests of the gait learning curve (a benchmark)."""

import numpy as np
import pytest
from sklearn.ensemble import HistGradientBoostingClassifier

from benchmarks import gait_learning_curve as bench
from benchmarks import _paper as paper
from estimators import GaitClassifier
from vrufeat.datasets import make_pedestrians
from vrufeat.pose import LegGeometry


@pytest.fixture(scope="module")
def windows():
    return paper.windows(15, 10).transform(make_pedestrians(15, random_state=0))


def test_first_videos_are_nested_in_order_of_appearance(windows):
    groups = np.asarray(windows.groups)
    _, first = np.unique(groups, return_index=True)
    order = groups[np.sort(first)]
    two, four = bench.first_videos(windows, 2), bench.first_videos(windows, 4)
    assert set(np.asarray(two.groups)) == set(order[:2])
    assert set(np.asarray(two.groups)) < set(np.asarray(four.groups)) == set(order[:4])
    assert len(two) == np.isin(groups, order[:2]).sum()
    assert len(bench.first_videos(windows, None)) == len(windows)
    with pytest.raises(ValueError, match=f"{len(order) + 1} videos asked for"):
        bench.first_videos(windows, len(order) + 1)


def test_oracle_is_perfect_without_noise_and_skips_unknown_labels():
    y = np.array([1, 0, 1, 0, -1, 1])
    assert bench.oracle_ap(y, y) == pytest.approx(1.0)
    assert bench.label_wrong(y, y) == 0.0
    noisy = np.array([1, 1, 1, 0, 0, -1])  # one label changed; the last two not both known
    assert bench.label_wrong(noisy, y) == pytest.approx(1 / 4)
    assert bench.oracle_ap(noisy, y) < 1.0


def test_models_share_the_resnets_input(windows):
    split = paper.Split("synthetic", 15, windows, None, None, None, paper.QUICK, None)
    resnet = bench.model("resnets", split, seed=3)
    assert isinstance(resnet[-1], GaitClassifier) and resnet[-1].random_state == 3
    assert resnet[-1].mirror is None
    swapped = bench.model(bench.SWAP, split, seed=3)[-1]
    assert swapped.mirror == LegGeometry.LEG_SWAP and swapped.random_state == 3
    boosting = bench.model("boosting", split)
    assert isinstance(boosting[-1], HistGradientBoostingClassifier)
    features = [type(s).__name__ for s in resnet[:-1].named_steps.values()]
    assert features == ["LegGeometry", "TemporalImputer"]
    assert [type(s).__name__ for s in boosting[0].named_steps.values()] == features
    assert type(boosting[1]).__name__ == "TemporalPooling"
    assert bench.model("linear", split)[-1].__class__.__name__ == "LogisticRegression"


def test_quick_run_scores_every_model_at_every_size_and_writes_nothing(monkeypatch):
    def forbidden(*args, **kwargs):
        raise AssertionError("a quick run writes nothing")

    for name in ("write_results", "write_section", "write_figure"):
        monkeypatch.setattr(bench, name, forbidden)
    rows, oracles = bench.main(["--quick", "--n-jobs", "1"])
    assert set(oracles) == set(paper.OBS_LENS)
    assert all(0 < o["ap"] <= 1 and 0 <= o["label_wrong"] < 0.5 for o in oracles.values())
    assert all(0 < o["positives"] < o["ap"] for o in oracles.values())  # chance < the oracle
    points = {(r["obs"], r["videos"]) for r in rows}
    assert len(points) == 2 * len(paper.OBS_LENS)
    assert {(r["obs"], r["videos"], r["model"]) for r in rows} == {
        (obs, n, m) for obs, n in points for m in bench.MODELS}
    assert all(0 <= r["ap"] <= 1 and len(r["ap_per_seed"]) == 1 for r in rows)
    for obs in paper.OBS_LENS:  # the larger set holds more windows
        sizes = sorted({(r["videos"], r["windows"]) for r in rows if r["obs"] == obs})
        assert sizes[0][1] < sizes[1][1]


def _rows():
    ap = {"resnets": (0.80, 0.86), bench.SWAP: (0.83, 0.86), "linear": (0.82, 0.84),
          "boosting": (0.81, 0.87)}
    return [{"obs": 30, "videos": n, "windows": 10 * n, "model": m, "ap": ap[m][i],
             "ap_per_seed": [ap[m][i]] * (2 if m in bench.RESNETS else 1)}
            for m in ap for i, n in enumerate((35, 267))]


def test_differences_read_each_pair_at_each_size():
    text = bench.differences(_rows())
    assert text == ("Obs 30, at 35, 267 videos: resnets minus linear -0.020, +0.020; "
                    "resnets + leg swap minus linear +0.010, +0.020; "
                    "resnets + leg swap minus resnets +0.030, +0.000; "
                    "boosting minus resnets + leg swap -0.020, +0.010.")


def test_draw_curve_has_one_panel_per_observation_length_and_a_line_per_model():
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    fig = Figure()
    bench.draw_curve(_rows(), {30: {"ap": 0.95, "label_wrong": 0.04, "positives": 0.6}})(fig)
    (ax,) = fig.axes
    labels = [line.get_label() for line in ax.get_lines()]
    assert set(bench.MODELS) <= set(labels)
    chance = next(line for line in ax.get_lines() if line.get_label().startswith("chance"))
    assert set(chance.get_ydata()) == {0.6}
    resnets = next(line for line in ax.get_lines() if line.get_label() == "resnets")
    assert list(resnets.get_xdata()) == [35, 267] and list(resnets.get_ydata()) == [0.80, 0.86]
