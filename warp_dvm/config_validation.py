"""The checks of a config's values that the config alone decides:
:meth:`warp_dvm.config.Config.validate` runs :func:`validate`.

Each key is checked for its type's range (finite, positive, one of its choices), and the keys
together for what the model can run: a time step small enough for the rotational noise, a niche
inside the column, outputs that fit the run. The first bad key raises a
:class:`~warp_dvm.rules.ConfigError` whose one line starts with that key. The checks that need
the plug-ins (a strategy's top speed, a force's cutoff, a flow's bounds) are
:func:`warp_dvm.resolve.resolve`'s.

The checks are apart from the schema (:mod:`warp_dvm.config_sections`) because they reach across
its sections, where the schema is each key alone.
"""

from __future__ import annotations

import math

from .rules import (
    DEPTH_AXES,
    EXITS,
    I_STAR_REFERENCES,
    MAX_ROTATIONAL_STEP,
    PROFILES,
    TARGET_RULES,
    ConfigError,
)
from .species import validate_species


def validate(config):
    """Check every value of the :class:`~warp_dvm.config.Config` ``config``; raise
    :class:`ConfigError` naming the first bad key. Returns ``config``."""
    s, d, m, li, st, it, r, o, a, pf = (
        config.swarm, config.domain, config.motility, config.light, config.strategy,
        config.interaction, config.run, config.output, config.analysis, config.performance,
    )
    _positive("swarm.n", s.n)
    _choice("swarm.phenotype", s.phenotype, ("poisson", "none"))
    _positive("swarm.phenotype_quantum", s.phenotype_quantum)
    _choice("swarm.initial", s.initial, ("layer", "uniform"))
    _positive("swarm.layer_width", s.layer_width)
    _finite("domain.lx", d.lx)
    _finite("domain.ly", d.ly)
    _positive("domain.lz", d.lz)
    _positive("motility.u0", m.u0)
    _positive("motility.pe", m.pe)
    _non_negative("motility.w", m.w)
    if m.w_up is not None:
        _positive("motility.w_up", m.w_up)
    if m.tau_g is not None:
        _positive("motility.tau_g", m.tau_g)
    _non_negative("motility.d_t", m.d_t)
    _finite("motility.shape_factor", m.shape_factor)
    if not -1.0 <= m.shape_factor <= 1.0:
        raise ConfigError("motility.shape_factor", f"must lie in [-1, 1] (a spheroid's (a^2 - 1) / (a^2 + 1)), "
                                                   f"got {m.shape_factor}")
    _positive("light.tau_day", li.tau_day)
    _positive("light.i_star", li.i_star)
    _choice("light.i_star_relative_to", li.i_star_relative_to, I_STAR_REFERENCES)
    if li.k_d is not None:
        _positive("light.k_d", li.k_d)
    _finite("light.phase", li.phase)
    _positive("light.i0", li.i0)
    _positive("light.tau0", li.tau0)
    _positive("light.b", li.b)
    _non_negative("strategy.h", st.h)
    if st.h > d.lz:
        raise ConfigError("strategy.h", f"the niche H = {st.h} lies below the bottom lz = {d.lz}")
    _choice("strategy.target", st.target, TARGET_RULES)
    _positive("interaction.gamma_t", it.gamma_t)
    _positive("run.dt", r.dt)
    rot = 2.0 * config.rotational_diffusion * r.dt
    if rot > MAX_ROTATIONAL_STEP:
        raise ConfigError("run.dt", f"too large for stability: 2 D_R dt = {rot:.3g} > "
                                    f"{MAX_ROTATIONAL_STEP} (D_R = {config.rotational_diffusion:.3g}); "
                                    f"use run.dt <= {MAX_ROTATIONAL_STEP / (2 * config.rotational_diffusion):.3g}")
    if r.steps is not None:
        _non_negative("run.steps", r.steps)
    _positive("run.days", r.days)
    if not 0 <= r.seed < 2**32:
        raise ConfigError("run.seed", f"must lie in [0, 2^32), got {r.seed}")
    if not (r.device in ("auto", "cpu", "cuda") or _is_cuda_ordinal(r.device)):
        raise ConfigError("run.device", f"unknown device {r.device!r}: use auto, cpu, cuda or cuda:K")
    _choice("run.scale", r.scale, ("auto", "paper", "small"))
    _positive("run.lock_stale_minutes", r.lock_stale_minutes)
    _positive("output.every", o.every)
    _positive("output.bins", o.bins)
    _non_negative("output.tracks", o.tracks)
    if o.tracks > s.n:
        raise ConfigError("output.tracks", f"cannot track {o.tracks} of {s.n} swimmers")
    if s.species:
        validate_species(config)
    _non_negative("output.checkpoint_every", o.checkpoint_every)
    _non_negative("output.checkpoint_minutes", o.checkpoint_minutes)
    if o.checkpoint_every and o.checkpoint_every % o.every:
        raise ConfigError("output.checkpoint_every", f"must be a multiple of output.every = {o.every}")
    _non_negative("output.snapshots_every", o.snapshots_every)
    _choice("output.depth_axis", o.depth_axis, DEPTH_AXES)
    for key, value in (("output.sigma_m", o.sigma_m), ("output.tau_g_s", o.tau_g_s)):
        if value is not None:
            _positive(key, value)
    if (o.sigma_m is None) != (o.tau_g_s is None):  # a Dataset in metres and tau_G is in no one's units
        given, missing = ("output.sigma_m", "output.tau_g_s") if o.tau_g_s is None else ("output.tau_g_s",
                                                                                         "output.sigma_m")
        raise ConfigError(missing, f"must be given with {given}: lengths in metres go with times in seconds")
    for key, value in (("analysis.window_start", a.window_start), ("analysis.window_end", a.window_end)):
        if value is not None:
            _non_negative(key, value)
    _choice("analysis.profile", a.profile, PROFILES)
    _choice("analysis.exits", a.exits, EXITS)
    if a.window_start is not None and a.window_end is not None and a.window_end <= a.window_start:
        raise ConfigError("analysis.window_end", "must be later than analysis.window_start")
    run_days = config.n_steps * r.dt / li.tau_day
    if a.window_start is not None and a.window_start > run_days:
        raise ConfigError("analysis.window_start", f"starts after the end of the run ({run_days:.3g} days)")
    for key in ("surface_mu", "deep_mu", "sinking_mu", "niche_tolerance"):
        _positive(f"analysis.{key}", getattr(a, key))
    _finite("analysis.thin_layer_alpha", a.thin_layer_alpha)
    _finite("analysis.flat_alpha", a.flat_alpha)
    _non_negative("performance.skin", pf.skin)
    _positive("performance.neighbours", pf.neighbours)
    _non_negative("performance.sort_every", pf.sort_every)
    for key in ("budget_cap", "budget_split"):
        if not getattr(pf, key) >= 1.0 or not math.isfinite(getattr(pf, key)):
            raise ConfigError(f"performance.{key}", f"must be >= 1, got {getattr(pf, key)}")
    _non_negative("performance.graph_steps", pf.graph_steps)
    _positive("performance.frames_on_device", pf.frames_on_device)
    if config.n_steps >= 2**31 - 1:
        raise ConfigError("run.steps", f"{config.n_steps} steps exceed the 32-bit step counter")
    return config


def _is_cuda_ordinal(device: str) -> bool:
    head, _, tail = device.partition(":")
    return head == "cuda" and tail.isdigit()


def _finite(key: str, value: float) -> None:
    if not math.isfinite(value):
        raise ConfigError(key, f"must be finite, got {value}")


def _positive(key: str, value: float) -> None:
    _finite(key, value)
    if value <= 0:
        raise ConfigError(key, f"must be > 0, got {value}")


def _non_negative(key: str, value: float) -> None:
    _finite(key, value)
    if value < 0:
        raise ConfigError(key, f"must be >= 0, got {value}")


def _choice(key: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ConfigError(key, f"must be one of {', '.join(allowed)}, got {value!r}")
