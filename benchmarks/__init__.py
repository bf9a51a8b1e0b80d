"""Benchmarks that compare against a baseline in the same run and print ratios.

Run them through ``python scripts/benchmark.py SUITE`` (options: ``conf/benchmark.yaml``).
"""
