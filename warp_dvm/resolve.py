"""A config with its plug-ins resolved, once: what the engine consumes.

:meth:`warp_dvm.config.Config.validate` checks every value that a config alone decides; this
module finds the strategy, the pair force and the flow it names, checks their parameter
sections, and then the bounds that need them: a box wide enough for the force's cutoff and the
Verlet skin, a time step small enough for the fastest swimmer and for the flow, and swimmers not
too dense to place. :func:`resolve` does all of it in one pass and returns a :class:`Resolved`,
which :func:`warp_dvm.parameters.build_parameters` turns into kernel parameters.

Apart from the config because the plug-ins sit above it: the schema is plain data, at the ground
floor, and only this module reaches up from it into the plug-ins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .flows import ResolvedFlow, resolved_flow
from .forces import PairForce, resolve_force
from .plugins import plugin_section
from .rules import MAX_DISPLACEMENT_STEP, MAX_ROTATIONAL_STEP, SIGMA, ConfigError
from .species import species_configs
from .strategies import Strategy, resolve_strategy
from .warp_settings import configure_warp


@dataclass(frozen=True)
class Resolved:
    """A checked config and the plug-ins it names: each with its checked parameter section and
    its device parameters; ``species`` the species' own, in order (empty for one species)."""

    config: object  # config.Config, validated
    strategy: Strategy
    strategy_section: object
    strategy_params: object  # the strategy's device parameters (its Params struct)
    force: PairForce
    force_section: object
    force_params: object
    cutoff: float  # the pair force's cutoff at unit diameter [sigma]
    flow: ResolvedFlow | None  # None in still water
    species: tuple = ()

    @property
    def classes(self) -> tuple:
        """The resolved config of each species, in order; this one alone for one species."""
        return self.species or (self,)

    @property
    def interacting(self) -> bool:
        """Whether the swimmers feel the pair force: it is on and not null (WCA at epsilon 0)."""
        return self.config.interaction.enabled and not self.force.vanishes(self.force_section)

    def top_speed(self, w_down: float) -> float:
        """Fastest a swimmer of phenotype w_down swims: u0 plus its strategy's top speed (for Eq. 3
        max(1.5 w_down, w_up + w_down / 2)), as the strategy defines it."""
        if not self.config.strategy.enabled:
            return self.config.motility.u0
        return self.config.motility.u0 + self.strategy.host_top_speed(w_down, self.strategy_params)


def resolve(config) -> Resolved:
    """Check ``config`` (:meth:`~warp_dvm.config.Config.validate`), resolve its plug-ins and check
    the bounds that need them; one-line :class:`~warp_dvm.rules.ConfigError` s name the key."""
    config.validate()
    resolved = _plugins(config)
    _check_box(config, resolved.cutoff)
    _check_time_step(config, resolved)
    if not config.swarm.species:
        _check_density(config, resolved.interacting)
        return resolved
    species = []
    for k, own in enumerate(species_configs(config)):
        try:
            one = _plugins(own)
            _check_time_step(own, one)
        except ConfigError as err:
            raise ConfigError(f"swarm.species[{k}].{err.key}", err.message) from None
        species.append(one)
    _check_species_density(config, species, resolved.interacting)
    return Resolved(**{**resolved.__dict__, "species": tuple(species)})


def _plugins(config) -> Resolved:
    """The strategy, the pair force and the flow ``config`` names, their sections checked."""
    configure_warp()  # the plug-ins' host evaluations start Warp
    strategy = resolve_strategy(config.strategy.kind)
    strategy_section = plugin_section(strategy, config.strategy.params, "strategy.params")
    force = resolve_force(config.interaction.kind)
    force_section = plugin_section(force, config.interaction.params, "interaction.params")
    return Resolved(config, strategy, strategy_section, strategy.device_params(config, strategy_section),
                    force, force_section, force.device_params(config, force_section),
                    float(force.cutoff(force_section)), resolved_flow(config))


def _check_box(config, cutoff: float) -> None:
    """The box's sides hold the largest pair's cutoff and the skin twice (the minimum image)."""
    largest = cutoff * max((sp.diameter for sp in config.swarm.species), default=1.0)
    reach = 2.0 * (largest + config.performance.skin)
    for key in ("lx", "ly"):
        value = getattr(config.domain, key)
        if value < reach:
            raise ConfigError(f"domain.{key}", f"must be at least 2 (cutoff + skin) = {reach:.3g} sigma, got {value}")


