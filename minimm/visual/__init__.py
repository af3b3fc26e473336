"""The visual analysis tool (paper §IV, Fig. 4): building state sets, their t-SNE projection, and the
animation of a run's snapshots.
"""
