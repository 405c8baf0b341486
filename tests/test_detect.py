import pickle

import cv2
import numpy as np
import pytest

from vrufeat.datasets import load_sample_video
from vrufeat.video import HOGDetector, read_frames, read_mot_detections

pytestmark = pytest.mark.skipif(not hasattr(cv2, "HOGDescriptor"),
                                reason=f"OpenCV {cv2.__version__} has no HOGDescriptor")


@pytest.fixture(scope="module")
def person(hog_detections):
    """A person of the sample clip in a crop: 73x145 pixels, about 30x90 of them the person."""
    (x1, y1, x2, y2) = read_mot_detections(hog_detections)[0][0][0].astype(int)
    clip = load_sample_video()
    _, image = next(read_frames(clip))
    return image[y1:y2, x1:x2]


def test_person_box_cuts_the_window_to_the_person(person):
    whole, scores = HOGDetector(group_threshold=0).detect(person)
    cut, cut_scores = HOGDetector(group_threshold=0, person_box="auto").detect(person)
    assert len(whole) >= 1 and len(cut) >= 1
    best, best_cut = whole[scores.argmax()], cut[cut_scores.argmax()]
    left, top, width, height = HOGDetector.PERSON_BOX["default"]
    w, h = best[2] - best[0], best[3] - best[1]
    np.testing.assert_allclose(best_cut, [best[0] + left * w, best[1] + top * h,
                                          best[0] + (left + width) * w,
                                          best[1] + (top + height) * h], atol=1e-3)
    given = HOGDetector(group_threshold=0, person_box=(0, 0, 0.5, 0.5)).detect(person)[0]
    np.testing.assert_allclose(given[0, 2:] - given[0, :2], [32, 64], atol=1e-3)


def test_daimler_model_and_small_images_are_padded(person):
    boxes, scores = HOGDetector(model="daimler", hit_threshold=0.5).detect(person)
    assert len(boxes) >= 1 and (scores > 0.5).all()
    # a crop smaller than the 64x128 window is padded, not refused
    boxes, _ = HOGDetector().detect(person[:100, :50])
    assert boxes.shape[1] == 4
    upscaled, _ = HOGDetector(upscale=1.5, group_threshold=0).detect(person)
    assert len(upscaled) and (upscaled[:, 2] <= person.shape[1] + 1).all()
    copy = pickle.loads(pickle.dumps(HOGDetector(model="daimler")))
    assert copy.model == "daimler" and len(copy.detect(person)[0]) >= 1


def test_bad_settings(person):
    with pytest.raises(ValueError, match="model must be 'default' or 'daimler'"):
        HOGDetector(model="inria").detect(person)
    with pytest.raises(ValueError, match="person_box must be None, 'auto' or"):
        HOGDetector(person_box=(0, 0, 1)).detect(person)
    with pytest.raises(ValueError, match="person_box must be"):
        HOGDetector(person_box=(0, 0, -1, 1)).detect(person)
