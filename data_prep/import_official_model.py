"""One of the authors' checkpoints (ProActRobot/ProAct-Official) -> a proact ``model.pt``.

    python data_prep/import_official_model.py ckpt=model_800.pt config=controlnet.yaml out=model.pt

``config`` is the release's YAML (its ``model:`` section, and ``controlnet:`` for a ControlNet
checkpoint); ``kind=auto`` tells the two apart by the checkpoint's keys. The export holds the
network (:mod:`proact.motion.official`), its hash, ``architecture: official`` and the feature
layout of ``features`` and, for a ControlNet, the caption encoder of ``text_encoder``
(configs/data_prep/import_official_model.yaml; offline: ``text_encoder.path=<local CLIP>``). Bad input (a truncated
file, another architecture, a config that disagrees with the weights) prints one ``error:``
line naming the keys and shapes and exits 2; nothing is written then.
"""

from __future__ import annotations

import json
import sys

from proact.cli import parse_command, run_cli


def main(argv: list[str] | None = None) -> dict:
    from proact.data.official.model_ckpt_import import import_release
    from proact.errors import ConfigError

    cfg = parse_command(sys.argv[1:] if argv is None else argv, "data_prep/import_official_model")
    for key in ("ckpt", "config", "out"):
        if not cfg.get(key):
            raise ConfigError(f"{key}= is required (see configs/data_prep/import_official_model.yaml)")
    summary = import_release(
        cfg["ckpt"],
        cfg["config"],
        cfg["out"],
        kind=cfg["kind"],
        features=cfg["features"],
        stats=cfg["stats"],
        stream_state=cfg["stream_state"],
        text_encoder=cfg["text_encoder"],
    )
    print(json.dumps(summary))
    return summary


if __name__ == "__main__":
    run_cli(main)
