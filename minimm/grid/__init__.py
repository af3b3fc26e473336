"""A replication's grid: its runs dealt into populations as pure functions of what is on disk
(:mod:`minimm.grid.plan`), trained by local workers or on Ray, its progress and its ``experiment.json``.
"""
