"""Tests of vrufeat.motion: crossing-prediction window features."""

import numpy as np
import pytest

from vrufeat.motion import TREND_LAGS, attribute_columns, motion_features, trend_features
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


def _long_window(x0=400.0, step=10.0, grow=0.0, frames=16):
    """A 40 x 100 px box from ``x0``, ``step`` px a frame, ``grow`` px a frame taller."""
    t = np.arange(frames, dtype=float)
    x, top = x0 + step * t, 500 - grow * t
    box = np.stack([x, top, x + 40, np.full(frames, 600.0)], axis=1)[None]
    vehicle = np.where(t < frames // 2, 0, 3)  # stopped, then decelerating
    context = np.stack([np.zeros(frames), vehicle], axis=1)[None]
    return {"box": box, "context": context}


def test_trend_features_hand_values():
    out = trend_features(_long_window(), ("ped_crossing", "vehicle"))[0]
    assert out.shape == (4 * len(TREND_LAGS) + 11 + 4,)
    for i, lag in enumerate(TREND_LAGS):  # 0.1 box heights a frame towards the centre
        np.testing.assert_allclose(out[4 * i:4 * i + 4], [lag / 10, lag / 10, 0, 0], atol=1e-12)
    np.testing.assert_allclose(out[12:16], [0, 0, 0.1, 0], atol=1e-12)  # steady, slope 0.1
    np.testing.assert_allclose(out[16:21], [550 / 1920, 590 / 1920, 600 / 1080, 100 / 1080,
                                            (600 - 540) / 100])
    np.testing.assert_allclose(out[21:23], [0.1, 0], atol=1e-12)
    np.testing.assert_allclose(out[23:], [3, 0, 3, 1.5])  # ego action last, first, change, mean


def test_trend_features_mirror_scale_and_no_vehicle():
    names = ("ped_crossing", "vehicle")
    left = trend_features(_long_window(), names)[0]
    right = trend_features(_long_window(x0=1480.0, step=-10.0), names)[0]  # mirrored
    assert right[0] == pytest.approx(-left[0]) and right[1] == pytest.approx(left[1])
    assert right[14] == pytest.approx(left[14])  # slope towards the centre
    closer = trend_features(_long_window(step=0.0, grow=2.0), names)[0]
    assert closer[3] == pytest.approx(np.log(130 / 122))  # 4 frames: 122 px to 130 px tall
    assert closer[15] > 0 and closer[1] == 0
    X = _long_window()
    alone = trend_features({"box": X["box"], "context": X["context"][..., :1]},
                           ("ped_crossing",))
    np.testing.assert_allclose(alone[0], left[:23])


def test_trend_features_bad_input():
    with pytest.raises(ValueError, match="more than 15 frames, got 3"):
        trend_features(_window(), NAMES)
    with pytest.raises(TypeError, match="'box' and 'context'"):
        trend_features({"box": _long_window()["box"]}, ("ped_crossing", "vehicle"))
    flat = _long_window()
    flat["box"][0, 3, 3] = flat["box"][0, 3, 1]  # a box of height 0
    with pytest.raises(ValueError, match="positive height"):
        trend_features(flat, ("ped_crossing", "vehicle"))
