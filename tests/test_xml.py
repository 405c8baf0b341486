"""Tests of the vectorised building blocks of the fast XML readers."""

import numpy as np
import pytest

from vrufeat.datasets._xml import Fallback, choices, decimals


def _spans(texts):
    """The bytes ``"t1" "t2" ...`` and the start and end of each text in it."""
    buf = b'"' + b'" "'.join(texts) + b'"'
    starts = np.cumsum([1] + [len(t) + 3 for t in texts[:-1]])
    return np.frombuffer(buf, dtype=np.uint8), starts, starts + [len(t) for t in texts]


def test_decimals_equal_float():
    rng = np.random.default_rng(0)
    texts = [f"{x:.{k}f}".encode() for x, k in zip(rng.uniform(-5000, 5000, 5000),
                                                  rng.integers(0, 8, 5000))]
    texts += [b"0", b"-0", b"-0.0", b"5.", b".5", b"-.5", b"007.50", b"999999999999999"]
    values = decimals(*_spans(texts))
    expected = [float(t) for t in texts]
    assert values.tolist() == expected
    assert np.signbit(values).tolist() == np.signbit(expected).tolist()


@pytest.mark.parametrize("text", [b"", b"-", b".", b"1.2.3", b"1-2", b"--1", b"1e5", b" 1",
                                  b"nan", b"1234567890123456"])
def test_decimals_decline_what_they_do_not_read_exactly(text):
    with pytest.raises(Fallback):
        decimals(*_spans([b"1.5", text]))


def test_choices_tell_keys_apart_by_length_and_first_byte():
    table = {b"not-crossing": 0, b"crossing": 1, b"crossing-irrelevant": -1}
    texts = [b"crossing", b"crossing-irrelevant", b"not-crossing", b"crossing"]
    assert choices(*_spans(texts), table).tolist() == [1, -1, 0, 1]
    with pytest.raises(ValueError, match="share a length and first byte"):
        choices(*_spans([b"ab"]), {b"ab": 0, b"ac": 1})
