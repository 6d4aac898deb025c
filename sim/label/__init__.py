"""Pose labels for real RGB-D frames (``sim-annotate``): our models fitted to a real sensor's
depth, written as a BOP dataset.

One module per step: ``frames`` reads the frames and the rough boxes, ``segment`` cuts each box's
points off the support plane and the background, ``fit`` searches the pose (many-start ICP,
ranked by rendering), ``visibility`` is BOP's visible-surface test, ``bop_dataset`` writes the
files and ``overlay`` the pictures of each fit.
"""
