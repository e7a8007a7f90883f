"""sbtwb-sim: balance controllers of a self-balancing two-wheeled bicycle (reaction wheel).

Reproduces and extends N. K. Trung et al., "Research on the Application of the Model Order
Reduction Algorithm in Designing a Robust Controller for the Balance System of a Self-Balancing
Two-Wheeled Bicycle", ETASR 15(1), 2025.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("sbtwb-sim")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
