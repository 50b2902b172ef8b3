"""proact: the ProAct dual-system embodied agent as a research library.

Importing :mod:`proact` is cheap: no torch, librosa, mujoco or openai is imported until a
submodule that needs it is used. A missing optional extra fails with
:class:`proact.errors.MissingExtraError`, which names the extra to install.
"""

__version__ = "0.1.0"

FPS = 30
"""Frame rate of every motion and feature stream in the library."""

__all__ = ["FPS", "__version__"]
