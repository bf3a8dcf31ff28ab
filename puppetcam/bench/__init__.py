"""Benchmarks: each prints a table and writes JSON (speed and accuracy targets live here, not in tests)."""
