"""A flow evaluated on the host's CPU, for figures and records: samples at points, and its
horizontally averaged depth profile (|omega| and u), by the same device function as the step's."""


import numpy as np
import warp as wp

from ..warp_settings import KERNEL_OPTIONS

_samplers: dict = {}


def _sampler(flow):
    """A kernel that evaluates ``flow.sample`` at points (one module per flow class)."""
    cls = type(flow)
    if cls not in _samplers:
        module = f"warp_dvm_flow_sampler.{cls.__module__}.{cls.__qualname__}".replace(".", "_")
        wp.set_module_options(KERNEL_OPTIONS, module=module)
        sample, params_type = flow.sample, flow.Params

        @wp.kernel(module=module)
        def sample_points(fl: params_type, t: float, points: wp.array(dtype=wp.vec3),
                          velocity: wp.array(dtype=wp.vec3), vorticity: wp.array(dtype=wp.vec3),
                          strain_rate: wp.array(dtype=wp.mat33)):
            k = wp.tid()
            here = sample(points[k], t, fl)
            velocity[k] = here.velocity
            vorticity[k] = here.vorticity
            strain_rate[k] = here.strain_rate

        _samplers[cls] = sample_points
    return _samplers[cls]


def sample_flow(config, points, t: float = 0.0):
    """The flow of ``config`` at ``points`` (k, 3) and time t on the CPU: ``velocity``,
    ``vorticity`` (k, 3) and ``strain_rate`` (k, 3, 3); None in still water."""
    from ..warp_settings import configure_warp
    from . import resolved_flow

    configure_warp()
    resolved = resolved_flow(config)
    if resolved is None:
        return None
    k = len(points)
    with wp.ScopedDevice("cpu"):
        params = resolved.device_params(config)
        out = {"velocity": wp.zeros(k, dtype=wp.vec3), "vorticity": wp.zeros(k, dtype=wp.vec3),
               "strain_rate": wp.zeros(k, dtype=wp.mat33)}
        wp.launch(_sampler(resolved.flow), k, inputs=[params, float(t), wp.array(np.asarray(points, np.float32),
                                                                                  dtype=wp.vec3), *out.values()])
        return {name: a.numpy().astype(np.float64) for name, a in out.items()}


def depth_profile(config, z, t: float = 0.0, across: int = 8):
    """The flow's horizontal means at depths ``z`` over an ``across`` x ``across`` grid of the box:
    ``vorticity`` |omega| (the shear of a current sheared in depth) and ``velocity`` (z, 3)."""
    z = np.asarray(z, np.float64)
    d = config.domain
    x, y = np.meshgrid((np.arange(across) + 0.5) * d.lx / across, (np.arange(across) + 0.5) * d.ly / across)
    points = np.stack([np.repeat(x.ravel()[None], len(z), 0), np.repeat(y.ravel()[None], len(z), 0),
                       np.repeat(z[:, None], x.size, 1)], -1).reshape(-1, 3)
    sample = sample_flow(config, points, t)
    if sample is None:
        return None
    shape = (len(z), x.size)
    return {"vorticity": np.linalg.norm(sample["vorticity"], axis=1).reshape(shape).mean(1),
            "velocity": sample["velocity"].reshape(*shape, 3).mean(1)}
