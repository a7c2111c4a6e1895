"""The REST API (FastAPI): ``server.api.main.create_app()``; one router per resource under
``routes/``, thin handlers that parse the request, call a use case (``server.usecases``, or
the job queue ``server.jobs``) and shape the response. ``sidewalk serve`` runs it
(``server.api.serve``)."""
