"""The checks of a config's values: :meth:`warp_dvm.config.Config.validate` runs :func:`validate`.

Each key is checked for its type's range (finite, positive, one of its choices), and the keys
together for what the model can run: a box wide enough for the pair force's cutoff and the
Verlet skin, a time step small enough for the rotational noise, the stiff pair force and the
flow, a niche inside the column, swimmers not too dense to place. The first bad key raises a
:class:`~warp_dvm.config.ConfigError` whose one line starts with that key.

The checks are apart from the schema (:mod:`warp_dvm.config_sections`) because they reach
across its sections and into the plug-ins (a strategy's top speed, a force's cutoff, a flow's
bounds), where the schema is plain data.
"""

from __future__ import annotations

import math

from .config import MAX_DISPLACEMENT_STEP, MAX_ROTATIONAL_STEP, SIGMA, Config, ConfigError
from .config_sections import BRANCH_RULES, EXITS, FORMS, I_STAR_REFERENCES, PROFILES, SURFACE_RULES, TARGET_RULES


def validate(config: Config) -> Config:
    """Check every value; raise :class:`ConfigError` naming the first bad key."""
    s, d, m, li, st, it, r, o, a, pf = (
        config.swarm, config.domain, config.motility, config.light, config.strategy,
        config.interaction, config.run, config.output, config.analysis, config.performance,
    )
    _positive("swarm.n", s.n)
    _choice("swarm.phenotype", s.phenotype, ("poisson", "none"))
    _positive("swarm.phenotype_quantum", s.phenotype_quantum)
    _choice("swarm.initial", s.initial, ("layer", "uniform"))
    _positive("swarm.layer_width", s.layer_width)
    from .plugins import resolved_plugins

    plugins = resolved_plugins(config)  # the strategy and force named, their parameter sections checked
    cutoff = plugins.cutoff * max((sp.diameter for sp in s.species), default=1.0)  # the largest pair's
    for key, value in (("domain.lx", d.lx), ("domain.ly", d.ly)):
        _finite(key, value)
        if value < 2.0 * (cutoff + pf.skin):
            raise ConfigError(key, f"must be at least 2 (cutoff + skin) = "
                                   f"{2 * (cutoff + pf.skin):.3g} sigma, got {value}")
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
    _positive("strategy.l", st.l)
    _finite("strategy.r", st.r)
    _choice("strategy.form", st.form, FORMS)
    _choice("strategy.target", st.target, TARGET_RULES)
    _choice("strategy.branch", st.branch, BRANCH_RULES)
    _choice("strategy.surface", st.surface, SURFACE_RULES)
    _non_negative("interaction.epsilon", it.epsilon)
    _positive("interaction.gamma_t", it.gamma_t)
    _positive("run.dt", r.dt)
    rot = 2.0 * config.rotational_diffusion * r.dt
    if rot > MAX_ROTATIONAL_STEP:
        raise ConfigError("run.dt", f"too large for stability: 2 D_R dt = {rot:.3g} > "
                                    f"{MAX_ROTATIONAL_STEP} (D_R = {config.rotational_diffusion:.3g}); "
                                    f"use run.dt <= {MAX_ROTATIONAL_STEP / (2 * config.rotational_diffusion):.3g}")
    speed = config.top_speed(config.w_down)
    if speed * r.dt > MAX_DISPLACEMENT_STEP:
        raise ConfigError("run.dt", f"too large for stability: a swimmer moves up to "
                                    f"{speed * r.dt:.3g} sigma per step (> {MAX_DISPLACEMENT_STEP})")
    _validate_flow(config, speed, plugins.cutoff)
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
        from .species import validate_species

        validate_species(config)
    _non_negative("output.checkpoint_every", o.checkpoint_every)
    _non_negative("output.checkpoint_minutes", o.checkpoint_minutes)
    if o.checkpoint_every and o.checkpoint_every % o.every:
        raise ConfigError("output.checkpoint_every", f"must be a multiple of output.every = {o.every}")
    _non_negative("output.snapshots_every", o.snapshots_every)
    from .config_sections import DEPTH_AXES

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
    if it.enabled and it.epsilon > 0 and not s.species:  # (species: species.validate_species)
        layer = s.initial == "layer"
        spread = math.sqrt(2 * math.pi) * s.layer_width * st.h if layer else d.lz
        density = s.n / (d.lx * d.ly * max(spread, SIGMA))
        if density > 1.0:  # beyond random close packing of unit spheres (~1.2 per sigma^3)
            raise ConfigError("swarm.n", f"{s.n} swimmers are too dense to place: {density:.2f} "
                                         f"per sigma^3 at the start (enlarge domain.lx, domain.ly)")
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


def _validate_flow(config: Config, speed: float, cutoff: float) -> None:
    """The flow named and its parameters (one-line errors under ``flow.``), and the time step
    in it: neighbours drift apart by up to |grad u| cutoff dt a step, which adds to the swimming
    displacement that the stiff pair force must resolve; the whole drift u dt must stay well
    within the fault distance (sigma); and the flow turns a swimmer by up to |grad u| dt a step,
    which must stay a small rotation like the noise's."""
    from .flows import resolved_flow

    flow = resolved_flow(config)
    if flow is None:
        return
    b, dt = flow.bounds, config.run.dt
    relative = (speed + b.max_gradient * cutoff) * dt
    if relative > MAX_DISPLACEMENT_STEP:
        raise ConfigError("run.dt", f"too large for stability in flow.kind={config.flow.kind}: neighbours move up to "
                                    f"{relative:.3g} sigma apart per step (> {MAX_DISPLACEMENT_STEP})")
    if (speed + b.max_speed) * dt > 0.5 * SIGMA:
        raise ConfigError("run.dt", f"too large for flow.kind={config.flow.kind}: a swimmer is carried up to "
                                    f"{(speed + b.max_speed) * dt:.3g} sigma per step (> {0.5 * SIGMA})")
    if b.max_gradient * dt > MAX_ROTATIONAL_STEP:
        raise ConfigError("run.dt", f"too large for flow.kind={config.flow.kind}: the flow turns a swimmer by up to "
                                    f"{b.max_gradient * dt:.3g} rad per step (> {MAX_ROTATIONAL_STEP})")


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
