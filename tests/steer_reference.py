"""The benchmark bicycle of Meijaard, Papadopoulos, Ruina and Schwab (2007), as published.

Source: J. P. Meijaard, J. M. Papadopoulos, A. Ruina, A. L. Schwab, "Linearized dynamics
equations for the balance and steer of a bicycle: a benchmark and review", Proc. R. Soc. A 463
(2007) 1955-1982: Table 1 (the parameters), Section 6 / Appendix A (the matrices M, C1, K0, K2 of
the benchmark bicycle, to 14 digits), Table 2 (eigenvalues) and the weave and capsize speeds
quoted in the text. The tests compare MuJoCo's bicycle with these published numbers, not with
this project's own code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PublishedBicycle:
    """Table 1 of the paper, the benchmark's symbols (SI units, the paper's axes)."""

    w: float = 1.02
    c: float = 0.08
    lam: float = math.pi / 10
    g: float = 9.81
    rR: float = 0.3
    mR: float = 2.0
    IRxx: float = 0.0603
    IRyy: float = 0.12
    xB: float = 0.3
    zB: float = -0.9
    mB: float = 85.0
    IBxx: float = 9.2
    IByy: float = 11.0
    IBzz: float = 2.8
    IBxz: float = 2.4
    xH: float = 0.9
    zH: float = -0.7
    mH: float = 4.0
    IHxx: float = 0.05892
    IHyy: float = 0.06
    IHzz: float = 0.00708
    IHxz: float = -0.00756
    rF: float = 0.35
    mF: float = 3.0
    IFxx: float = 0.1405
    IFyy: float = 0.28


M = np.array([[80.81722, 2.31941332208709], [2.31941332208709, 0.29784188199686]])
C1 = np.array([[0.0, 33.86641391492494], [-0.85035641456978, 1.68540397397560]])
K0 = np.array([[-80.95, -2.59951685249872], [-2.59951685249872, -0.80329488458618]])
K2 = np.array([[0.0, 76.59734589573222], [0.0, 2.65431523794604]])

WEAVE_SPEED_M_S = 4.29238253634111
CAPSIZE_SPEED_M_S = 6.02426201538837

TABLE2_AT_5_M_S = np.array(
    [
        -14.07838969279822,
        -0.77534188219585 - 4.46486771378823j,
        -0.77534188219585 + 4.46486771378823j,
        -0.32286642900409,
    ]
)
"""Table 2's eigenvalues at v = 5 m/s (castor, weave pair, capsize)."""


def published_eigenvalues(v: float, g: float = 9.81) -> np.ndarray:
    """The four eigenvalues of ``M q'' + v C1 q' + (g K0 + v^2 K2) q = 0``, sorted by real part
    then imaginary part [1/s]."""
    mi = np.linalg.inv(M)
    a = np.block([[np.zeros((2, 2)), np.eye(2)], [-mi @ (g * K0 + v * v * K2), -mi @ (v * C1)]])
    e = np.linalg.eigvals(a)
    return e[np.lexsort((e.imag, e.real))]
