"""Sweeps: the spec and its expansion, running them, and where trials run (executors)."""
