"""Agent motion of a synthdyad session, timed by its conversation.

Beat gestures whose strokes end (joint-speed minimum after a fast downward stroke) exactly
on the agent's stressed-syllable onsets, with amplitude scaling with the syllable's
loudness; a raised "gesture space" posture while speaking; listening behaviour (sway, small
nods timed on its own backchannels and after user phrases) otherwise; breathing and weight
shift always. Angles are smooth (C1) and soft-limited into per-joint ranges
(:data:`proact.data.synthdyad.rig.JOINT_LIMITS_DEG`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from proact.core.constants import FPS
from proact.data.synthdyad.rig import BodyRig, Tracks, finish_angles, smoothstep
from proact.data.synthdyad.speech import Timeline


def _beat_phase(u: np.ndarray) -> np.ndarray:
    """Time warp of one beat cycle, phi(u) with phi'(u) ~ u (1 - u) (1 + 3u).

    The loop speeds up, peaks at u ~ 0.62 (the stroke) and stops dead at u = 1 (the
    stress). Speed grows and decays linearly at the cycle ends, so the speed minimum
    between two cycles sits exactly on the stress even with sway added on top.
    """
    u = np.clip(u, 0.0, 1.0)
    return 1.2 * u**2 + 1.6 * u**3 - 1.8 * u**4


RAMP_UP_S, RAMP_DOWN_S = 0.8, 1.4


@dataclass
class Beat:
    time: float  # stroke end = stressed-syllable onset (s)
    hands: str  # "left" | "right" | "both"
    amplitude: float


def agent_motion(
    rng: np.random.Generator, tl: Timeline, rig: BodyRig, n_frames: int
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Agent motion of a whole session.

    Returns angles (T, J, 3) radians (absolute body-axis angles), root_pos (T, 3) metres and
    ground truth {"beats": [Beat...], "nods": [t...]}.
    """
    sk = rig.skeleton
    tr = Tracks(sk, n_frames)
    t = np.arange(n_frames) / FPS
    idle_motion(rng, tr, t, tl)

    beats: list[Beat] = []
    agent_turns = [(s, e) for who, s, e in tl.turns if who == "agent"]
    for t0, t1 in agent_turns:
        stresses = [
            s
            for p in tl.phrases
            if p.speaker == "agent" and t0 - 1e-9 <= p.start <= t1
            for s in p.syllables
            if s.stressed
        ]
        if not stresses:
            continue
        times = [s.onset for s in stresses]
        # gesture-space posture: ramps up into the first stroke, down after the last. The
        # ramps are slow on purpose: their ends are speed minima too, and a slow approach
        # keeps them too shallow to count as motion beats away from any stress.
        up = smoothstep((t - (times[0] - RAMP_UP_S)) / RAMP_UP_S)
        down = 1.0 - smoothstep((t - (times[-1] + 0.2)) / RAMP_DOWN_S)
        g = np.minimum(up, down)
        posture_amp = rng.uniform(0.8, 1.15)
        for side in ("Left", "Right"):
            tr.add(f"{side}Shoulder", 0, 18 * posture_amp * g)
            tr.add(f"{side}Shoulder", 1, 8 * posture_amp * g)
            tr.add(f"{side}Shoulder", 2, -12 * g)
            tr.add(f"{side}Elbow", 0, 62 * posture_amp * g)
            tr.add(f"{side}Elbow", 2, 35 * g)  # forearms rotated palms-inward/up
        tr.add("Spine", 0, -2.5 * g)
        for k, s in enumerate(stresses):
            start = times[k - 1] if k > 0 else times[0] - 0.55
            if times[k] - start > 1.4:  # a long pause: hold, then a fresh preparation
                start = times[k] - 1.0
            hands = str(rng.choice(["right", "left", "both"], p=[0.45, 0.25, 0.3]))
            # louder stress -> bigger stroke; a short cycle gets a shorter excursion so the
            # hand speed stays human (peak ~2-3 m/s)
            amp = float(np.clip(s.amp / 0.3, 0.5, 1.4) * rng.uniform(0.85, 1.15))
            amp *= float(np.clip((times[k] - start) / 0.6, 0.4, 1.0))
            beats.append(Beat(times[k], hands, amp))
            _beat_cycle(tr, t, start, times[k], hands, amp, rng)

    nods = _listening(rng, tr, t, tl)
    return finish_angles(tr, rig), tr.root + sk.offsets[0], {"beats": beats, "nods": nods}


