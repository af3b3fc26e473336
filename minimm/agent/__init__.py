"""The agents: :mod:`minimm.agent.population`, P agents of any kinds trained as one, and
:mod:`minimm.agent.reference`, one agent in plain PyTorch, the anchor the population is tested against.
"""
