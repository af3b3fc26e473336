"""The core: networks, Adam, random streams, replay, noise, DDPG, the motivation modules, the agent kinds,
the update as a pure function and its compiled wrapper. It reads tensors and configurations, never files.

Importing it registers the landscape's kinds after the paper's four (RND, ICM and SimHash counts: codes 4, 5
and 6), so that any configuration naming ``rnd``, ``icm`` or ``count`` finds its class whatever module of the
core was imported first.
"""

# isort: off
from minimm.core import rnd  # noqa: F401  (registers "rnd": code 4)
from minimm.core import icm  # noqa: F401  (registers "icm": code 5)
from minimm.core import count  # noqa: F401  (registers "count": code 6)
# isort: on
