"""A population's first weights, each agent's drawn from its own init stream as it would be drawn alone
(appendix E)."""

from __future__ import annotations

import copy
from typing import Sequence

import numpy as np
import torch

from minimm.core.networks import MLPSpec, Params, init_mlp


def initial_networks(
    specs: dict[str, MLPSpec],
    generators: Sequence[dict[str, np.random.Generator]],
    draw_orders: Sequence[tuple[list[str], list[str]]],
    dtype: torch.dtype,
) -> dict[str, Params]:
    """Every network of the population, ``[P, …]``, with the DDPG targets as copies of the actor and critic.

    Agent i draws from its init stream ``generators[i]["init"]`` the actor and critic first, whatever its
    kind (agents of every kind with one seed start from the same actor and critic), then its own kind's
    modules (``draw_orders[i][0]``, :meth:`~minimm.core.motivations.PopulationMotivation.draw_orders`): it
    starts as it would alone. The networks of the population's other kinds' modules (``draw_orders[i][1]``),
    which it never reads, come from a copy of the stream, which goes on as it would alone.
    """
    rows: dict[str, list[Params]] = {name: [] for name in specs}
    for g, (own, foreign) in zip(generators, draw_orders):
        for name in ("actor", "critic", *own):
            rows[name].append(init_mlp(specs[name], [g["init"]], dtype))
        spare = copy.deepcopy(g["init"])
        for name in foreign:
            rows[name].append(init_mlp(specs[name], [spare], dtype))
    init = {name: torch.cat(r) for name, r in rows.items()}
    return {
        "actor": init["actor"],
        "critic": init["critic"],
        "actor_target": init["actor"].clone(),
        "critic_target": init["critic"].clone(),
        **{name: init[name] for name in specs if name not in ("actor", "critic")},
    }
