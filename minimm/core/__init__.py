"""The core: networks, Adam, random streams, replay, noise, DDPG, the motivation modules, the agent kinds,
the update as a pure function and its compiled wrapper. It reads tensors and configurations, never files.

Importing it registers the landscape's two kinds after the paper's four (their codes 4 and 5), so that any
configuration naming ``rnd`` or ``icm`` finds its class whatever module of the core was imported first.
"""

# isort: off
from minimm.core import rnd  # noqa: F401  (registers "rnd": code 4)
from minimm.core import icm  # noqa: F401  (registers "icm": code 5)
# isort: on
