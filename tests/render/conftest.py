import pytest

pytest.importorskip("moderngl")

from render_scenes import school_recording, small_tank  # noqa: E402


@pytest.fixture(scope="session")
def tank():
    return small_tank()


@pytest.fixture(scope="session")
def school(tank):
    return school_recording(tank)
