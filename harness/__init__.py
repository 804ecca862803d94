"""lbcs-harness: the LbCS landmark controller on the kinematic model and on MuJoCo.

``__version__`` is the installed package's version (from its metadata, so that it has
one source: ``pyproject.toml``).
"""

from importlib import metadata

try:
    __version__ = metadata.version("lbcs-harness")
except metadata.PackageNotFoundError:  # run from a source tree that was never installed
    __version__ = "0+unknown"
