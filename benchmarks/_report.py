"""Shared reporting for benchmarks: JSON results, PNG figures and sections of RESULTS.md."""

import json
import math
import os
import platform
import re
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS_DIR = HERE / "results"
RESULTS_MD = HERE / "RESULTS.md"
HEADER = ("# Benchmark results\n\nWritten by the scripts in `benchmarks/`; never edited by "
          "hand. Each section names the command that produced it.\n")


def machine():
    """Describe this machine: CPU model, cores, Python and torch versions.

    Examples
    --------
    >>> from benchmarks._report import machine
    >>> "cores" in machine()
    True
    """
    cpu = platform.processor() or "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        import torch
        torch_version = torch.__version__
    except ImportError:
        torch_version = "absent"
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "torch": torch_version, "platform": platform.platform()}


def command():
    """The command line that is running, as a user types it in the project root.

    ``python -m benchmarks.<name> ...`` for a benchmark run as a module (as
    they are documented), else the script's path relative to the working folder.
    """
    spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    program = f"-m {spec.name}" if spec is not None else os.path.relpath(sys.argv[0])
    return "python " + " ".join([program] + sys.argv[1:])


def write_results(name, payload):
    """Write ``payload`` (plus machine and command) to ``results/<name>.json``."""
    RESULTS_DIR.mkdir(exist_ok=True)
    payload = {"benchmark": name, "command": command(), "machine": machine(),
               "date": time.strftime("%Y-%m-%d %H:%M:%S"), **payload}
    path = RESULTS_DIR / f"{name}.json"
    path.write_text(json.dumps(payload, indent=2, default=float) + "\n")
    return path


def read_results(name):
    """The payload :func:`write_results` recorded in ``results/<name>.json``.

    For a benchmark's ``--replot``: its figures drawn again from the recorded
    numbers, where only the drawing changed.

    Examples
    --------
    >>> from benchmarks._report import read_results
    >>> read_results("loading")["benchmark"]
    'loading'
    """
    return json.loads((RESULTS_DIR / f"{name}.json").read_text())


def write_figure(name, stem, draw, caption, size=(6.4, 4.0)):
    """Draw a PNG figure next to ``results/<name>.json`` and return its RESULTS.md embed.

    ``draw(fig)`` gets a fresh ``matplotlib.figure.Figure`` (no pyplot, so no
    global state or display) and draws on it; the figure is saved as
    ``results/<name>_<stem>.png``. Without matplotlib (the ``plots`` extra)
    nothing is drawn, a line on stdout says so, and the returned Markdown
    says so in place of the image, so that a benchmark runs either way.

    Parameters
    ----------
    name : str
        The benchmark's name, as given to :func:`write_results`.
    stem : str
        What the figure shows, part of its file name (letters, digits, ``_``).
    draw : callable
        ``draw(fig)`` adds the axes and artists to the figure.
    caption : str
        Alternative text of the image and the line printed under it.
    size : tuple of float, default=(6.4, 4.0)
        Width and height in inches (100 pixels per inch).

    Returns
    -------
    str
        Markdown to put in the benchmark's section of RESULTS.md.

    Examples
    --------
    >>> from benchmarks._report import write_figure
    >>> def draw(fig):
    ...     fig.subplots().plot([1, 2], [3, 4])
    >>> write_figure("example", "line", draw, "A line")  # doctest: +SKIP
    '![A line](results/example_line.png)\n\n*A line*'
    """
    if not re.fullmatch(r"\w+", stem):
        raise ValueError(f"stem must be letters, digits or '_', got {stem!r}")
    try:
        from matplotlib.figure import Figure
    except ImportError:
        print(f"{name}: figure {stem!r} not drawn: matplotlib is not installed "
              "(pip install 'vrufeat[plots]')")
        return f"*Figure not drawn ({caption}): matplotlib is not installed.*"
    fig = Figure(figsize=size, layout="constrained")
    draw(fig)
    RESULTS_DIR.mkdir(exist_ok=True)
    path = RESULTS_DIR / f"{name}_{stem}.png"
    fig.savefig(path, dpi=100)
    return f"![{caption}]({RESULTS_DIR.name}/{path.name})\n\n*{caption}*"


#: Style of a reference line (chance, perfect calibration): dashed dark grey, over bars and
#: patches (zorder 1) but under data lines (zorder 2).
REFERENCE_STYLE = {"color": "0.3", "linestyle": "--", "linewidth": 1.0, "zorder": 1.5}


