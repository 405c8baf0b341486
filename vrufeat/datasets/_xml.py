"""Building blocks of the fast XML readers, with ElementTree as the fallback."""

import functools
import itertools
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


def numbers(rows, kind):
    """``(n, k)`` array from ``findall`` tuples of number strings."""
    try:
        values = np.fromiter(map(kind, itertools.chain.from_iterable(rows)),
                             dtype=np.float64 if kind is float else np.int64)
    except ValueError:
        raise Fallback from None
    return values.reshape(len(rows), -1)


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
    value = np.zeros(len(start), dtype=np.int64)
    n_digits, n_decimals, n_dots = (np.zeros(len(start), dtype=np.int64) for _ in range(3))
    negative = buf[start] == 45
    bad = np.zeros(len(start), dtype=bool)
    for column in range(int(length.max())):  # Horner's scheme, one character at a time
        inside = column < length
        char = buf[np.where(inside, start + column, 0)]
        digit = inside & (char - 48 < 10)
        dot = inside & (char == 46)
        value = np.where(digit, value * 10 + (char - 48), value)
        n_digits += digit
        n_decimals += digit & (n_dots > 0)
        n_dots += dot
        bad |= inside & ~digit & ~dot & (~negative if column == 0 else True)
    if bad.any() or n_dots.max() > 1 or n_digits.min() < 1 or n_digits.max() > 15:
        raise Fallback
    value = value / _POWERS_OF_TEN[n_decimals]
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


def as_bytes(value):
    """``value`` as bytes (ElementTree gives str, the regular expressions bytes)."""
    return value if isinstance(value, bytes) else str(value).encode()


def by_frame(ids, values):
    """Array indexed by frame id holding ``values`` at ``ids`` and ``-1`` elsewhere."""
    out = np.full(int(ids.max()) + 1 if len(ids) else 0, -1, dtype=np.int8)
    out[ids] = values
    return out
