"""What the author of a plug-in tests before trusting a run to it.

A strategy declares ``top_speed``, the largest |w| its ``velocity`` can return, and the engine
believes it: the neighbour lists are sized by it, so a bound that under-reports lets pairs meet
unlisted, and the run goes on, silently wrong. No check at load can see that without running the
strategy, so :func:`check_top_speed` runs it: both Warp functions in one small kernel on the
CPU, over a grid of depths, times and phenotypes, in the light the engine would give them.
The built-in strategies' tests use it too.
"""

from dataclasses import dataclass

import numpy as np
import warp as wp

from .config import Config
from .light import Environment, day_state_at, light_at
from .parameters import environment
from .plugin_checks import check_plugin
from .plugins import plugin_section
from .strategies import Strategy
from .warp_settings import KERNEL_OPTIONS, configure_warp

#: Phenotypes of the default grid, as multiples of the config's mean w_down: a Poisson swarm's
#: fastest swimmers reach a few times the mean.
PHENOTYPE_MULTIPLES = np.linspace(0.0, 4.0, 17)


@dataclass(frozen=True)
class TopSpeedCheck:
    """What :func:`check_top_speed` found: the largest |w| / top_speed over the grid (at most 1
    once it passed; near 1 where the bound is tight), where it was, and how many points it saw."""

    ratio: float
    z: float  # [sigma]
    time: float  # [tau_G]
    w_down: float  # [sigma / tau_G]
    samples: int


def check_top_speed(strategy, config: Config | dict | None = None, *, depths=None, times=None, phenotypes=None,
                    rtol: float = 1e-6, atol: float = 1e-7, device: str = "cpu") -> TopSpeedCheck:
    """Check that ``strategy``'s ``top_speed`` bounds the |w| of its ``velocity`` at every point
    of a grid of depth, time and phenotype, evaluating both Warp functions as the engine's kernels
    do, in float32 on the CPU (or on ``device``).

    ``strategy``: a :class:`~warp_dvm.strategies.Strategy` subclass or instance, checked first as
    it would be when it loads. ``config``: a :class:`~warp_dvm.Config` or the mapping of one
    (``Config.from_dict``; its ``strategy.kind`` need not name the strategy) that gives the light,
    the niche H and ``strategy.params``; the default config if None. The grid: ``depths`` z
    [sigma] (default 201 from the surface to lz), ``times`` t [tau_G], each taken at the step
    nearest to it (default 97 over the first day), and ``phenotypes`` w_down [sigma / tau_G]
    (default 0 to 4 times the config's mean w_down).

    Raises AssertionError naming the strategy and the point where |w| exceeds top_speed by more
    than ``rtol`` top_speed + ``atol``; returns what it found (:class:`TopSpeedCheck`)."""
    configure_warp()
    plugin = strategy() if isinstance(strategy, type) else strategy
    name = f"{type(plugin).__module__}:{type(plugin).__qualname__}"
    check_plugin("strategy.kind", name, plugin, Strategy)
    config = config if isinstance(config, Config) else Config.from_dict(config or {})
    z, t, w_down = _grid(config, depths, times, phenotypes)
    steps = np.rint(t / config.run.dt).astype(np.int32)
    params = plugin.device_params(config, plugin_section(plugin, config.strategy.params, "strategy.params"))
    w, top = _sample(plugin, device, config.run.dt, environment(config), params, steps, z, w_down)
    over = np.abs(w) - (top * (1.0 + rtol) + atol)
    worst = int(np.argmax(over))
    if over[worst] > 0:
        raise AssertionError(f"{name}: top_speed({w_down[worst]:.6g}) = {top[worst]:.6g} is below |w| = "
                             f"{abs(w[worst]):.6g} of velocity at z = {z[worst]:.6g}, t = {t[worst]:.6g} "
                             f"(w_down = {w_down[worst]:.6g}): the neighbour lists would miss pairs")
    ratio = np.divide(np.abs(w), top, out=np.zeros_like(w), where=top > 0)
    best = int(np.argmax(ratio))
    return TopSpeedCheck(float(ratio[best]), float(z[best]), float(t[best]), float(w_down[best]), len(z))


def _grid(config: Config, depths, times, phenotypes) -> tuple:
    """Every (z, t, w_down) of the grid, flattened: the defaults of :func:`check_top_speed` where
    an axis is None."""
    if depths is None:
        depths = np.linspace(0.0, config.domain.lz, 201)
    if times is None:
        times = np.linspace(0.0, config.light.tau_day, 97)
    if phenotypes is None:
        phenotypes = PHENOTYPE_MULTIPLES * config.w_down
    axes = np.meshgrid(np.asarray(depths, float), np.asarray(times, float), np.asarray(phenotypes, float),
                       indexing="ij")
    return tuple(a.ravel() for a in axes)


def _sample(strategy, device: str, dt: float, env, params, steps, z, w_down) -> tuple:
    """w and top_speed of ``strategy`` at each (step, z, w_down), on ``device``."""
    kernel = _sample_kernel(type(strategy))
    with wp.ScopedDevice(device):
        out_w, out_top = wp.zeros(len(z), dtype=float), wp.zeros(len(z), dtype=float)
        wp.launch(kernel, len(z), inputs=[dt, env, params, wp.array(steps, dtype=int),
                                          wp.array(z.astype(np.float32), dtype=float),
                                          wp.array(w_down.astype(np.float32), dtype=float), out_w, out_top])
        return out_w.numpy().astype(np.float64), out_top.numpy().astype(np.float64)


_kernels: dict = {}


def _sample_kernel(cls: type):
    """The kernel of :func:`_sample` for strategy class ``cls``, in a module of its own (one
    compile a class, found in Warp's kernel cache by the next session)."""
    if cls in _kernels:
        return _kernels[cls]
    velocity, top_speed, Params = cls.velocity, cls.top_speed, cls.Params
    module = f"warp_dvm_top_speed.{cls.__module__}.{cls.__qualname__}".replace(".", "_")
    wp.set_module_options(KERNEL_OPTIONS, module=module)

    @wp.kernel(module=module)
    def sample(dt: float, env: Environment, params: Params, steps: wp.array(dtype=int), z: wp.array(dtype=float),
               w_down: wp.array(dtype=float), w: wp.array(dtype=float), top: wp.array(dtype=float)):
        k = wp.tid()
        day = day_state_at(steps[k], dt, env)
        w[k] = velocity(z[k], w_down[k], light_at(z[k], day, env), params)
        top[k] = top_speed(w_down[k], params)

    _kernels[cls] = sample
    return sample
