"""One process's training: run records (:mod:`minimm.run.records`, no torch), the store and its checkpoints,
the trainer, its hooks, and the state sets and snapshots of the visual analysis tool.
"""
