"""From a population's configurations to the core's own settings objects (the core reads no
:class:`~minimm.config.Config`): which configurations may share a population, the modules' settings, the
update's settings with every learning rate, and the exploration noise. Introduced in appendix E.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np

from minimm.config import PER_AGENT_FIELDS, Config, differences
from minimm.core.ddpg import DDPGSettings
from minimm.core.motivations import MotivationSettings, PopulationMotivation
from minimm.core.networks import MLPSpec
from minimm.core.noise import GaussianNoise, Noise, OrnsteinUhlenbeckNoise
from minimm.core.update import UpdateSettings


def check_population(configs: Sequence[Config]) -> Config:
    """Check that the configurations can share one population (they may differ only in the fields of
    :data:`~minimm.config.PER_AGENT_FIELDS`: agent, seed, episodes and learning rates) and return the first.
    Introduced in appendix E.
    """
    if not configs:
        raise ValueError("a population needs at least one configuration")
    first = configs[0]
    for i, c in enumerate(configs[1:], start=1):
        diff = differences(first, c, ignore=PER_AGENT_FIELDS)
        if diff:
            raise ValueError(f"configurations 0 and {i} cannot share a population; they differ in {diff}")
    return first


def motivation_settings(configs: Sequence[Config]) -> MotivationSettings:
    """The :class:`~minimm.core.motivations.MotivationSettings` of a population: each of its fields from the
    configuration's setting of the same name (shared by the population's configurations,
    :func:`check_population`)."""
    return MotivationSettings(**{f.name: getattr(configs[0], f.name) for f in dataclasses.fields(MotivationSettings)})


def update_settings(
    configs: Sequence[Config],
    specs: dict[str, MLPSpec],
    motivation: PopulationMotivation,
    modules: dict[str, tuple[MLPSpec, str | None]],
) -> UpdateSettings:
    """The update's settings, for the networks ``specs`` and the modules' networks ``modules``
    (:meth:`~minimm.core.motivations.PopulationMotivation.networks`). Each learning rate, one per agent, has
    one holder: DDPG's settings the actor's and critic's, the update's settings those of the modules'
    optimised networks (each names its configuration field; a network with none is never trained)."""
    c = configs[0]
    ddpg = DDPGSettings(
        gamma=c.gamma,
        tau=c.tau,
        lr_actor=tuple(x.lr_actor for x in configs),
        lr_critic=tuple(x.lr_critic for x in configs),
    )
    rates = {n: tuple(getattr(x, f) for x in configs) for n, (_, f) in modules.items() if f is not None}
    return UpdateSettings(specs=specs, ddpg=ddpg, motivation=motivation, module_rates=rates)


def exploration_noise(config: Config, generators: Sequence[np.random.Generator], action_dim: int) -> Noise:
    """The population's exploration noise (chapter 5), each agent's drawn from its generator ``generators[i]``:
    Ornstein-Uhlenbeck (``noise="ou"``) or Gaussian."""
    c = config
    if c.noise == "ou":
        return OrnsteinUhlenbeckNoise(generators, action_dim, c.noise_mu, c.noise_sigma, c.noise_theta, c.noise_dt)
    return GaussianNoise(generators, action_dim, c.noise_sigma)
