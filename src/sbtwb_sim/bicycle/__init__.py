"""The bicycle with steering: the linearised Whipple-Carvallo benchmark of Meijaard, Papadopoulos,
Ruina and Schwab (2007), its parameter file and its self-stable speed band."""

from .benchmark import (
    BenchmarkBicycle,
    benchmark_path,
    capsize_speed,
    eigenvalues,
    linear_matrices,
    load_bicycle,
    weave_speed,
)

__all__ = [
    "BenchmarkBicycle",
    "benchmark_path",
    "capsize_speed",
    "eigenvalues",
    "linear_matrices",
    "load_bicycle",
    "weave_speed",
]
