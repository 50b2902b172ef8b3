"""Semantic gestures of the text-motion corpus: their definitions, captions and rendering.

:data:`GESTURES` holds 16 kinds (key poses and oscillations in body-axis degrees); their
captions, three kinds (intent, pose, motion) with six paraphrases each, live in
``captions.json`` next to this module.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from importlib import resources
from typing import Any

import numpy as np

from proact.core.constants import FPS
from proact.data.synthdyad.constants import CLIP_LEN
from proact.data.synthdyad.motion import idle_motion
from proact.data.synthdyad.rig import BodyRig, Tracks, angles_to_vectors, finish_angles, smoothstep
from proact.errors import DataError

# joint references in gesture definitions: "A.<Joint>" = the active arm's side,
# "O.<Joint>" = the other side, "B.<Joint>" = both sides, plain names = centre joints.
Pose = dict[str, tuple[float, float, float]]


@dataclass(frozen=True)
class Osc:
    """Repeated movement on one angle: ``shape`` "sin" (+-amp) or "pulse" (0 -> amp -> 0)."""

    joint: str
    comp: int
    amp: float  # degrees
    window: tuple[float, float]  # fraction of the gesture's duration
    shape: str = "pulse"
    cycles: int | None = None  # None: the gesture's drawn repetition count


@dataclass(frozen=True)
class GestureSpec:
    name: str
    duration: float  # seconds at speed 1
    keys: tuple[tuple[float, Pose], ...]  # (phase in [0, 1], pose offsets in degrees)
    osc: tuple[Osc, ...] = ()
    sided: bool = False  # performed by one arm whose side is drawn per instance
    side: str | None = None  # fixed active side ("left"/"right") for one-armed, directional gestures
    reps: tuple[int, int] = (1, 1)  # inclusive range of repetitions for Osc(cycles=None)
    captions: dict[str, tuple[str, ...]] = field(default_factory=dict)


def _hold(t0: float, t1: float, pose: Pose) -> tuple[tuple[float, Pose], ...]:
    return ((t0, pose), (t1, pose))


_WAVE: Pose = {"A.Collar": (0, 8, 0), "A.Shoulder": (10, 65, 85), "A.Elbow": (100, 0, 0)}
# pointing straightens the elbow and finger segment (the neutral pose bends both by 12)
_POINT_SIDE: Pose = {
    "A.Shoulder": (30, 80, 0),
    "A.Elbow": (-10, 0, 0),
    "A.Hand": (-10, 0, 0),
    "Head": (0, 0, 25),
    "Chest": (0, 0, 6),
}
_WELCOME: Pose = {
    "B.Shoulder": (30, 35, 45),
    "B.Elbow": (75, 0, 60),
    "B.Wrist": (-15, 0, 0),
    "Spine": (4, 0, 0),
    "Head": (6, 0, 0),
}
_SHRUG: Pose = {
    "B.Collar": (0, 20, 0),
    "B.Shoulder": (5, 20, 50),
    "B.Elbow": (85, 0, 70),
    "B.Wrist": (-20, 0, 0),
    "Head": (0, 12, 0),
    "Neck": (0, 5, 0),
}
_THUMB: Pose = {"A.Shoulder": (40, 15, -10), "A.Elbow": (95, 0, -40), "A.Hand": (65, 0, 0)}
_BECKON: Pose = {"A.Shoulder": (40, 10, 0), "A.Elbow": (80, 0, 70), "A.Wrist": (10, 0, 0)}
_STOP: Pose = {
    "A.Shoulder": (70, 10, 0),
    "A.Elbow": (25, 0, 0),
    "A.Wrist": (-60, 0, 0),
    "A.Hand": (-8, 0, 0),
    "Spine": (-3, 0, 0),
}
_CHEST: Pose = {
    "A.Shoulder": (22, -10, -60),
    "A.Elbow": (100, 0, 0),
    "A.Wrist": (10, 0, 0),
    "Head": (-8, 0, 0),
    "UpperChest": (-3, 0, 0),
}
_RAISE: Pose = {"B.Shoulder": (150, 25, 0), "B.Elbow": (25, 0, 0), "B.Collar": (0, 10, 0), "Head": (10, 0, 0)}
_CLAP: Pose = {"B.Shoulder": (40, 25, -25), "B.Elbow": (75, 0, 20)}
_BOW: Pose = {
    "Spine": (-18, 0, 0),
    "Chest": (-12, 0, 0),
    "UpperChest": (-8, 0, 0),
    "Neck": (-12, 0, 0),
    "Head": (-10, 0, 0),
    "B.Shoulder": (8, 0, 0),
}
_CHIN: Pose = {
    "A.Shoulder": (35, -5, -35),
    "A.Elbow": (135, 0, 0),
    "A.Wrist": (-10, 0, 0),
    "A.Hand": (40, 0, 0),
    "Head": (-6, -8, 0),
    "O.Shoulder": (10, -10, -40),
    "O.Elbow": (80, 0, 0),
}
_POINT_FWD: Pose = {
    "A.Shoulder": (82, 5, 0),
    "A.Elbow": (-10, 0, 0),
    "A.Hand": (-10, 0, 0),
    "Head": (-4, 0, 0),
}

# Captions: per kind several paraphrases; the third (index HELD_OUT_PARAPHRASE) of each kind
# is held out of training (val/test clips use it) so text generalisation can be measured on
# unseen wording. {side} -> "left"/"right", {hand} -> "left hand"/"right hand".
# The paraphrases after the third are more train wordings: two per kind left the text side
# under-determined (a linear probe on pooled MiniLM features, fitted on them, put only half
# of the held-out captions on the right gesture). They were written independently of the
# held-out wordings; tests/data_pkg/test_synthetic.py checks that no train caption shares a five-word
# run with a held-out one of the same gesture.
CAPTION_KINDS = ("intent", "pose", "motion")
HELD_OUT_PARAPHRASE = 2
CAPTIONS_FILE = "captions.json"


def load_captions(specs: list[GestureSpec], path: Any = None) -> dict[str, dict[str, tuple[str, ...]]]:
    """{gesture: {kind: paraphrases}} read from ``path`` (default: the packaged captions.json).

    Raises DataError naming the file when it is not JSON, or when its gestures, kinds or
    paraphrase counts do not match ``specs``, :data:`CAPTION_KINDS` and the held-out index.
    """
    path = path if path is not None else resources.files("proact.data.synthdyad") / CAPTIONS_FILE
    try:
        table = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise DataError(str(path), f"not valid JSON ({e})") from None
    names = [s.name for s in specs]
    if not isinstance(table, dict) or sorted(table) != sorted(names):
        got = sorted(table) if isinstance(table, dict) else type(table).__name__
        raise DataError(str(path), f"gestures {got} do not match the definitions {sorted(names)}")
    out: dict[str, dict[str, tuple[str, ...]]] = {}
    for name in names:
        kinds = table[name]
        if not isinstance(kinds, dict) or tuple(kinds) != CAPTION_KINDS:
            raise DataError(
                str(path), f"{name!r} has caption kinds {list(kinds)}, expected {list(CAPTION_KINDS)}"
            )
        for kind, texts in kinds.items():
            if (
                not isinstance(texts, list)
                or len(texts) <= HELD_OUT_PARAPHRASE
                or not all(isinstance(t, str) and t.strip() for t in texts)
            ):
                raise DataError(
                    str(path),
                    f"{name!r}/{kind}: needs a list of more than {HELD_OUT_PARAPHRASE} "
                    f"non-empty captions (index {HELD_OUT_PARAPHRASE} is held out), "
                    f"got {texts!r}",
                )
        out[name] = {kind: tuple(texts) for kind, texts in kinds.items()}
    return out


_SPECS: list[GestureSpec] = [
    GestureSpec(
        "wave",
        2.6,
        _hold(0.22, 0.8, _WAVE),
        (Osc("A.Elbow", 0, 18, (0.25, 0.78), "sin"),),
        sided=True,
        reps=(2, 4),
    ),
    GestureSpec(
        "nod", 1.6, (), (Osc("Head", 0, -14, (0.1, 0.9)), Osc("Neck", 0, -5, (0.1, 0.9))), reps=(2, 3)
    ),
    GestureSpec(
        "head_shake",
        1.8,
        (),
        (Osc("Head", 2, 22, (0.1, 0.9), "sin"), Osc("Neck", 2, 8, (0.1, 0.9), "sin")),
        reps=(2, 4),
    ),
    GestureSpec("point_left", 2.4, _hold(0.3, 0.75, _POINT_SIDE), side="left"),
    GestureSpec("point_right", 2.4, _hold(0.3, 0.75, _POINT_SIDE), side="right"),
    GestureSpec("palms_up_welcome", 2.6, _hold(0.3, 0.75, _WELCOME)),
    GestureSpec("shrug", 2.0, _hold(0.35, 0.6, _SHRUG)),
    GestureSpec(
        "thumbs_up", 2.2, _hold(0.3, 0.75, _THUMB), (Osc("A.Shoulder", 0, 10, (0.38, 0.62)),), sided=True
    ),
    GestureSpec(
        "beckon",
        2.6,
        _hold(0.25, 0.8, _BECKON),
        (Osc("A.Hand", 0, 45, (0.28, 0.78)), Osc("A.Wrist", 0, 20, (0.28, 0.78))),
        sided=True,
        reps=(2, 4),
    ),
    GestureSpec(
        "stop_palm", 2.2, _hold(0.25, 0.75, _STOP), (Osc("A.Shoulder", 0, 6, (0.25, 0.45)),), sided=True
    ),
    GestureSpec("hand_on_chest", 2.6, _hold(0.35, 0.75, _CHEST), sided=True),
    GestureSpec("raise_both_hands", 2.4, _hold(0.35, 0.7, _RAISE)),
    GestureSpec("clap", 2.4, _hold(0.25, 0.8, _CLAP), (Osc("B.Shoulder", 1, -22, (0.28, 0.8)),), reps=(3, 5)),
    GestureSpec("bow", 2.6, _hold(0.4, 0.6, _BOW)),
    GestureSpec("hand_to_chin", 2.8, _hold(0.35, 0.8, _CHIN), sided=True),
    GestureSpec("point_forward", 2.2, _hold(0.3, 0.75, _POINT_FWD), sided=True),
]
_CAPTIONS = load_captions(_SPECS)
GESTURES: dict[str, GestureSpec] = {s.name: replace(s, captions=_CAPTIONS[s.name]) for s in _SPECS}


def gesture_captions(name: str, side: str | None, heldout: bool) -> list[str]:
    """Captions of one gesture instance: the train paraphrases of every kind, or the
    held-out one of every kind. ``side`` fills {side}/{hand} for one-armed gestures."""
    spec = GESTURES[name]
    side = side or spec.side or "right"
    out = []
    for kind in CAPTION_KINDS:
        texts = spec.captions[kind]
        chosen = (
            [texts[HELD_OUT_PARAPHRASE]]
            if heldout
            else [t for i, t in enumerate(texts) if i != HELD_OUT_PARAPHRASE]
        )
        out += [t.format(side=side, hand=f"{side} hand") for t in chosen]
    return out


def _resolve(ref: str, side: str) -> list[tuple[str, bool]]:
    """Joint reference -> [(joint name, mirrored)] for an active side."""
    act, oth = ("Left", "Right") if side == "left" else ("Right", "Left")
    if ref.startswith("A."):
        return [(act + ref[2:], False)]
    if ref.startswith("O."):
        return [(oth + ref[2:], False)]
    if ref.startswith("B."):
        return [("Left" + ref[2:], False), ("Right" + ref[2:], False)]
    # a centre joint: a right-handed instance is the mirror image, so roll and yaw flip
    return [(ref, side == "right")]


def render_gesture(tr: Tracks, spec: GestureSpec, f0: int, n: int, side: str, amp: float, reps: int) -> None:
    """Add one gesture instance over frames [f0, f0 + n) to the tracks (degrees)."""
    p = (np.arange(n) + 0.5) / n
    sl = slice(f0, f0 + n)
    keys: list[tuple[float, Pose]] = [(0.0, {}), *spec.keys, (1.0, {})]
    refs = sorted({r for _, pose in keys for r in pose})
    for ref in refs:
        vals = np.array([pose.get(ref, (0.0, 0.0, 0.0)) for _, pose in keys], dtype=float)
        times = np.array([k for k, _ in keys])
        curve = np.zeros((n, 3))
        for i in range(len(keys) - 1):
            seg = (p >= times[i]) & (p < times[i + 1])
            w = smoothstep((p[seg] - times[i]) / max(times[i + 1] - times[i], 1e-6))[:, None]
            curve[seg] = vals[i] + w * (vals[i + 1] - vals[i])
        for joint, mirrored in _resolve(ref, side):
            c = curve * amp
            if mirrored:
                c = c * np.array([1.0, -1.0, -1.0])
            tr.deg[sl, tr.index[joint]] += c
    for o in spec.osc:
        v = (p - o.window[0]) / (o.window[1] - o.window[0])
        inside = (v > 0) & (v < 1)
        cycles = o.cycles or reps
        wave = np.zeros(n)
        if o.shape == "sin":
            wave[inside] = np.sin(2 * np.pi * cycles * v[inside]) * np.sin(np.pi * v[inside]) ** 2
        else:
            wave[inside] = 0.5 * (1.0 - np.cos(2 * np.pi * cycles * v[inside]))
        for joint, mirrored in _resolve(o.joint, side):
            sign = -1.0 if mirrored and o.comp in (1, 2) else 1.0
            tr.deg[sl, tr.index[joint], o.comp] += sign * amp * o.amp * wave


def make_gesture_clip(
    seed: int, index: int, name: str, rig: BodyRig, fmt: Any
) -> tuple[np.ndarray, dict[str, Any]]:
    """One 150-frame text-motion clip: idle motion with one instance of gesture ``name``.

    Random variation: speed (0.75-1.3x), amplitude (0.8-1.15x), side for one-armed
    gestures, repetition count, onset. Returns (vectors (150, D), ground truth).
    """
    spec = GESTURES[name]
    rng = np.random.default_rng([int(seed), 0x7E47, int(index)])
    tr = Tracks(rig.skeleton, CLIP_LEN)
    idle_motion(rng, tr, np.arange(CLIP_LEN) / FPS, None)
    speed = float(rng.uniform(0.75, 1.3))
    amp = float(rng.uniform(0.8, 1.15))
    side = spec.side or (str(rng.choice(["left", "right"])) if spec.sided else "right")
    reps = int(rng.integers(spec.reps[0], spec.reps[1] + 1))
    n = int(min(round(spec.duration / speed * FPS), CLIP_LEN - 16))
    f0 = int(rng.integers(6, CLIP_LEN - n - 6 + 1))
    render_gesture(tr, spec, f0, n, side, amp, reps)
    angles = finish_angles(tr, rig)
    truth = {
        "label": name,
        "span": [f0, f0 + n],
        "side": side if (spec.sided or spec.side) else None,
        "speed": round(speed, 3),
        "amplitude": round(amp, 3),
        "reps": reps,
    }
    return angles_to_vectors(rig, angles, tr.root + rig.skeleton.offsets[0], fmt), truth
