"""Bag ingestion and scenarios: topic maps (``topic_map``), PointCloud2 decoding
(``pointcloud``), frames and transforms (``frames``, ``tf_tree``), the per-bag array store
(``bag_arrays``), sidecar labels (``sidecar``), ingestion (``ingest``) and the paper's
scenario definition (``scenarios``)."""
