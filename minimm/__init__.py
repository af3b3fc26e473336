"""minimm: intrinsic motivation by predictive surprise, rebuilt and tested.

The package follows the paper "Intrinsic Motivation Based on Predictive Surprise Model"
(Pecháč, Chovanec, Farkaš): DDPG agents whose reward is extended by a forward model's
prediction error (eq. 3), a meta-critic's predictive surprise (eq. 5), or the gate of both
(eq. 7). Every agent is trained as a member of a *population*: all arrays carry a leading
axis of P independent agents.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("minimm")
except PackageNotFoundError:  # running from a source tree that was not installed
    __version__ = "0.1.0"
