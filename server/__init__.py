"""Sidewalk: social robot navigation benchmarking on SCAND-style ROS1 bags.

Sub-packages: ``data`` (bag ingestion, per-bag arrays, scenarios), ``sim`` (the synthetic
SCAND-format campus generator), ``eval`` (Hausdorff and secondary metrics, compliance
summaries), ``planners`` (the planner interface and built-in planners), ``db`` (SQLModel
tables, engine, Alembic migrations), ``api`` (the FastAPI service), ``cli`` (the ``sidewalk``
command).
"""

__version__ = "0.1.0"