def chance_line(ax, level, label=None):
    """Draw a chance level as a labelled dashed horizontal line across ``ax``.

    The chance level of average precision is the test set's share of
    positives (a random ranking's AP); of balanced accuracy it is
    ``1 / n_classes``. A ROC curve's chance line is the diagonal
    (:func:`diagonal_line`).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes to draw on.
    level : float
        The chance level, in the units of the y axis.
    label : str, optional
        The legend entry; default ``"chance (<level>)"`` with 3 decimals.

    Returns
    -------
    matplotlib.lines.Line2D
        The line (its label goes in the legend).

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> from benchmarks._report import chance_line
    >>> line = chance_line(Figure().subplots(), 0.25)
    >>> line.get_label(), line.get_ydata()[0]
    ('chance (0.250)', 0.25)
    """
    level = float(level)
    if not math.isfinite(level):
        raise ValueError(f"chance level must be a finite number, got {level}")
    return ax.axhline(level, label=f"chance ({level:.3f})" if label is None else label,
                      **REFERENCE_STYLE)


def diagonal_line(ax, label):
    """Draw the labelled dashed diagonal from (0, 0) to (1, 1) of a unit-square plot.

    The chance line of a ROC curve (label it ``"chance"``) and the perfect
    line of a reliability diagram (``"perfectly calibrated"``).

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> from benchmarks._report import diagonal_line
    >>> line = diagonal_line(Figure().subplots(), "chance")
    >>> line.get_xydata().tolist()
    [[0.0, 0.0], [1.0, 1.0]]
    """
    return ax.plot([0, 1], [0, 1], label=label, **REFERENCE_STYLE)[0]


def legend_below(ax, **kwargs):
    """Put the legend of ``ax`` under its x label, outside the axes, so it hides no data.

    For a panel whose legend is its own (per-panel values in the labels);
    :func:`figure_legend` draws one legend for panels that share their
    entries. The figure's constrained layout makes room for it. Call it after
    the x label and tick labels are set: the legend goes under them.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes whose labelled artists go in the legend.
    **kwargs
        Passed to ``ax.legend`` (``fontsize``, ``ncols``, ``title``, ...).

    Returns
    -------
    matplotlib.legend.Legend

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> from benchmarks._report import legend_below
    >>> ax = Figure(layout="constrained").subplots()
    >>> _ = ax.plot([0, 1], label="data")
    >>> [t.get_text() for t in legend_below(ax).get_texts()]
    ['data']
    """
    from matplotlib.transforms import ScaledTranslation

    fig = ax.figure
    # Tick labels and x label sit a fixed number of points under the axes, whatever the
    # layout does to the axes later: anchor the legend that far under the axes.
    below = (ax.bbox.y0 - ax.xaxis.get_tightbbox().y0) / fig.dpi
    shift = ScaledTranslation(0, -below, fig.dpi_scale_trans)
    return ax.legend(loc="upper center", bbox_to_anchor=(0.5, 0),
                     bbox_transform=ax.transAxes + shift, **kwargs)


def figure_legend(fig, **kwargs):
    """One legend for all panels of ``fig``, under them, each label once.

    Panels that share entries (a model drawn in the same colour in every
    panel) get one legend outside every axes, so it hides no data. Needs the
    figure's constrained layout (:func:`write_figure` sets it).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    **kwargs
        Passed to ``fig.legend`` (``ncols``, ``fontsize``, ...).

    Returns
    -------
    matplotlib.legend.Legend

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> from benchmarks._report import figure_legend
    >>> fig = Figure(layout="constrained")
    >>> for ax in fig.subplots(1, 2):
    ...     _ = ax.plot([0, 1], label="model")
    >>> [t.get_text() for t in figure_legend(fig).get_texts()]
    ['model']
    """
    entries = {}
    for ax in fig.axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(label, handle)
    return fig.legend(list(entries.values()), list(entries), loc="outside lower center",
                      **kwargs)


def write_section(name, markdown, wall_s):
    """Replace (or add) the ``## <name>`` section of RESULTS.md.

    The section gets the command, the wall time and the machine under its
    heading, followed by ``markdown`` (the table).
    """
    m = machine()
    body = (f"## {name}\n\nCommand: `{command()}`  \nWall time: {wall_s:.1f} s  \n"
            f"Machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, "
            f"torch {m['torch']}\n\n{markdown.strip()}\n")
    text = RESULTS_MD.read_text() if RESULTS_MD.exists() else HEADER
    sections = re.split(r"(?m)^(?=## )", text)
    head, rest = sections[0], sections[1:]
    rest = [s for s in rest if not s.startswith(f"## {name}\n")]
    rest.append(body)
    rest.sort(key=lambda s: s.split("\n", 1)[0])
    RESULTS_MD.write_text(head.rstrip() + "\n\n" + "\n".join(s.rstrip() + "\n" for s in rest))
    return RESULTS_MD


def markdown_table(rows, columns, formats=None):
    """Render ``rows`` (dicts) as a Markdown table over ``columns``.

    Examples
    --------
    >>> from benchmarks._report import markdown_table
    >>> print(markdown_table([{"a": 1.234}], ["a"], {"a": "{:.1f}"}))
    | a |
    |---|
    | 1.2 |
    """
    formats = formats or {}
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for row in rows:
        cells = []
        for c in columns:
            v = row.get(c, "")
            fmt = formats.get(c)
            cells.append(fmt.format(v) if fmt and isinstance(v, (int, float)) else str(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