def _check_time_step(config, resolved: Resolved) -> None:
    """The fastest swimmer moves well within the stiff force's range in one step, and the flow
    too (:func:`_check_flow`)."""
    speed = resolved.top_speed(config.w_down)
    if speed * config.run.dt > MAX_DISPLACEMENT_STEP:
        raise ConfigError("run.dt", f"too large for stability: a swimmer moves up to "
                                    f"{speed * config.run.dt:.3g} sigma per step (> {MAX_DISPLACEMENT_STEP})")
    if resolved.flow is not None:
        _check_flow(config, resolved.flow, speed, resolved.cutoff)


def _check_flow(config, flow: ResolvedFlow, speed: float, cutoff: float) -> None:
    """The time step in a flow: neighbours drift apart by up to |grad u| cutoff dt a step, which
    adds to the swimming displacement that the stiff pair force must resolve; the whole drift
    u dt must stay well within the fault distance (sigma); and the flow turns a swimmer by up to
    |grad u| dt a step, which must stay a small rotation like the noise's."""
    b, dt, kind = flow.bounds, config.run.dt, config.flow.kind
    relative = (speed + b.max_gradient * cutoff) * dt
    if relative > MAX_DISPLACEMENT_STEP:
        raise ConfigError("run.dt", f"too large for stability in flow.kind={kind}: neighbours move up to "
                                    f"{relative:.3g} sigma apart per step (> {MAX_DISPLACEMENT_STEP})")
    if (speed + b.max_speed) * dt > 0.5 * SIGMA:
        raise ConfigError("run.dt", f"too large for flow.kind={kind}: a swimmer is carried up to "
                                    f"{(speed + b.max_speed) * dt:.3g} sigma per step (> {0.5 * SIGMA})")
    if b.max_gradient * dt > MAX_ROTATIONAL_STEP:
        raise ConfigError("run.dt", f"too large for flow.kind={kind}: the flow turns a swimmer by up to "
                                    f"{b.max_gradient * dt:.3g} rad per step (> {MAX_ROTATIONAL_STEP})")


def _check_density(config, interacting: bool) -> None:
    """Hard cores must fit where they start: N over the initial layer's volume stays below 1 per
    sigma^3 (random close packing of unit spheres holds about 1.2)."""
    s, d = config.swarm, config.domain
    if not interacting:
        return
    spread = math.sqrt(2 * math.pi) * s.layer_width * config.strategy.h if s.initial == "layer" else d.lz
    density = s.n / (d.lx * d.ly * max(spread, SIGMA))
    if density > 1.0:
        raise ConfigError("swarm.n", f"{s.n} swimmers are too dense to place: {density:.2f} "
                                     f"per sigma^3 at the start (enlarge domain.lx, domain.ly)")


def _check_species_density(config, species: list, interacting: bool) -> None:
    """The species' initial layers, each Normal(H_s, width_s H_s) or uniform over the column,
    must leave room to place every swimmer: where species k's layer lies, the species whose
    layers overlap it hold sum_s n_s sigma_s^3 / (lx ly spread_s) of volume per sigma^3, which
    must stay below 1 (:func:`_check_density` is this one with sigma = 1)."""
    if not interacting:
        return
    d, layers = config.domain, []
    for one, sp in zip(species, config.swarm.species):
        own = one.config
        if own.swarm.initial == "layer":
            spread, centre = math.sqrt(2 * math.pi) * own.swarm.layer_width * own.strategy.h, own.strategy.h
        else:
            spread, centre = d.lz, d.lz / 2
        layers.append((centre, max(spread, SIGMA), sp.n * sp.diameter**3))
    for k, (centre, spread, _) in enumerate(layers):
        density = sum(volume / (d.lx * d.ly * s) for c, s, volume in layers if abs(c - centre) < (s + spread) / 2)
        if density > 1.0:
            raise ConfigError("swarm.n", f"the species are too dense to place: {density:.2f} sigma^3 of swimmers "
                                         f"per sigma^3 at the start in the layer of "
                                         f"{config.swarm.species[k].name!r} (enlarge domain.lx, domain.ly)")
