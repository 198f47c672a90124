"""Pictures of TrafficFluid runs (pure matplotlib, no ROS): road snapshots in the spirit of
the paper's Fig. 1-2, GIF animations of a stretch of road, and speed-space-time diagrams.

Sources are a batch run (:func:`source.from_batch`) or, from the ROS side, a recorded bag
(``tf_metrics.pictures_bag.from_bag``). Command line: ``python -m tf_core.pictures.cli
{snapshot,animate,spacetime} ...`` (``python -m tf_metrics.pictures_bag`` for bags too).
"""
