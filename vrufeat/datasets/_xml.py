"""Building blocks of the fast XML readers, with ElementTree as the fallback."""

import functools
import re
import xml.etree.ElementTree as ET

import numpy as np


class Fallback(Exception):
    """The fast reader met a layout it does not know; parse the file with ElementTree."""


def read_with_fallback(reader, name, data):
    """``reader(data)``, or ``reader(data, tree=...)`` where the fast path declines.

    ``reader`` raises :class:`Fallback` on a layout its regular expressions do
    not know; it is then called again with the ElementTree root. Any
    ``ValueError`` or ``TypeError`` comes back as a ``ValueError`` naming the
    file ``name``.
    """
    try:
        try:
            return reader(data)
        except Fallback:
            return reader(data, tree=parse_xml(data))
    except (ValueError, TypeError) as exc:
        raise ValueError(f"malformed file {name}: {exc}") from exc


def parse_xml(data):
    """The ElementTree root of ``data``; a ``ValueError`` for malformed XML."""
    try:
        return ET.fromstring(data)
    except ET.ParseError as exc:
        raise ValueError(f"not well-formed or truncated XML ({exc})") from None


def check_closed(data, root):
    """Raise :class:`Fallback` unless ``data`` ends with the closing tag of ``root``."""
    if not data[-4096:].rstrip().endswith(b"</" + root + b">"):
        raise Fallback


def chunks(data, opening, closing):
    """``(start, end)`` of each element opened by ``opening``, closed by ``closing``."""
    bounds = []
    start = data.find(opening)
    while start >= 0:
        start += len(opening)
        end = data.find(closing, start)
        if end < 0:
            raise Fallback
        bounds.append((start, end))
        start = data.find(opening, end)
    return bounds


def codes(values, table, name):
    """``int8`` codes of the byte strings ``values`` through ``table``; names unknown ones."""
    try:
        return np.fromiter(map(table.__getitem__, values), dtype=np.int8, count=len(values))
    except KeyError as exc:
        value = exc.args[0].decode(errors="replace")
        raise ValueError(f"unknown {name} value {value!r}; known values are "
                         f"{[k.decode() for k in table]}") from None


def decimals(buf, start, end):
    """float64 values of the decimal numbers ``buf[start:end]`` (``-?digits[.digits]``).

    ``buf`` is the file as a ``uint8`` array, ``start`` and ``end`` arrays of
    positions. Vectorised in place of ``float`` on each text, with the same
    result: the digits make an integer ``N`` below 2**53 and the value is
    ``N / 10**k``, one correctly rounded division, as ``float`` rounds.
    Anything else (exponents, blanks, more than 15 digits) is a
    :class:`Fallback`.

    Examples
    --------
    >>> import numpy as np
    >>> from vrufeat.datasets._xml import decimals
    >>> buf = np.frombuffer(b'"533.0" "-1.25" "7"', dtype=np.uint8)
    >>> decimals(buf, np.array([1, 9, 17]), np.array([6, 14, 18])).tolist()
    [533.0, -1.25, 7.0]
    """
    length = end - start
    if not len(length):
        return np.zeros(0)
    if length.min() < 1 or length.max() > 17:
        raise Fallback
    value, dot_at, n_dots, n_valid = (np.zeros(len(start), dtype=np.int64) for _ in range(4))
    negative = buf[start] == 45
    last = len(buf) - 1
    for column in range(int(length.max())):  # Horner's scheme, one character at a time
        inside = column < length
        char = buf[np.minimum(start + column, last)]
        digit = inside & (char - 48 < 10)
        dot = inside & (char == 46)
        value = np.where(digit, value * 10 + (char - 48), value)
        dot_at = np.where(dot, column, dot_at)
        n_dots += dot
        n_valid += digit | dot
    n_digits = length - n_dots - negative
    if (np.any(n_valid + negative != length) or n_dots.max() > 1 or n_digits.min() < 1
            or n_digits.max() > 15):
        raise Fallback
    value = value / _POWERS_OF_TEN[np.where(n_dots > 0, length - 1 - dot_at, 0)]
    return np.where(negative, -value, value)


_POWERS_OF_TEN = 10.0 ** np.arange(16)


def choices(buf, start, end, table):
    """``int8`` codes through ``table`` of the texts ``buf[start:end]``, each one of its keys.

    The caller has checked that every text is a key of ``table`` (a regular
    expression of their alternatives); the codes are looked up by length and
    first byte, which must tell the keys apart.

    Examples
    --------
    >>> import numpy as np
    >>> from vrufeat.datasets._xml import choices
    >>> buf = np.frombuffer(b"walking standing", dtype=np.uint8)
    >>> choices(buf, np.array([0, 8]), np.array([7, 16]), {b"standing": 0, b"walking": 1})
    array([1, 0], dtype=int8)
    """
    return _choice_table(tuple(table.items()))[end - start, buf[start]]


@functools.lru_cache(maxsize=None)
def _choice_table(items):
    """``(length, first byte) -> code`` array of the ``(key, code)`` pairs ``items``."""
    out = np.zeros((max(len(key) for key, _ in items) + 1, 256), dtype=np.int8)
    if len({(len(key), key[:1]) for key, _ in items}) != len(items):
        raise ValueError(f"keys {[key for key, _ in items]} share a length and first byte")
    for key, code in items:
        out[len(key), key[0]] = code
    return out


