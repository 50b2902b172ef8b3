"""proact: the ProAct dual-system embodied agent as a research library.

Importing :mod:`proact` is cheap: no torch, librosa, mujoco or openai is imported until a
submodule that needs it is used. A missing optional extra fails with
:class:`proact.errors.MissingExtraError`, which names the extra to install.
"""

from proact.core.constants import FPS
from proact.core.constants import VERSION as __version__

__all__ = ["FPS", "__version__"]
