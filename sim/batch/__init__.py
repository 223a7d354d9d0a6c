"""Batch runs on Ray (issue #19): many seeded games, scenarios and benchmarks at once, and parameter
tuning with Optuna. `cluster` connects to Ray (a local one by default, a cluster by address).

This is sim code, not robot software: it writes no blackboard table."""
READS: tuple[str, ...] = ()
WRITES: tuple[str, ...] = ()
