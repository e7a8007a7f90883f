"""The benchmark models: SLICOT files, Penzl's FOM, eq. (7), unstable variants, random systems.

Every builder returns a :class:`Model`: a name, a continuous-time ``control.StateSpace`` with
float64 dense matrices, and a line saying where it comes from. Time is in seconds (the SLICOT
models carry their own, unstated, time units; the FOM and the random systems are dimensionless).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np
import scipy.io
import scipy.linalg
import scipy.sparse

__all__ = [
    "DATA_DIR",
    "SLICOT_FILES",
    "Model",
    "eq7",
    "fom",
    "load_slicot",
    "random_stable",
    "unstable_variant",
]

DATA_DIR = Path(__file__).resolve().parents[1] / "data"
SLICOT_FILES = ("build", "CDplayer", "heat-cont", "iss1R", "beam")


@dataclass(frozen=True)
class Model:
    """A benchmark model.

    Attributes
    ----------
    name : str
        Short name used in the results (``"build"``, ``"fom"``, ``"eq7"``, ...).
    system : control.StateSpace
        Continuous-time realisation, dense float64 matrices.
    source : str
        Where it comes from, one line.
    """

    name: str
    system: control.StateSpace
    source: str

    @property
    def n(self) -> int:
        """Number of states."""
        return int(self.system.nstates)


def _dense(value: object) -> np.ndarray:
    """A .mat entry as a dense float64 array (sparse matrices expanded, uint8 cast)."""
    if scipy.sparse.issparse(value):
        value = value.toarray()
    return np.asarray(value, dtype=np.float64)


def load_slicot(name: str, data_dir: Path | None = None) -> Model:
    """Load one SLICOT benchmark file (``bench/data/NAME.mat``) with D = 0.

    Parameters
    ----------
    name : str
        One of :data:`SLICOT_FILES`.
    data_dir : Path, optional
        Folder of the .mat files; :data:`DATA_DIR` by default.
    """
    path = (data_dir or DATA_DIR) / f"{name}.mat"
    data = scipy.io.loadmat(path)
    a, b, c = (_dense(data[key]) for key in ("A", "B", "C"))
    d = np.zeros((c.shape[0], b.shape[1]))
    return Model(name, control.ss(a, b, c, d), f"SLICOT benchmark collection, {path.name}")


def fom(n: int = 1006) -> Model:
    """Penzl's FOM model, and its FOM-like relatives of other sizes.

    A = blkdiag([-1, 100; -100, -1], [-1, 200; -200, -1], [-1, 400; -400, -1],
    diag(-1, ..., -(n - 6))), B = [10 (six times), 1, ..., 1]^T, C = B^T, D = 0.
    ``n = 1006`` is the model of the SLICOT collection (T. Penzl, 1999).

    Parameters
    ----------
    n : int
        Number of states, at least 7.
    """
    if n < 7:
        raise ValueError(f"the FOM model needs n >= 7, got {n}")
    a = np.zeros((n, n))
    for i, w in enumerate((100.0, 200.0, 400.0)):
        a[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = [[-1.0, w], [-w, -1.0]]
    a[6:, 6:] = np.diag(-np.arange(1.0, n - 5))
    b = np.concatenate([np.full(6, 10.0), np.ones(n - 6)])[:, None]
    name = "fom" if n == 1006 else f"fom{n}"
    return Model(name, control.ss(a, b, b.T.copy(), 0.0), f"Penzl's FOM, analytic, n = {n}")


def eq7() -> Model:
    """The paper's 15th-order controller of eq. (7), realised by ``sbtwb_sim.controllers.load``."""
    from sbtwb_sim.controllers import load

    return Model("eq7", load("paper_r15"), "the paper's eq. (7), controllers/paper_r15.toml")


