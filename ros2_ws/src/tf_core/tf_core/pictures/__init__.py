"""Pictures of TrafficFluid runs (pure matplotlib, no ROS): road snapshots in the spirit of
the paper's Fig. 1-2, GIF animations of a stretch of road, and speed-space-time diagrams.

Sources are a batch run (:func:`source.from_batch`) or a recorded bag
(:func:`source.from_bag`, read with ``tf_metrics.bag_io``, which uses rosbags only).
Command line: ``python -m tf_core.pictures.cli {snapshot,animate,spacetime} ...``.
"""
