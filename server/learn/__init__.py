"""Learned planners: BEV tensors, caches, splits, models, training, checkpoints, switching
and playback.
"""
