"""What a runtime command builds from its options: the session, the generator (with the
robot's view of its motion), the feature extractors and the Cognitive System.

The one place where the runtime dispatches on what a checkpoint holds:

* **architecture and motion format** (:func:`load_robot_generator`): a G1-format model drives
  the robot as it is; a human-format model is retargeted frame by frame
  (:class:`RetargetedGenerator`); the authors' released network (``architecture: official``,
  31 values) goes through :class:`~proact.data.official.motion_layout.OfficialG1Stream`;
  the robot option (``robot=g1_23dof|g1_29dof``, configs/robot/) picks the joints;
* **features** (:func:`resolve_features`, :func:`feature_extractor`): ``features=auto`` runs the
  extractor of the layout the checkpoint records (``layout: official`` -> the release's
  features, else proact's); ``features=proact|official`` names one, and a checkpoint recording
  the other is refused by :func:`proact.core.export.check_features` (a ``CheckpointError``
  naming both records).

Shared by ``python -m proact.runtime`` (:mod:`proact.runtime.__main__`: check, run and the
service ``serve``), the runtime loop and the user-study recorder (:mod:`proact.runtime.study`),
which is why it is not in ``__main__``: the recorder importing the CLI module, which imports
the recorder, was a cycle.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, cast

from proact.cognitive.conditions import get_condition
from proact.cognitive.llm import make_backend
from proact.cognitive.system import CognitiveSystem, SystemConfig
from proact.core.export import PROACT_LAYOUT, check_features
from proact.errors import CheckpointError, ConfigError
from proact.motion.wrapped import GeneratorView
from proact.runtime.session import RecordedSession, synthesize_session
from proact.runtime.types import RuntimeConfig

#: ``features=`` of the runtime: auto (the checkpoint's record) or a layout
FEATURE_LAYOUTS = ("auto", PROACT_LAYOUT, "official")


def load_session(spec: str, seed: int = 0) -> RecordedSession:
    """``synth:<seconds>`` (a synthesised session) or the folder of a recorded one."""
    if str(spec).startswith("synth:"):
        try:
            seconds = float(str(spec).split(":", 1)[1])
        except ValueError:
            raise ConfigError(f"session={spec}: synth:<seconds> needs a number of seconds") from None
        if not (math.isfinite(seconds) and seconds > 0):
            raise ConfigError(f"session={spec}: synth:<seconds> needs a finite positive number of seconds")
        return synthesize_session(seconds, seed=seed)
    return RecordedSession.load(spec)


def build_cognitive(name: str, scenario: str, llm: dict) -> Any:
    """The Cognitive System of condition ``name`` (None for none/off), with its LLM backend
    from ``llm`` when the condition needs a model."""
    if name in (None, "none", "off"):
        return None
    backend = None
    if get_condition(name).needs_model:
        if not llm.get("model"):
            raise ConfigError(
                f"cognitive={name} needs a model: llm.model=... [llm.base_url=...] "
                "(key in the environment variable named by llm.api_key_env), or use cognitive=heuristic"
            )
        backend = make_backend(llm)
    return CognitiveSystem(SystemConfig(condition=name, scenario_prompt=scenario), backend)


# ---------------------------------------------------------------------------- features
def feature_record(layout: str, tempogram: str) -> dict[str, object]:
    """The feature record the runtime computes for ``layout`` (what a checkpoint is compared with)."""
    if layout == "official":
        from proact.audio.official import FEATURES

        return dict(FEATURES)
    from proact.audio.layout import feature_config

    return feature_config(tempogram)


def resolve_features(
    requested: str, recorded: Mapping[str, Any] | None, tempogram: str, source: str | None = None
) -> str:
    """The layout the runtime extracts: ``requested`` (auto | proact | official), ``auto`` taking
    the checkpoint's ``recorded`` layout (proact's when it records none).

    Raises:
        ConfigError: ``requested`` is none of :data:`FEATURE_LAYOUTS`.
        CheckpointError: the checkpoint records other features (both records named).
    """
    if requested not in FEATURE_LAYOUTS:
        raise ConfigError(f"features={requested}: expected one of {', '.join(FEATURE_LAYOUTS)}")
    layout = requested
    if requested == "auto":
        layout = str((recorded or {}).get("layout", PROACT_LAYOUT))
        if layout not in FEATURE_LAYOUTS:
            raise CheckpointError(
                f"{source or 'the checkpoint'}: records feature layout {layout!r}, which the "
                f"runtime cannot compute ({', '.join(FEATURE_LAYOUTS[1:])})"
            )
    try:
        check_features(recorded, feature_record(layout, tempogram), source)
    except CheckpointError as exc:
        raise CheckpointError(
            f"{exc} (features={requested}: leave features=auto to run the checkpoint's own)"
        ) from None
    return layout


def feature_extractor(sr: int, layout: str, tempogram: str, chunk_frames: int) -> Any:
    """One speaker's streaming extractor of ``layout``: ``push(samples) -> frames``, ``flush()``,
    ``latency_frames``, ``features``. The release's features are computed on windows of one
    chunk (:class:`~proact.audio.official_runtime.OfficialRuntimeFeatures`)."""
    if layout == "official":
        from proact.audio.official_runtime import OfficialRuntimeFeatures

        return OfficialRuntimeFeatures(sr, window_frames=chunk_frames)
    from proact.audio.streaming import StreamingFeatureExtractor

    return StreamingFeatureExtractor(sr, tempogram=tempogram)


# ---------------------------------------------------------------------------- generator
def runtime_config(cfg: Mapping[str, Any], clock: str | None = None) -> RuntimeConfig:
    """The RuntimeConfig of a command's options (budget_s null: measured at start)."""
    return RuntimeConfig(
        clock=clock or cfg["clock"],
        budget_s=float(cfg["budget_s"]) if cfg["budget_s"] else None,
        chunk_frames=int(cfg["chunk_frames"]),
        tempogram=str(cfg["tempogram"]),
        features=str(cfg.get("features", "auto")),
        barge_in=bool(cfg["barge_in"]),
        hurry=bool(cfg.get("hurry", True)),
        vad=str(cfg["vad"]),
        max_seconds=float(cfg["seconds"]) if cfg["seconds"] else None,
    )


