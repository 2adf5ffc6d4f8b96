"""Baselines of the paper's comparison: constant-velocity model and 1D-CNN + GRU."""
