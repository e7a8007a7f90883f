"""Helpers of bench/mor_benchmarks.py: models, methods, errors, scaling, report."""
