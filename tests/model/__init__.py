"""Pure-model tests of tf_core (no ROS). A package, so module names never clash with
tests/nodes or tests/e2e."""
