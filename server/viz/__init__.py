"""Review visualisation: the scene payload behind the dashboard's canvas, and viser 3-D views.

- :mod:`server.viz.scene_payload`: one scenario's layers as data (:class:`SceneData`) and as
  the compact JSON the bird's-eye canvas draws (``GET /scenarios/{id}/scene``);
- :mod:`server.viz.layers`: the layers that cost a planner's worth of work (detected people,
  move_base's costmap), computed on demand and cached on disk;
- :mod:`server.viz.scene3d`: pure functions that draw a :class:`SceneData` into a viser scene;
- :mod:`server.viz.export`: a long-lived loopback viser server that turns scenes into
  self-contained HTML pages, cached on disk;
- :mod:`server.viz.live3d`: the interactive viser server (``sidewalk view3d``).

viser is imported only where a 3-D view is made, never by the payload.
"""
