"""Tests of the SUMO baseline (tf_core.baseline). A package, so module names never clash
with the other tiers."""
