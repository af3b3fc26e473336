"""Experience replay with a population axis: agent i's transitions live in slice i of each array.

Chapter 5 introduces it.

The buffer is a ring of ``capacity`` transitions per agent. Sampling is uniform, with replacement or
(``replay_sampling="distinct"``, as the authors' code) without, each agent drawing its indices from its own
random stream — and only when it actually updates, so an agent
consumes random numbers exactly as it would alone.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import Tensor

from minimm.core.rng import BlockStream

Batch = dict[str, Tensor]
ArrayLike = np.ndarray | Tensor


def distinct_rows(u: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """Rows drawn without replacement: ``u [A, B]`` uniform numbers in [0, 1) give each of A agents B
    distinct rows of its ``sizes[a]`` (every ordered choice equally likely).

    A partial Fisher-Yates shuffle of the row numbers 0..size-1, run for all agents at once: step j swaps
    position j with position k = j + ⌊u_j · (size - j)⌋ and takes the row now at j. Only the positions
    already swapped are remembered: the row at position x is the one the latest step that swapped x put
    there, else x itself. The first row equals the first row drawn with replacement, ⌊u_0 · size⌋.
    :meth:`minimm.agent.reference.RingBuffer.sample` is the same algorithm for one agent, as a plain loop.

    Raises ValueError where an agent holds fewer rows than B.
    """
    u = np.asarray(u, dtype=np.float64)
    sizes = np.asarray(sizes, dtype=np.int64)
    agents, batch = u.shape
    if np.any(sizes < batch):
        raise ValueError(f"cannot draw {batch} distinct rows from buffers of {sizes.min()} transitions")
    rows = np.empty((agents, batch), dtype=np.int64)
    swapped = np.empty((agents, batch), dtype=np.int64)  # step i swapped position swapped[:, i] ...
    put = np.empty((agents, batch), dtype=np.int64)  # ... and put row put[:, i] there
    every = np.arange(agents)

    def row_at(position: np.ndarray, steps: int) -> np.ndarray:
        if steps == 0:
            return position
        hit = swapped[:, :steps] == position[:, None]
        latest = steps - 1 - np.argmax(hit[:, ::-1], axis=1)
        return np.where(hit.any(axis=1), put[every, latest], position)

    for j in range(batch):
        k = j + (u[:, j] * (sizes - j)).astype(np.int64)
        at_j = row_at(np.full(agents, j, dtype=np.int64), j)
        rows[:, j] = row_at(k, j)
        swapped[:, j], put[:, j] = k, at_j
    return rows


class ReplayBuffer:
    """Transitions ``(s, a, r, s', done)`` for P agents. Introduced in chapter 5.

    ``done`` is the flag that stops bootstrapping in the critic's target: 1 for a terminal state (and, as
    the authors' code did, for a time limit unless truncation is bootstrapped), else 0.
    """

    def __init__(self, population: int, capacity: int, obs_dim: int, action_dim: int, dtype: torch.dtype) -> None:
        if population < 1 or capacity < 1:
            raise ValueError(f"population and capacity must be >= 1, got {population} and {capacity}")
        self.population, self.capacity = population, capacity
        self.obs_dim, self.action_dim = obs_dim, action_dim
        # One array of rows [s, a, r, s', done]: a minibatch is then a single gather.
        widths = {"obs": obs_dim, "action": action_dim, "reward": 1, "next_obs": obs_dim, "done": 1}
        self.columns: dict[str, slice] = {}
        start = 0
        for name, width in widths.items():
            self.columns[name] = slice(start, start + width)
            start += width
        self.data = torch.zeros(population, capacity, start, dtype=dtype)
        self._data_np = self.data.numpy()  # shares memory with data
        self.size = np.zeros(population, dtype=np.int64)
        self.pointer = np.zeros(population, dtype=np.int64)

    def _split(self, rows: Tensor) -> Batch:
        batch = {name: rows[..., cols] for name, cols in self.columns.items()}
        batch["reward"] = batch["reward"].squeeze(-1)
        batch["done"] = batch["done"].squeeze(-1)
        return batch

    def add(
        self,
        indices: np.ndarray,
        obs: ArrayLike,
        action: ArrayLike,
        reward: ArrayLike,
        next_obs: ArrayLike,
        done: ArrayLike,
    ) -> None:
        """Append one transition for each agent in ``indices`` (row k of each argument is agent indices[k]).

        The arguments may be numpy arrays or tensors; they are written through a numpy view of
        :attr:`data` (one fancy assignment, several times cheaper than the same write as a tensor op).
        """
        indices = np.asarray(indices, dtype=np.int64)
        pos = self.pointer[indices]
        parts = [np.asarray(x) for x in (obs, action, reward, next_obs, done)]
        parts[2], parts[4] = parts[2][:, None], parts[4][:, None]
        self._data_np[indices, pos] = np.concatenate(parts, axis=1)
        self.pointer[indices] = (pos + 1) % self.capacity
        self.size[indices] = np.minimum(self.size[indices] + 1, self.capacity)

    def draw_rows(self, batch_size: int, stream: BlockStream, mask: np.ndarray, distinct: bool = False) -> Tensor:
        """Row indices ``[P, batch_size]`` of a minibatch; rows of agents outside ``mask`` are 0 (filler).

        Only agents in ``mask`` draw from ``stream``. With replacement (the default) uniform numbers u give
        the rows ⌊u · size⌋; with ``distinct``, the same numbers give distinct rows (:func:`distinct_rows`),
        as the authors' ``random.sample`` did.
        """
        rows = np.zeros((self.population, batch_size), dtype=np.int64)
        drawing = np.flatnonzero(mask)
        if len(drawing):
            if np.any(self.size[drawing] == 0):
                raise RuntimeError(
                    f"agent(s) {drawing[self.size[drawing] == 0].tolist()} sample from an empty replay buffer"
                )
            u = stream.draw(drawing, batch_size)
            sizes = self.size[drawing]
            rows[drawing] = distinct_rows(u, sizes) if distinct else (u * sizes[:, None]).astype(np.int64)
        return torch.from_numpy(rows)

    def gather(self, data: Tensor, rows: Tensor) -> Batch:
        """The minibatch ``[P, B, …]`` at ``rows`` of ``data`` (this buffer's :attr:`data`, passed in so that
        a compiled update can take it as an input and fuse the gather into its first layers)."""
        picked = torch.gather(data, 1, rows.unsqueeze(-1).expand(-1, -1, data.shape[-1]))
        return self._split(picked)

    def sample(self, batch_size: int, stream: BlockStream, mask: np.ndarray) -> Batch:
        """A minibatch ``[P, batch_size, …]`` for every agent; rows of agents outside ``mask`` are filler.

        Only agents in ``mask`` draw from ``stream`` (:meth:`draw_rows`, then :meth:`gather`).
        """
        return self.gather(self.data, self.draw_rows(batch_size, stream, mask))

    def transitions(self, index: int) -> Batch:
        """All transitions agent ``index`` holds, in storage order (views)."""
        return self._split(self.data[index, : int(self.size[index])])

    def get_state(self, index: int) -> dict[str, Any]:
        """Agent ``index``'s transitions (only the filled part) and ring position."""
        n = int(self.size[index])
        return {"data": self.data[index, :n].clone(), "size": n, "pointer": int(self.pointer[index])}

    def set_state(self, index: int, state: dict[str, Any]) -> None:
        n = int(state["size"])
        if n > self.capacity:
            raise ValueError(f"saved buffer holds {n} transitions but capacity is {self.capacity}")
        data = torch.as_tensor(state["data"])
        if data.shape != (n, self.data.shape[-1]):
            raise ValueError(f"saved buffer has shape {tuple(data.shape)}, expected ({n}, {self.data.shape[-1]})")
        self.data[index, :n] = data
        self.size[index] = n
        self.pointer[index] = int(state["pointer"])
