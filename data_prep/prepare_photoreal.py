"""Photoreal speaker folder -> clips in the shared layout (idempotent).

    python data_prep/prepare_photoreal.py src=/path/to/PXB184 out=data/photoreal_pxb184

Checks every scene (``len(pose) * 1600 == len(audio)``, two channels at 48 kHz, finite
poses), splits the channels into the agent (channel 0, the speaker) and user streams,
extracts the 181-d features per stream and writes 150-frame clips with the official
scene split. Nothing is written if any scene is bad: the error names the file.

    python data_prep/prepare_photoreal.py src=... joints=/path/to/param_transform.npz

``joints=``: the body-model assets exported as an ``.npz`` (arrays ``transform`` (3J, 98),
``joint_names`` (J,), ``parents`` (J+1,), ``offsets`` (J+1, 3) m: see
:class:`proact.data.photoreal.ParamToJointRotations`). The clips then hold exp-map joint
rotations on that skeleton instead of the 104-d parameters, so the skeleton metrics
(BeatAlign, speed correlation, Div_kin) can run. Without it (or with a file lacking parents
and offsets) the clips keep the parameters, and ``prepare_summary.json`` lists those metrics
under ``metrics_not_measurable`` with the reason.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from proact.cli import parse_command, run_cli


def main(argv: list[str] | None = None) -> dict:
    from tqdm import tqdm

    from proact.data import photoreal as P
    from proact.data.clips import write_clips
    from proact.errors import ConfigError

    cfg = parse_command(sys.argv[1:] if argv is None else argv, "data_prep/prepare_photoreal")
    if not cfg["src"]:
        raise ConfigError("src=<speaker folder> is required")
    src, out = Path(cfg["src"]), Path(cfg["out"])
    conv = P.ParamToJointRotations.from_npz(cfg["joints"]) if cfg["joints"] else None
    fmt = conv.motion_format() if conv is not None else None
    config = {
        "src": str(src.resolve()),
        "clip_len": cfg["clip_len"],
        "speaker": src.name,
        "joints": str(Path(cfg["joints"]).resolve()) if cfg["joints"] else None,
    }
    manifest = out / "manifest.json"
    if manifest.exists() and not cfg["force"] and json.loads(manifest.read_text()).get("config") == config:
        print(f"{out} is up to date (force=true rebuilds)")
        return json.loads(manifest.read_text())
    t0 = time.perf_counter()
    names = P.list_scenes(src)
    split = P.official_split(names)
    clips = []
    for n in tqdm(names, desc="scenes"):
        scene = P.read_scene(src, n, split[n])
        if conv is not None and fmt is not None:
            # whole scene at once: the root velocity is a gradient over the scene, not per clip
            scene.pose = conv.to_expmap(scene.pose)
        clips += P.scene_clips(scene, cfg["clip_len"])
    m = write_clips(
        out,
        clips,
        corpus=f"photoreal_{src.name.lower()}",
        motion_format=fmt.to_dict() if fmt is not None else P.PHOTOREAL_FORMAT,
        config=config,
        clip_len=cfg["clip_len"],
    )
    summary: dict = {
        "scenes": len(names),
        "clips": len(clips),
        "seconds": round(time.perf_counter() - t0, 1),
        "splits": {s: v["n_clips"] for s, v in m["splits"].items()},
        "motion_format": m["motion_format"]["name"],
    }
    if fmt is None:
        why = (
            "no joints= given: the clips keep the 104-d body-model parameters, which have no skeleton"
            if conv is None
            else f"{cfg['joints']} has no 'parents'/'offsets': rotations without a skeleton"
        )
        summary["metrics_not_measurable"] = {k: f"{why}; {v}" for k, v in P.SKELETON_METRICS.items()}
    (out / "prepare_summary.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary))
    return m


if __name__ == "__main__":
    run_cli(main)
