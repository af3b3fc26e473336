"""A population's first weights, each agent's drawn from its own init stream as it would be drawn alone
(appendix E)."""

from __future__ import annotations

import copy
from typing import Sequence

import numpy as np
import torch

from minimm.core.motivations import TableSpec
from minimm.core.networks import MLPSpec, Params, init_mlp


def initial_networks(
    specs: dict[str, MLPSpec],
    generators: Sequence[dict[str, np.random.Generator]],
    draw_orders: Sequence[tuple[list[str], list[str]]],
    dtype: torch.dtype,
    tables: dict[str, TableSpec] | None = None,
) -> dict[str, Params]:
    """Every network of the population, ``[P, …]``, with the DDPG targets as copies of the actor and critic.

    Agent i draws from its init stream ``generators[i]["init"]`` the actor and critic first, whatever its
    kind (agents of every kind with one seed start from the same actor and critic), then its own kind's
    modules (``draw_orders[i][0]``, :meth:`~minimm.core.motivations.PopulationMotivation.draw_orders`): it
    starts as it would alone. The networks of the population's other kinds' modules (``draw_orders[i][1]``),
    which it never reads, come from a copy of the stream, which goes on as it would alone. A kind's
    ``tables`` (state that is no network, :class:`~minimm.core.motivations.TableSpec`) are drawn the same way.
    """
    tables = tables or {}
    rows: dict[str, list[Params]] = {name: [] for name in (*specs, *tables)}

    def draw(name: str, rng: np.random.Generator) -> Params:
        spec = tables.get(name)
        return init_mlp(specs[name], [rng], dtype) if spec is None else spec.init([rng], dtype)

    for g, (own, foreign) in zip(generators, draw_orders):
        for name in ("actor", "critic", *own):
            rows[name].append(draw(name, g["init"]))
        spare = copy.deepcopy(g["init"])
        for name in foreign:
            rows[name].append(draw(name, spare))
    init = {name: torch.cat(r) for name, r in rows.items()}
    return {
        "actor": init["actor"],
        "critic": init["critic"],
        "actor_target": init["actor"].clone(),
        "critic_target": init["critic"].clone(),
        **{name: init[name] for name in (*specs, *tables) if name not in ("actor", "critic")},
    }
