"""Learned planners: BEV tensors, caches, splits, models, training, checkpoints, the BC and
hybrid planners (``bc_planner``, ``hybrid_planner``: the ``sidewalk.planners`` entry points
``bc`` and ``hybrid``), switching and playback. Above ``server.eval`` and ``server.planners``
(see docs/architecture.md).
"""