def random_stable(n: int, seed: int = 0, inputs: int = 1, outputs: int = 1) -> Model:
    """A random asymptotically stable system with well-separated poles, in a random basis.

    Half the poles (rounded down to pairs) are complex pairs -a +- i w with a in [0.1, 10] and
    w in [0.5, 50]; the rest are real in [-100, -0.1] (log-uniform). A = Q blkdiag(...) Q^T with a
    random orthogonal Q; B, C standard normal; D = 0.

    Parameters
    ----------
    n : int
        Number of states.
    seed : int
        Seed of ``numpy.random.default_rng``.
    inputs, outputs : int
        Sizes of B and C.
    """
    rng = np.random.default_rng(seed)
    blocks = np.zeros((n, n))
    pairs = n // 4
    for k in range(pairs):
        a = rng.uniform(0.1, 10.0)
        w = rng.uniform(0.5, 50.0)
        blocks[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = [[-a, w], [-w, -a]]
    real = -np.exp(rng.uniform(np.log(0.1), np.log(100.0), n - 2 * pairs))
    blocks[2 * pairs :, 2 * pairs :] = np.diag(real)
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    a = q @ blocks @ q.T
    b = rng.standard_normal((n, inputs))
    c = rng.standard_normal((outputs, n))
    return Model(f"random{n}", control.ss(a, b, c, 0.0), f"random stable, n = {n}, seed {seed}")


def _schur_blocks(t: np.ndarray) -> list[tuple[int, int]]:
    """The diagonal blocks of a real quasi-triangular matrix as (start, size) pairs."""
    blocks = []
    i, n = 0, t.shape[0]
    while i < n:
        size = 2 if i + 1 < n and t[i + 1, i] != 0.0 else 1
        blocks.append((i, size))
        i += size
    return blocks


def unstable_variant(model: Model, rhp_pairs: int = 1, origin_pair: bool = True) -> Model:
    """An unstable relative of a stable model: poles moved in a real Schur form.

    The model is brought to real Schur form A = U T U^T (an orthogonal change of state
    coordinates, so the rest of the model is untouched) and diagonal 2x2 blocks of T are replaced,
    which moves exactly those eigenvalues: the ``rhp_pairs`` complex pairs of smallest modulus
    after the one used for the origin are mirrored to +|Re| + 0.1 |lambda| +- i Im, and, with
    ``origin_pair``, the pair of smallest modulus becomes the nilpotent Jordan block
    [[0, |t12|], [0, 0]]: a double pole at exactly s = 0, as eq. (7) has. The system is returned
    in these Schur coordinates (T', U^T B, C U, D), where the zeros on the diagonal are exact.

    Parameters
    ----------
    model : Model
        A stable model with at least ``rhp_pairs + origin_pair`` complex pole pairs.
    rhp_pairs : int
        Number of complex pairs moved into the right half-plane.
    origin_pair : bool
        Whether to put a double pole at the origin.
    """
    sys = model.system
    t, u = scipy.linalg.schur(np.asarray(sys.A), output="real")
    pairs = [start for start, size in _schur_blocks(t) if size == 2]
    need = rhp_pairs + int(origin_pair)
    if len(pairs) < need:
        raise ValueError(f"{model.name} has {len(pairs)} complex pairs, {need} are needed")
    moduli = [abs(np.linalg.eigvals(t[s : s + 2, s : s + 2])[0]) for s in pairs]
    chosen = [pairs[k] for k in np.argsort(moduli, kind="stable")[:need]]
    t = t.copy()
    if origin_pair:
        s = chosen.pop(0)
        scale = max(abs(t[s, s + 1]), abs(t[s + 1, s]))
        t[s : s + 2, s : s + 2] = [[0.0, scale], [0.0, 0.0]]
    for s in chosen:
        block = t[s : s + 2, s : s + 2]
        lam = np.linalg.eigvals(block)[0]
        # the same block mirrored and pushed right: eigenvalues +|Re| + 0.1|lam| +- i Im
        shift = 2.0 * abs(lam.real) + 0.1 * abs(lam)
        t[s : s + 2, s : s + 2] = block + shift * np.eye(2)
    parts = [f"{rhp_pairs} pair(s) moved to the right half-plane"]
    if origin_pair:
        parts.append("a double pole at s = 0")
    name = f"{model.name}-unstable"
    source = f"{model.name} in real Schur form with " + " and ".join(parts)
    new = control.ss(t, u.T @ np.asarray(sys.B), np.asarray(sys.C) @ u, np.asarray(sys.D))
    return Model(name, new, source)
