"""The agents: :mod:`minimm.agent.population`, P agents of any kinds trained as one, and
:mod:`minimm.agent.reference`, one agent in plain PyTorch, the anchor the population is tested against.

The population is assembled from one module per part: :mod:`~minimm.agent.settings` (the core's settings
from the configurations), :mod:`~minimm.agent.weights` (the first weights), :mod:`~minimm.agent.buffers`
(the replay buffers and their streams), :mod:`~minimm.agent.inputs` (what it is given, checked) and
:mod:`~minimm.agent.checkpoint` (one agent's state).
"""