def _beat_cycle(
    tr: Tracks, t: np.ndarray, t0: float, t1: float, hands: str, amp: float, rng: np.random.Generator
) -> None:
    sel = (t > t0) & (t <= t1)
    if not sel.any():
        return
    phi = _beat_phase((t[sel] - t0) / (t1 - t0))
    # a circle in (lift, lateral) angle space: the hand rises and swings out slowly, then
    # strokes down and in fast, stopping on the stress. Constant curve speed keeps the
    # joint-speed profile single-humped, so the cycle has its only speed minima at the stresses.
    lift = 0.5 * (1.0 - np.cos(2 * np.pi * phi))
    lateral = 0.5 * np.sin(2 * np.pi * phi)
    sides = {"left": ["Left"], "right": ["Right"], "both": ["Left", "Right"]}[hands]
    lat_sign = float(rng.choice([-1.0, 1.0]))
    for side in ("Left", "Right"):
        # the idle hand moves along a little (sympathetic beat), so both arms stop together
        a = amp * (1.0 if side in sides else 0.25)
        # each moving joint gets a lift and a lateral angle of similar reach: the elbow
        # point moves by shoulder flexion + abduction, the hand by elbow lift + humeral twist
        tr.deg[sel, tr.index[f"{side}Shoulder"], 0] += 8 * a * lift
        tr.deg[sel, tr.index[f"{side}Shoulder"], 1] += 11 * a * lateral
        tr.deg[sel, tr.index[f"{side}Elbow"], 0] += 20 * a * lift
        tr.deg[sel, tr.index[f"{side}Shoulder"], 2] += 28 * a * lateral
        tr.deg[sel, tr.index[f"{side}Wrist"], 0] += -8 * a * lift
        tr.deg[sel, tr.index[f"{side}Wrist"], 1] += 9 * a * lateral
    # head and torso beat with the hands: a small lift before, landing on the stress
    tr.deg[sel, tr.index["Head"], 0] += 3.5 * amp * lift
    tr.deg[sel, tr.index["Head"], 1] += 3.5 * amp * lateral * lat_sign
    tr.deg[sel, tr.index["Neck"], 0] += 1.5 * amp * lift
    tr.deg[sel, tr.index["Neck"], 1] += 1.5 * amp * lateral * lat_sign
    tr.deg[sel, tr.index["Chest"], 0] += 1.2 * amp * lift
    tr.deg[sel, tr.index["Chest"], 1] += 1.2 * amp * lateral * lat_sign


def idle_motion(rng: np.random.Generator, tr: Tracks, t: np.ndarray, tl: Timeline | None) -> None:
    """Breathing, postural sway and weight shift, always present (smooth sinusoids)."""

    def sine(freq: tuple[float, float], amp: float) -> np.ndarray:
        return amp * np.sin(2 * np.pi * rng.uniform(*freq) * t + rng.uniform(0, 2 * np.pi))

    breath = np.sin(2 * np.pi * rng.uniform(0.2, 0.3) * t + rng.uniform(0, 2 * np.pi))
    tr.add("UpperChest", 0, 1.0 * breath)
    tr.add("LeftCollar", 1, 0.8 * breath)
    tr.add("RightCollar", 1, 0.8 * breath)
    # listening sways more than speaking: the sway envelope follows the user's turns
    env = np.ones_like(t)
    if tl is not None:
        for who, s, e in tl.turns:
            if who == "user":
                env += 0.6 * (smoothstep((t - s + 0.5) / 0.8) - smoothstep((t - e) / 0.8))
    arm_env = np.ones_like(t)
    if tl is not None:
        for who, s, e in tl.turns:
            if who == "agent":
                arm_env -= smoothstep((t - s + 1.0) / 0.8) - smoothstep((t - e - 0.5) / 0.8)
                env -= 0.5 * (smoothstep((t - s + 1.0) / 0.8) - smoothstep((t - e - 0.5) / 0.8))
        arm_env = np.clip(arm_env, 0.0, 1.0)
        env = np.clip(env, 0.3, None)
    tr.add("Spine", 1, env * sine((0.12, 0.25), 1.5))
    tr.add("Spine", 2, env * sine((0.08, 0.2), 2.0))
    tr.add("Chest", 1, env * sine((0.15, 0.3), 0.8))
    tr.add("Head", 1, env * sine((0.1, 0.2), 2.0))
    tr.add("Head", 2, env * sine((0.05, 0.15), 4.0))
    tr.add("Neck", 0, sine((0.07, 0.15), 1.5))
    shift = sine((0.04, 0.09), 1.0)
    tr.root[:, 0] += 0.012 * shift  # weight shift from foot to foot (m)
    tr.add("Hips", 1, 1.2 * shift)
    for side, sign in (("Left", 1.0), ("Right", -1.0)):
        tr.add(f"{side}Hip", 1, -1.2 * shift * sign)
        tr.add(f"{side}Ankle", 1, 1.2 * shift * sign)
        # arm drift only while not gesturing (the beat posture replaces it)
        tr.add(f"{side}Shoulder", 0, arm_env * sine((0.1, 0.2), 1.5))
        tr.add(f"{side}Elbow", 0, arm_env * sine((0.1, 0.2), 2.0))


def _nod(tr: Tracks, t: np.ndarray, bottom: float, depth: float, dur: float) -> None:
    """A head nod: down, reaching its lowest point at ``bottom``, and back up."""
    u = (t - (bottom - dur / 2)) / dur
    sel = (u > 0) & (u < 1)
    prof = np.sin(np.pi * u[sel]) ** 2  # 0 -> 1 at u = 0.5 -> 0, zero velocity at both ends
    tr.deg[sel, tr.index["Head"], 0] -= depth * prof
    tr.deg[sel, tr.index["Neck"], 0] -= 0.4 * depth * prof


def _listening(rng: np.random.Generator, tr: Tracks, t: np.ndarray, tl: Timeline) -> list[float]:
    """Nods on the agent's own backchannels and after some user phrases."""
    nods: list[float] = []
    for b, who in zip(tl.backchannels, tl.backchannel_speaker, strict=True):
        if who == "agent":
            nods.append(b.onset)
    user_phrases = [p for p in tl.phrases if p.speaker == "user"]
    for p in user_phrases:
        if rng.random() < 0.5:
            cand = p.end + rng.uniform(0.15, 0.35)
            if all(abs(cand - n) > 0.8 for n in nods):
                nods.append(float(cand))
    nods.sort()
    for n in nods:
        _nod(tr, t, n, rng.uniform(6.0, 11.0), rng.uniform(0.45, 0.65))
    return nods
