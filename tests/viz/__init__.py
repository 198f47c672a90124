"""Pictures and marker tests. A package, so module names never clash with the other test
directories."""
