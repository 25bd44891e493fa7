"""probdet: probabilistic people detection for mobile robots with an omnidirectional camera.

The paper's deterministic method (friendliness space map, floor boundary points and the
classification equation) is the baseline; Kalman point tracks with mirror-Jacobian noise,
a Mahalanobis gate and a decaying evidence grid are the probabilistic extension.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("probdet")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
