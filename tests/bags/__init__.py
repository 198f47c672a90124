"""Bag tests: writing, reading, replay, export and the recorder node. A package, so module
names never clash with the other test directories."""