#: A CVAT box's opening tag (JAAD's and PIE's); its 16 quotes hold, in pairs, frame,
#: keyframe, occluded, outside, xbr, xtl, ybr and ytl.
BOX_TAG = (rb'<box frame="[^"<]*" keyframe="\d+" occluded="\d+" outside="\d+" xbr="[^"<]*" '
           rb'xtl="[^"<]*" ybr="[^"<]*" ytl="[^"<]*">')
#: The fields of :data:`BOX_TAG`, each the index of its opening quote.
BOX_FIELDS = {name: 2 * i for i, name in enumerate(
    ("frame", "keyframe", "occluded", "outside", "xbr", "xtl", "ybr", "ytl"))}


def box_run(names, value, tag=BOX_TAG, space=b""):
    """Regular expression of one or more CVAT boxes with the attribute elements ``names``.

    Each box is ``tag``, then ``<attribute name="NAME">TEXT</attribute>`` for
    each of ``names`` in that order, then ``</box>``; ``value(name, first)``
    is the pattern of a text (``first``: in the first box), ``space`` what
    may stand between the elements. No pattern may match a quote or a
    ``<``, so that every box has its quotes and ``<`` where :class:`Boxes`
    expects them.

    Examples
    --------
    >>> from vrufeat.datasets._xml import box_run
    >>> run = box_run((b"id",), lambda name, first: rb'[^<"]*')
    >>> box = b'<box frame="0" keyframe="1" occluded="0" outside="0" xbr="2" xtl="1" ybr="2" ytl="1">'
    >>> bool(run.fullmatch(2 * (box + b'<attribute name="id">a</attribute></box>')))
    True
    """
    def box(first):
        parts = [tag]
        for name in names:
            parts += [space, rb'<attribute name="', re.escape(name), rb'">', value(name, first),
                      rb"</attribute>"]
        return b"".join(parts) + space + b"</box>"

    return re.compile(box(True) + b"(?:" + space + box(False) + b")*" + space)


class Boxes:
    """Where the values of the boxes of a file's CVAT tracks are, found all at once.

    Parameters
    ----------
    buf : ndarray of uint8
        The file.
    spans : ndarray of int, shape (n_tracks, 2)
        From each track's first box to its end; its boxes matched
        :func:`box_run`, so box ``i`` of a track with ``k`` attributes holds
        its quotes ``(16 + 2k) i ..`` and its ``<`` ``(2 + 2k) i ..``.
    n_names : ndarray of int, shape (n_tracks,)
        The number ``k`` of attributes of each track's boxes.

    Attributes
    ----------
    of_box : ndarray of int
        The track of each box.
    bounds : ndarray of int
        The boxes of track ``t`` are ``bounds[t]:bounds[t + 1]``.

    Examples
    --------
    >>> import numpy as np
    >>> from vrufeat.datasets._xml import Boxes
    >>> data = 2 * (b'<box frame="7" keyframe="1" occluded="0" outside="0" xbr="9.5" '
    ...             b'xtl="1" ybr="4" ytl="2"><attribute name="id">a</attribute></box>')
    >>> boxes = Boxes(np.frombuffer(data, dtype=np.uint8), np.array([[0, len(data)]]),
    ...               np.array([1]))
    >>> boxes.numbers(("frame", "xbr")).tolist()
    [[7.0, 9.5], [7.0, 9.5]]
    >>> start, end = boxes.text(np.arange(2), np.zeros(2, dtype=int), b"id")
    >>> [data[a:b] for a, b in zip(start, end)]
    [b'a', b'a']
    """

    def __init__(self, buf, spans, n_names):
        self.buf = buf
        self.quotes, self.opens = np.flatnonzero(buf == 34), np.flatnonzero(buf == 60)
        first_quote, end_quote = np.searchsorted(self.quotes, spans.T)
        counts = (end_quote - first_quote) // (16 + 2 * n_names)
        self.of_box = np.repeat(np.arange(len(spans)), counts)
        self.bounds = np.r_[0, np.cumsum(counts)]
        rank = np.arange(self.bounds[-1]) - self.bounds[self.of_box]
        self._quote = first_quote[self.of_box] + rank * (16 + 2 * n_names)[self.of_box]
        self._open = (np.searchsorted(self.opens, spans[:, 0])[self.of_box]
                      + rank * (2 + 2 * n_names)[self.of_box])

    def field(self, name):
        """``(start, end)`` of the value of tag field ``name`` (:data:`BOX_FIELDS`) of
        every box."""
        quote = self._quote + BOX_FIELDS[name]
        return self.quotes[quote] + 1, self.quotes[quote + 1]

    def numbers(self, names):
        """``(n_boxes, len(names))`` float64 values of the tag fields ``names``."""
        spans = [self.field(name) for name in names]
        return decimals(self.buf, np.stack([s for s, _ in spans], 1).ravel(),
                        np.stack([e for _, e in spans], 1).ravel()).reshape(-1, len(names))

    def text(self, rows, column, name):
        """``(start, end)`` of the text of attribute ``column`` (per box), named ``name``,
        of the boxes ``rows``."""
        first = self._open[rows] + 1 + 2 * column  # <attribute name="NAME">TEXT<
        return self.opens[first] + 19 + len(name), self.opens[first + 1]


def as_bytes(value):
    """``value`` as bytes (ElementTree gives str, the regular expressions bytes)."""
    return value if isinstance(value, bytes) else str(value).encode()


def by_frame(ids, values):
    """Array indexed by frame id holding ``values`` at ``ids`` and ``-1`` elsewhere."""
    out = np.full(int(ids.max()) + 1 if len(ids) else 0, -1, dtype=np.int8)
    out[ids] = values
    return out
