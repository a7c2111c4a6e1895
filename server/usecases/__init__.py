"""What a user does, one function each, shared by every interface.

The CLI (``server.cli``, ``server.demo``), the REST API (``server.api.routes``) and the job
queue (``server.jobs``) call these functions and only parse input and format output around
them. A use case takes plain values (ids, names, paths, parameter mappings), returns plain
data (dicts in the documented JSON contracts, or small dataclasses), and refuses bad input
with a :mod:`server.usecases.errors` class, never an interface's exception.

Modules: ``database`` (open and migrate), ``datasets`` (datasets and bags), ``scenarios``
(list, filter, serialise, load), ``ingest`` (bags into a dataset), ``planning`` (planners,
plan and score one scenario, bird's-eye view), ``evaluation`` (batch evaluation, scoring a
path planned elsewhere, summaries), ``reports`` (report files, CDF, compliance, exports),
``training`` (train, checkpoints), ``playback`` (closed-loop switching over a bag),
``annotations``, ``tokens``, ``jsonable`` (JSON-safe numbers).
"""
