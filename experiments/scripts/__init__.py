"""Benchmark and check scripts (python -m experiments.scripts.NAME), built on the same store, pool and harness."""
