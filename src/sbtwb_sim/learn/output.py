"""What ``sbtwb learn`` writes: the controller file and the learning curve (PNG)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import controllers
from ..plotting import plt, save_png
from .ars import ArsResult, policy_controller
from .spec import LearnSpec

__all__ = ["learning_curve", "write_controller"]


def write_controller(
    spec: LearnSpec, result: ArsResult, supply_v: float, out: Path, extra: str = ""
) -> Path:
    """The learned policy as a controller file (static gain on tilt, tilt_rate, wheel_speed)."""
    system = policy_controller(result.gain, np.asarray(spec.observation_scale), supply_v)
    d = np.asarray(system.D).ravel()
    description = (
        f"Learned by Augmented Random Search (linear policy, from zero gains, seed {spec.seed}, "
        f"{len(result.returns)} iterations of {spec.directions} directions) on sbtwb/Balance-v0; "
        f"U = D [tilt, tilt_rate, wheel_speed], D = [{d[0]:.6g}, {d[1]:.6g}, {d[2]:.6g}]{extra}."
    )
    return controllers.save(
        system,
        out,
        name=spec.name,
        description=description,
        source=f"sbtwb learn {spec.path}",
        inputs=["tilt", "tilt_rate", "wheel_speed"],
    )


def learning_curve(spec: LearnSpec, result: ArsResult, path: Path) -> Path:
    """The mean return of the policy at each iteration, against the iteration and the wall
    time, as a PNG."""
    fig, ax = plt.subplots(figsize=(7.0, 4.0))
    iterations = np.arange(1, len(result.returns) + 1)
    ax.plot(iterations, result.returns, color="tab:blue")
    ax.set_xlabel("ARS iteration")
    ax.set_ylabel("mean episode return of M")
    ax.set_title(f"{spec.name}: ARS, seed {spec.seed}")
    ax.grid(alpha=0.3)
    if len(result.wall_s) > 1:
        top = ax.secondary_xaxis(
            "top",
            functions=(
                lambda i: np.interp(i, iterations, result.wall_s),
                lambda w: np.interp(w, result.wall_s, iterations),
            ),
        )
        top.set_xlabel("wall time [s]")
    fig.tight_layout()
    return save_png(fig, path, dpi=110)
