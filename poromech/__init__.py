"""poromech: computational poromechanics.

Units are SI throughout. Stress is positive in tension; pore pressures are positive in
compression; matric suction is s = p_a - p_w >= 0 (the conventions of seed 000, Song & Silling).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("poromech")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.1.0+local"

__all__ = ["__version__"]
