"""From run records to the paper's results: scores, the claims tested, statistics and figures.

No module here imports torch, directly or through another (``tests/test_layers.py`` checks it): ``minimm
table`` and ``minimm plot`` run where only the records are.
"""
