"""The authors' released gesture model (ProActRobot/ProAct-Official) as a proact model option:
its Conformer architecture, text ControlNet and sampler. Importing their checkpoints:
:mod:`proact.data.official.model_ckpt` and ``data_prep/import_official_model.py``."""

from proact.motion.official.config import OfficialConfig
from proact.motion.official.control import OfficialFlowControlNet, PreparedOfficialControlVelocity
from proact.motion.official.model import (
    OfficialControlNet,
    OfficialFlowNet,
    OfficialGestureNet,
    build_official_net,
)
from proact.motion.official.sampler import official_sample

__all__ = [
    "OfficialConfig",
    "OfficialControlNet",
    "OfficialFlowControlNet",
    "OfficialFlowNet",
    "OfficialGestureNet",
    "PreparedOfficialControlVelocity",
    "build_official_net",
    "official_sample",
]
