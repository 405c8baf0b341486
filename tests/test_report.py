"""Tests of the benchmarks' reporting helpers (benchmarks/_report.py)."""

import sys

import pytest

from benchmarks import _report


@pytest.fixture
def results_dir(tmp_path, monkeypatch):
    monkeypatch.setattr(_report, "RESULTS_DIR", tmp_path / "results")
    return tmp_path / "results"


def draw_line(fig):
    fig.subplots().plot([0, 1, 2], [0, 1, 4])


def test_write_figure_saves_a_png_and_returns_its_embed(results_dir):
    pytest.importorskip("matplotlib")
    markdown = _report.write_figure("bench", "speed", draw_line, "Speed", size=(3, 2))
    path = results_dir / "bench_speed.png"
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert markdown == "![Speed](results/bench_speed.png)\n\n*Speed*"
    from matplotlib.image import imread
    assert imread(path).shape[:2] == (200, 300)  # inches x 100 dpi


def test_write_figure_without_matplotlib_says_so(results_dir, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)  # import fails
    markdown = _report.write_figure("bench", "speed", draw_line, "Speed")
    assert "not installed" in markdown and "Speed" in markdown
    assert "not drawn" in capsys.readouterr().out
    assert not results_dir.exists()


def test_write_figure_refuses_a_bad_stem(results_dir):
    with pytest.raises(ValueError, match="stem"):
        _report.write_figure("bench", "../speed", draw_line, "Speed")


def test_command_names_a_module_run_as_it_is_typed(monkeypatch):
    import types

    main = types.ModuleType("__main__")
    main.__spec__ = types.SimpleNamespace(name="benchmarks.paper_table")
    monkeypatch.setitem(sys.modules, "__main__", main)
    monkeypatch.setattr(sys, "argv", ["/abs/path/benchmarks/paper_table.py", "--quick"])
    assert _report.command() == "python -m benchmarks.paper_table --quick"
    main.__spec__ = None  # run as a file
    monkeypatch.setattr(sys, "argv", ["benchmarks/x.py"])
    assert _report.command() == "python benchmarks/x.py"


@pytest.fixture
def figure():
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure
    return Figure(figsize=(6, 3), layout="constrained")


def test_chance_line_is_a_dashed_line_at_the_level_given(figure):
    ax = figure.subplots()
    positive_rate = 0.37
    line = _report.chance_line(ax, positive_rate)
    assert set(line.get_ydata()) == {positive_rate}
    assert line.get_linestyle() == "--"
    assert line.get_label() == "chance (0.370)"
    assert _report.chance_line(ax, 0.5, label="always crossing").get_label() == "always crossing"


@pytest.mark.parametrize("level", [float("nan"), float("inf")])
def test_chance_line_refuses_a_level_that_is_not_finite(figure, level):
    with pytest.raises(ValueError, match="finite"):
        _report.chance_line(figure.subplots(), level)


def test_diagonal_line_joins_the_corners_of_the_unit_square(figure):
    line = _report.diagonal_line(figure.subplots(), "perfectly calibrated")
    assert line.get_xydata().tolist() == [[0, 0], [1, 1]]
    assert (line.get_linestyle(), line.get_label()) == ("--", "perfectly calibrated")


def overlaps(a, b):
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_legend_below_hides_neither_the_data_nor_the_axis_labels(figure):
    axes = figure.subplots(1, 2)
    legends = []
    for ax in axes:
        for k in range(6):
            ax.plot([0, 1], [k, k + 1], label=f"series {k}")
        ax.set(xlabel="a long x label", title="panel")
        legends.append(_report.legend_below(ax, ncols=2))
    figure.draw_without_rendering()  # runs the layout, which may move and shrink the axes
    for ax, legend in zip(axes, legends):
        box = legend.get_window_extent()
        assert not overlaps(box, ax.bbox)
        assert not overlaps(box, ax.xaxis.get_tightbbox())
        assert box.y1 <= ax.xaxis.get_tightbbox().y0
        assert box.y0 >= 0  # inside the figure
    assert [t.get_text() for t in legends[0].get_texts()] == [f"series {k}" for k in range(6)]


def test_figure_legend_lists_each_label_once_outside_every_axes(figure):
    axes = figure.subplots(1, 2)
    for ax in axes:
        ax.plot([0, 1], [0, 1], label="model A")
        ax.plot([0, 1], [1, 0], label="model B")
        ax.set_xlabel("x")
    axes[1].plot([0, 1], [0.5, 0.5], label="only right")
    legend = _report.figure_legend(figure, ncols=3)
    figure.draw_without_rendering()
    assert [t.get_text() for t in legend.get_texts()] == ["model A", "model B", "only right"]
    box = legend.get_window_extent()
    for ax in axes:
        assert not overlaps(box, ax.get_tightbbox())
