"""The paper's layer: its facts (:mod:`minimm.paper.facts`) and its formulas (:mod:`minimm.paper.formulas`).

Nothing here imports the rest of minimm; the facts import nothing but the standard library, so a torch-free
layer (the analysis, a tabular toy world) can read them.
"""
