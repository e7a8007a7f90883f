"""Hidden bicycles for the identification tests: seeded draws up to +-30 % from Table I, and
their logs from the identification scenario (the ``sbtwb run --log-csv`` machinery)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from sbtwb_sim import controllers
from sbtwb_sim.ident.logfile import Log, read_log, write_log
from sbtwb_sim.ident.simlog import run_log
from sbtwb_sim.loop import simulate
from sbtwb_sim.plant import BikeParameters
from sbtwb_sim.sim.config import loop_timing
from sbtwb_sim.sim.excitation import ExcitedController
from sbtwb_sim.sim.scenario import load_scenario

DRAWN = ("I1", "h1", "I2", "h2", "m1", "m2", "R")


def hidden_bike(seed: int, spread: float = 0.3, friction: bool = False) -> BikeParameters:
    """Table I with each of I1, h1, I2, h2, m1, m2, R and the motor constant K (Km = Ke)
    multiplied by a uniform factor in [1 - spread, 1 + spread]; with ``friction`` also a
    Coulomb bearing friction ``tau_c`` uniform in [0.01, 0.05] N m (a brush and bearing torque)."""
    rng = np.random.default_rng(seed)
    base = BikeParameters()
    f = rng.uniform(1 - spread, 1 + spread, size=len(DRAWN) + 1)
    values = {k: getattr(base, k) * f[i] for i, k in enumerate(DRAWN)}
    k = base.Km * f[-1]
    if friction:
        values["tau_c"] = float(rng.uniform(0.01, 0.05))
    return dataclasses.replace(base, **values, Km=k, Ke=k)


def truth_log(
    bike: BikeParameters, path: Path, *, duration_s: float | None = None, delay_samples: int = 0
) -> tuple[Log, str]:
    """The identification scenario's log of ``bike`` written to ``path`` and read back, and
    the run's outcome. ``delay_samples`` delays the logged IMU readings by whole samples (a
    sensor delay the controller did not see)."""
    scenario = load_scenario("identification")
    config = scenario.config
    if duration_s is not None:
        config = dataclasses.replace(config, duration_s=duration_s)
    system = controllers.load_spec("designed_lqg").system
    samples = loop_timing(config)[2]
    impl = ExcitedController(system, config.loop, scenario.excitation, samples)
    result = simulate(config, system, name="truth", params=bike, implementation=impl)
    log = run_log(result, config, bike)
    if delay_samples:
        d = delay_samples
        shifted = {
            name: np.concatenate([np.repeat(getattr(log, name)[:1], d), getattr(log, name)[:-d]])
            for name in ("gyro_x_rad_s", "accel_y_m_s2", "accel_z_m_s2")
        }
        log = dataclasses.replace(log, **shifted)
    write_log(log, path)
    return read_log(path), result.outcome


def truth_combinations(bike: BikeParameters) -> dict[str, float]:
    """The combinations of eq. (5) from the plant matrices (an independent route: A and B)."""
    from sbtwb_sim.plant import plant_matrices

    A, B, _, _ = plant_matrices(bike)
    return {
        "A21_1_s2": A[1, 0],
        "B2_rad_s2_v": -B[1, 0],
        "A23_1_s": A[1, 2],
        "inertia_ratio": bike.total_inertia / bike.I2,
        "aK_v_s_rad": A[1, 2] / -B[1, 0],
        "tau_c_over_J_rad_s2": bike.tau_c / (bike.total_inertia - bike.I2),
    }
