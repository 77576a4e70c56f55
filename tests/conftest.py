import os

import pytest

from warp_dvm import Config


@pytest.fixture(scope="session")
def device():
    """Device the physics checks run on: ``WARP_DVM_TEST_DEVICE`` (default cpu)."""
    return os.environ.get("WARP_DVM_TEST_DEVICE", "cpu")


@pytest.fixture
def ideal(device):
    """A config of free swimmers: no light, no strategy, no interaction."""

    def make(**overrides):
        base = {"swarm": {"n": 2000}, "light": {"enabled": False}, "strategy": {"enabled": False},
                "interaction": {"enabled": False}, "run": {"dt": 0.002, "device": device},
                "output": {"every": 100, "tracks": 0}}
        cfg = Config.from_dict(base)
        return cfg.replace(**overrides) if overrides else cfg

    return make
