"""The REST API (FastAPI): one router per resource, thin handlers over the plain modules in
``server.data``, ``server.eval`` and ``server.planners``. Arrives with the API issue; until
then the ``sidewalk`` CLI is the interface."""
