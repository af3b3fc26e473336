"""The core: networks, Adam, random streams, replay, noise, DDPG, the motivation modules, the agent kinds,
the update as a pure function and its compiled wrapper. It reads tensors and configurations, never files.
"""
