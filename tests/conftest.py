"""Shared fixtures: the JAAD archive (skipped where absent, failing in CI), a private cache,
the sample clip's recorded HOG detections."""

import os
from pathlib import Path

import pytest
import torch

# The test models are tiny: intra-op threads only add overhead, and on a shared
# 2-core machine they oversubscribe the CPU (GridSearchCV workers add their own).
torch.set_num_threads(1)

ROOT = Path(__file__).resolve().parents[1]
JAAD_ARCHIVE = Path(os.environ.get(
    "VRUFEAT_JAAD", ROOT.parent / "shared" / "data" / "JAAD-annotations.tar.xz"))


@pytest.fixture(scope="session", autouse=True)
def _private_cache(tmp_path_factory):
    """Keep the tests' JAAD cache away from the user's."""
    old = os.environ.get("VRUFEAT_CACHE")
    os.environ["VRUFEAT_CACHE"] = str(tmp_path_factory.mktemp("vrufeat-cache"))
    yield
    if old is None:
        os.environ.pop("VRUFEAT_CACHE", None)
    else:
        os.environ["VRUFEAT_CACHE"] = old


def pytest_collection_modifyitems(items):
    """Mark every test of the full JAAD archive ``slow`` (``-m "not slow"`` skips them)."""
    for item in items:
        if "jaad_path" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session")
def jaad_path():
    """Path of the complete JAAD annotation archive.

    Tests that need it are skipped where it is missing, except in CI
    (``CI=true``), where a missing archive fails them: CI must check the
    published counts.
    """
    if not JAAD_ARCHIVE.exists():
        message = f"JAAD archive not found at {JAAD_ARCHIVE} (set VRUFEAT_JAAD)"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(message + "; CI=true, so the tests of the full archive must run",
                        pytrace=False)
        pytest.skip(message)
    return JAAD_ARCHIVE


@pytest.fixture(scope="session")
def jaad_all(jaad_path):
    """All JAAD pedestrians (behaviour and others), gaps split."""
    from vrufeat.datasets import load_jaad

    return load_jaad(jaad_path)


@pytest.fixture(scope="session")
def hog_detections():
    """OpenCV 4.14's HOG people detector (``HOGDetector()``) on the sample clip, a det.txt."""
    return ROOT / "tests" / "data" / "vtest_clip_hog_det.txt"