def check_controlnet_pair(ckpt: str, cfg: Mapping[str, Any]) -> None:
    """Given both ``ckpt=`` and ``controlnet=`` (and streaming the ControlNet), refuse a pair
    that does not belong together when either is the authors' released network
    (:func:`proact.data.official.model_ckpt_pair.check_pair`: architecture, shapes, the
    backbone's hash, records). proact's own ControlNets stream from their file as before.

    Raises:
        CheckpointError: naming both files and what differs.
    """
    backbone, controlnet = cfg.get("ckpt"), cfg.get("controlnet")
    if not (backbone and controlnet) or str(ckpt) != str(controlnet) or str(backbone) == str(controlnet):
        return
    from proact.data.official.model_ckpt_pair import check_pair, is_official

    if is_official(backbone) or is_official(controlnet):
        check_pair(backbone, controlnet)


def load_command_generator(ckpt: str, cfg: Mapping[str, Any]) -> Any:
    """The streaming generator of a command's options: ``overlap + chunk_frames`` frames per
    window, ``steps``, ``seed``, ``dtype`` and ``compile`` (an imported ControlNet given with
    its audio model: the pair checked first, :func:`check_controlnet_pair`)."""
    from proact.inference import load_generator

    check_controlnet_pair(ckpt, cfg)

    return load_generator(
        ckpt,
        steps=int(cfg["steps"]),
        seed=int(cfg["seed"]),
        dtype=cfg["dtype"],
        window=int(cfg["overlap"]) + int(cfg["chunk_frames"]),
        overlap=int(cfg["overlap"]),
        compile=bool(cfg["compile"]),
    )


