import os

import pytest

from warp_dvm import Config


@pytest.fixture(scope="session")
def device():
    """Device the physics checks run on: ``WARP_DVM_TEST_DEVICE`` (default cpu)."""
    return os.environ.get("WARP_DVM_TEST_DEVICE", "cpu")


@pytest.fixture
def ideal(device):
    """A config of free swimmers: no light, no strategy, no interaction. Its box, I_*, L, R, Eq. 3's
    form, the phenotype quantum and dt are pinned (those the tests were written against), so that the
    tests that switch the light or the strategy on compare with references written for them,
    whatever the calibrated defaults."""

    def make(**overrides):
        base = {"domain": {"lx": 40.0, "ly": 40.0},
                "light": {"enabled": False, "i_star": 0.85},
                "strategy": {"enabled": False, "params": {"l": 0.00125, "r": 0.0, "form": "printed"}},
                "swarm": {"n": 2000, "phenotype_quantum": 0.5},
                "interaction": {"enabled": False}, "run": {"dt": 0.002, "device": device},
                "output": {"every": 100, "tracks": 0}}
        cfg = Config.from_dict(base)
        return cfg.replace(**overrides) if overrides else cfg

    return make
