import pytest
import torch


@pytest.fixture(autouse=True, scope="session")
def _private_cache(tmp_path_factory):
    """Plans and yardsticks go to a cache of the test session's own (subprocesses too), so a
    test never reads what an earlier session or the user planned."""
    patch = pytest.MonkeyPatch()
    patch.setenv("UAV_MARL_CACHE", str(tmp_path_factory.mktemp("uav_marl_cache")))
    yield
    patch.undo()


@pytest.fixture(autouse=True)
def _seed_and_threads():
    torch.manual_seed(0)
    yield