def robot_view(gen: Any, robot: str, ckpt: str) -> Any:
    """``gen`` as a generator of the robot option's G1 vectors (see the module docstring).

    Raises:
        ConfigError: a motion format that cannot drive the G1, or a G1 model of another robot.
    """
    from proact.data.official.motion_layout import OfficialG1Stream, is_official_format

    fmt = gen.motion_format
    kind = getattr(fmt, "kind", "")
    if kind == "g1_joint_angles":
        if fmt.robot != robot:
            raise ConfigError(
                f"{ckpt}: the model emits {fmt.robot} joints ({fmt.num_joints}) but robot={robot}; "
                f"run with robot={fmt.robot}"
            )
        return gen
    if kind == "human_expmap":
        return RetargetedGenerator(gen, robot)
    recorded = getattr(gen, "motion_format_record", None)
    if fmt is None and is_official_format(recorded):
        return OfficialG1Stream(gen, robot)
    raise ConfigError(
        f"{ckpt}: motion format {kind or (recorded or {}).get('name')!r} cannot drive the G1 "
        "(train on a G1 corpus or on a human skeleton format, or import the authors' model)"
    )


def load_stream_generator(ckpt: str, cfg: Mapping[str, Any]) -> Any:
    """The generator of ``run`` and ``serve``: a human or G1 model as it is (BVH or joint
    vectors on the wire); the authors' 31-value model as G1 vectors of ``cfg["robot"]``, so a
    client gets named joints (:class:`~proact.data.official.motion_layout.OfficialG1Stream`)."""
    from proact.data.official.motion_layout import OfficialG1Stream, is_official_format

    gen = load_command_generator(ckpt, cfg)
    if gen.motion_format is None and is_official_format(getattr(gen, "motion_format_record", None)):
        return OfficialG1Stream(gen, str(cfg.get("robot") or "g1_23dof"))
    return gen


def load_robot_generator(cfg: Mapping[str, Any]) -> Any:
    """The generator (the ControlNet when given, so intentions work) producing G1 vectors of
    ``cfg["robot"]`` (default g1_23dof)."""
    ckpt = cfg["controlnet"] or cfg["ckpt"]
    if not ckpt:
        raise ConfigError("ckpt=<model.pt> is required (a backbone, or controlnet=<model.pt> for intentions)")
    return robot_view(load_command_generator(ckpt, cfg), str(cfg.get("robot") or "g1_23dof"), str(ckpt))


class RetargetedGenerator(GeneratorView):
    """A human-format generator whose chunks are retargeted to G1 angles with mink as they
    are produced (for models not trained on G1-retargeted data). ``step`` returns
    (chunk, J + 6) G1 vectors of the robot option: its angles (the IK solves every joint of
    the option, the 29-DoF waist roll/pitch and wrist pitch/yaw included), then the root dims
    (zero: the pelvis is the locomotion controller's)."""

    def __init__(self, gen: Any, robot: str = "g1_23dof") -> None:
        from proact.robot.retarget import RetargetConfig, Retargeter

        super().__init__(gen)
        self.fmt = gen.motion_format
        self.rt = Retargeter(self.fmt.skeleton, RetargetConfig(robot=robot))
        self.rt.reset()  # one continuous stream: each frame warm-starts from the previous
        self._limb_errors: dict[str, list[float]] = {}

    def step(self, audio_agent: Any, audio_user: Any) -> Any:
        import numpy as np

        rot, root = self.fmt.decode_rotmats(np.asarray(self.gen.step(audio_agent, audio_user), np.float64))
        frames = []
        for r, p in zip(rot, root, strict=True):
            frames.append(self.rt.step(r, p))
            # Retargeter.last["limb_errors_deg"]: limb -> this frame's angle (deg)
            last = cast("dict[str, float]", self.rt.last.get("limb_errors_deg", {}))
            for limb, deg in last.items():
                self._limb_errors.setdefault(limb, []).append(deg)
        angles = np.stack(frames)
        return np.concatenate([angles, np.zeros((len(angles), 6))], axis=1)

    def reset(self) -> None:
        self.gen.reset()
        self.rt.reset()
        self._limb_errors = {}

    def limb_direction_p95_deg(self) -> dict[str, float] | None:
        """Per limb, the p95 over every frame streamed since :meth:`reset` of the angle
        (deg) between the human and the robot bone direction in the pelvis heading frame
        (:mod:`proact.robot.limbs`), for the deployment check's ``limb_direction_p95``.

        ``None`` when no limb was measured (the check then reads "not measured"); a
        non-finite angle is kept, so the check fails on it.
        """
        import numpy as np

        out = {
            k: float(np.percentile(v, 95)) if np.isfinite(v).all() else float("nan")
            for k, v in self._limb_errors.items()
            if v
        }
        return out or None
