"""What the protocol evaluates on and with: the test split of a corpus, the models, generation."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from proact.data.clips import ClipDataset, load_stats
from proact.errors import CheckpointError, ConfigError, DataError
from proact.inference import load_generator
from proact.motion.formats import get_motion_format
from proact.training.checkpoint import load_model


@dataclass
class Corpus:
    """The test split of one corpus, plus what the metrics need from it."""

    root: Path
    manifest: dict
    motion: np.ndarray  # (N, T, D) raw
    audio_agent: np.ndarray  # (N, T, 181) raw
    audio_user: np.ndarray
    clips: list[dict]
    stats: dict
    fmt: Any  # MotionFormat or None (parameter formats without a skeleton)

    @property
    def n(self) -> int:
        return len(self.clips)


def load_corpus(root: Any, role: str, max_clips: int = 0, split: str = "test") -> Corpus:
    if root is None:
        raise ConfigError(f"{role}= is required (a corpus folder with manifest.json)")
    ds = ClipDataset(root, split)
    if len(ds) == 0:
        raise DataError(Path(root) / "manifest.json", f"{role}: the corpus has no {split} clips")
    n = len(ds) if not max_clips else min(len(ds), int(max_clips))
    try:
        fmt = get_motion_format(ds.motion_format, Path(root) / "manifest.json")
    except Exception as exc:  # noqa: BLE001 - any parse failure is a corpus problem
        raise DataError(Path(root) / "manifest.json", f"{role}: unreadable motion_format ({exc})") from None
    if getattr(fmt, "kind", "") == "g1_joint_angles":  # angles only: add MJCF FK for the position metrics
        from proact.eval.motion.g1_kinematics import G1Kinematics

        fmt = G1Kinematics(fmt)
    return Corpus(
        Path(root),
        ds.manifest,
        ds.motion[:n],
        ds.audio_agent[:n],
        ds.audio_user[:n],
        ds.clips[:n],
        load_stats(root),
        fmt,
    )


def load_eval_model(path: Any, stage: str, corpus: Corpus, role: str):
    if path is None:
        return None
    if not Path(path).exists():
        raise CheckpointError(f"{path}: {role} checkpoint file does not exist")
    m = load_model(path, expect_stage=stage, expect_motion_format=corpus.manifest["motion_format"])
    norm = (
        {
            k: np.asarray(m.stats[k].numpy() if hasattr(m.stats[k], "numpy") else m.stats[k], np.float32)
            for k in ("motion_mean", "motion_std")
        }
        if m.stats
        else {"motion_mean": corpus.stats["motion_mean"], "motion_std": corpus.stats["motion_std"]}
    )
    m.norm = norm  # type: ignore[attr-defined]
    return m


def load_gen(
    path: Any,
    role: str,
    stage: str,
    corpus: Corpus,
    cfg: dict,
    steps: int,
    guided: bool = False,
    text_encoder: Any = None,
):
    if not Path(path).exists():
        raise CheckpointError(f"{path}: {role} checkpoint file does not exist")
    guide: dict[str, Any] = (
        {"guidance": float(cfg["guidance"]), "guidance_until": float(cfg["guidance_until"])} if guided else {}
    )
    # None: the checkpoint's own sampling defaults (proact.inference.load_generator)
    from proact.motion.audio_guidance import SAMPLING_KEYS  # pulls torch

    guide |= {k: cfg.get(k) for k in SAMPLING_KEYS}
    gen = fit_to_corpus(
        load_generator(
            path,
            steps=steps,
            window=int(cfg["window"]),
            overlap=int(cfg["overlap"]),
            text_encoder=text_encoder,
            **guide,
        ),
        corpus,
        path,
    )
    if gen.stage != stage:
        raise CheckpointError(
            f"{path}: {role}= expects a checkpoint of stage '{stage}', this one was trained by "
            f"stage '{gen.stage}'"
        )
    return gen


def fit_to_corpus(gen: Any, corpus: Corpus, path: Any) -> Any:
    """``gen`` checked against the corpus it is evaluated on, both ways:

    * motion: the checkpoint's format must be the corpus' (:func:`proact.core.export.check_compatible`),
      except the authors' 31-value model on a G1 corpus, whose values become that robot's joint
      vectors (:class:`~proact.data.official.motion_layout.OfficialG1Stream`);
    * features: where both record them, the corpus' features must be the checkpoint's
      (:func:`proact.core.export.check_features`: the release's layout on proact's features is refused).

    Raises:
        CheckpointError: naming the checkpoint and both formats or feature records.
    """
    from proact.core.export import check_compatible, check_features
    from proact.data.official.motion_layout import OfficialG1Stream, is_official_format

    want = corpus.manifest["motion_format"]
    record = getattr(gen, "motion_format_record", None) or {}
    if is_official_format(record) and want.get("kind") == "g1_joint_angles":
        gen = OfficialG1Stream(gen, get_motion_format(want).robot)
    else:
        check_compatible({"motion_format": record}, expect_motion_format=want, source=path)
    have = (corpus.manifest.get("config") or {}).get("features")
    if have and gen.features:
        check_features(gen.features, have, source=path)
    return gen


def generate_clips(
    gen: Any,
    audio_agent: np.ndarray,
    audio_user: np.ndarray,
    seed: int,
    intentions: Sequence[str | None] | None = None,
    desc: str = "",
    progress: bool = True,
) -> np.ndarray:
    """Stream every clip ``(N, T, 181) x 2`` through ``gen`` -> motion ``(N, T', D)`` raw.

    ``intentions[i]`` (or None) is set before chunk 0 of clip i.
    """
    from tqdm.auto import tqdm

    out = []
    for i in tqdm(range(len(audio_agent)), desc=desc, unit="clip", disable=not progress, leave=False):
        gen.seed = int(seed) * 100003 + i  # generate() resets the noise stream from this
        intent = {0: intentions[i]} if intentions is not None and intentions[i] else None
        out.append(gen.generate(audio_agent[i], audio_user[i], intentions=intent))
    return np.stack(out)


def noise_audio(gen: Any, n: int, t: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Raw features whose normalised value is N(0, 1): the ControlNet's training audio."""
    rng = np.random.default_rng(10_000 + int(seed))
    z = rng.standard_normal((n, t, 362)).astype(np.float32)
    raw = z * gen.stats.audio_std + gen.stats.audio_mean
    return raw[..., :181].copy(), raw[..., 181:].copy()


def caption_lists(tc: Corpus) -> list[list[str]]:
    return [list(c.get("captions") or ([c["caption"]] if c.get("caption") else [])) for c in tc.clips]


def load_text_corpus(cfg: dict) -> tuple[Corpus | None, Any]:
    """The text-motion split ``text_split`` (test; val to choose a recipe without touching the
    test clips), checked to carry captions, and the retrieval model."""
    if cfg["text_data"] is None:
        return None, None
    tc = load_corpus(cfg["text_data"], "text_data", int(cfg["max_text_clips"]), str(cfg["text_split"]))
    caps_per_clip = caption_lists(tc)
    if not all(caps_per_clip):
        missing = [c["id"] for c, k in zip(tc.clips, caps_per_clip, strict=True) if not k]
        raise DataError(
            tc.root / "manifest.json",
            f"text_data: test clips without captions (e.g. {missing[0]!r}); is this an audio-motion corpus?",
        )
    if tc.n < 2:
        raise DataError(tc.root / "manifest.json", "text_data: need at least 2 test clips")
    return tc, load_eval_model(cfg["retrieval"], "retrieval", tc, "retrieval")
