"""Tests of vrufeat.motion: crossing-prediction window features."""

import numpy as np
import pytest

from vrufeat.motion import attribute_columns, motion_features
from vrufeat.windows import ATTRIBUTE_CODES

NAMES = ("traffic_light", "vehicle", "ped_crossing")


def _window(x1=(400, 420, 440)):
    """One window of 3 frames: a 40 x 100 px box in the left half moving right."""
    box = np.array([[[x, 500, x + 40, 600] for x in x1]], dtype=float)
    context = np.array([[[0, 1, 0], [0, 1, 1], [2, 3, 1]]])
    return {"box": box, "context": context}


def test_motion_features_hand_values():
    out = motion_features(_window(), NAMES)
    assert out.shape == (1, 84 + 2 + 6 + 11 + 2)
    # Statistic-major pooling of 12 per-frame features: mean block first, "last" sixth.
    assert out[0, 8] == pytest.approx(0.2)  # towards the centre: 20 px / 100 px a frame
    assert out[0, 9] == pytest.approx(600 / 1080)  # bottom edge
    assert out[0, 60 + 10] == pytest.approx(0.5 - 460 / 1920)  # last |cx - 0.5|
    assert out[0, 60 + 11] == pytest.approx((960 - 460) / 100)  # in box heights
    assert out[0, 84:86] == pytest.approx([0.4, 0.4])  # shift over the window, box heights
    np.testing.assert_allclose(out[0, 86:92], [2 / 3, 0, 0, 0, 1 / 3, 1])  # traffic light
    np.testing.assert_allclose(out[0, 92:102], [0, 0, 2 / 3, 0, 0, 0, 1 / 3, 1, 0, 0])
    assert out[0, 102] == 1  # one change of the vehicle's action
    np.testing.assert_allclose(out[0, 103:], [2 / 3, 1])  # crosswalk


def test_motion_towards_the_centre_is_mirror_invariant():
    left = motion_features(_window(), NAMES)
    right = motion_features(_window(x1=(1480, 1460, 1440)), NAMES)  # mirrored, moving left
    assert right[0, 8] == pytest.approx(left[0, 8])
    assert right[0, 84] == pytest.approx(-0.4) and right[0, 85] == pytest.approx(0.4)


def test_motion_features_image_size_and_input_left_alone():
    X = _window()
    before = {k: v.copy() for k, v in X.items()}
    out = motion_features(X, NAMES, image_size=(960, 540))
    assert out[0, 9] == pytest.approx(600 / 540)
    for k in X:
        np.testing.assert_array_equal(X[k], before[k])


def test_motion_features_bad_input():
    with pytest.raises(ValueError, match="3 columns but context_names names 2"):
        motion_features(_window(), NAMES[:2])
    with pytest.raises(TypeError, match="'box' and 'context'"):
        motion_features({"box": _window()["box"]}, NAMES)
    with pytest.raises(ValueError, match="image_size"):
        motion_features(_window(), NAMES, image_size=(0, 540))


def test_attribute_columns_codes_and_one_hot():
    # Columns in any order; the output follows vrufeat.leakage.ANNOTATED.
    names = ("num_lanes", "signalized", "vehicle", "designated")
    context = np.array([[[2, 3, 0, 1], [2, 3, 1, 1]],
                        [[4, 0, 0, 0], [4, 1, 0, 0]]])
    out = attribute_columns(context, names)
    k = len(ATTRIBUTE_CODES["signalized"])
    assert out.shape == (2, 1 + k + 1)
    np.testing.assert_array_equal(out[:, 0], [1, 0])  # designated
    np.testing.assert_array_equal(out[:, 1:1 + k], [[0, 0, 0, 1, 0], [0, 1, 0, 0, 0]])
    np.testing.assert_array_equal(out[:, -1], [2, 4])  # num_lanes, as is


def test_attribute_columns_without_attributes():
    out = attribute_columns(np.zeros((3, 2, 1)), ("vehicle",))
    assert out.shape == (3, 0)
    with pytest.raises(ValueError, match=r"shape \(n, T, k\)"):
        attribute_columns(np.zeros((3, 2)), ("vehicle",))
