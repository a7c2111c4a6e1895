"""The REST API (FastAPI): ``server.api.main.create_app()``; one router per resource under
``routes/``, thin handlers over ``services`` and the plain modules in ``server.data``,
``server.eval`` and ``server.planners``. ``sidewalk serve`` runs it."""
