"""Joint maps: which source joint drives which G1 frame, detected from joint names.

A joint map is ``{robot frame: source joint}`` over the frames of :data:`MAP_FIELDS`
plus ``hip_joints`` (left, right), the two joints whose left-right axis gives the source
pelvis heading. A map without leg frames is an upper-body-only map; its heading then
comes from ``hip_joints`` if given, else from the mapped shoulders.

Presets (:data:`PRESETS`) are detected from the names, case-insensitively, any ``prefix:``
(Mixamo's ``mixamorig:``, MotionBuilder's ``Character1:``) stripped before matching:

==================  ==========================  =============================  ====================================
preset              arm / leg joints            where the names come from      example file name
==================  ==========================  =============================  ====================================
synthetic           {S}Shoulder/Elbow/Hand      proact's synthetic skeleton    ``data/synthdyad`` clips
seg51               {S}Shoulder/Elbow/Finger2   the SeG-51 release layout      ``bvh/<LABEL>-<k>.bvh``
shoulder_elbow      {S}Shoulder/Elbow/Wrist,    20tab/bvh-python's mocapbank   ``mocapbank.bvh``
                    {S}Hip/Knee/Ankle
beat                {S}Arm/ForeArm/Hand,        BEAT/BEAT2 (Axis Neuron):      ``1_wayne_0_1_1.bvh``
                    {S}UpLeg/Leg/Foot           Spine..Spine3, Neck1
lafan1              same                        Ubisoft LAFAN1: Spine2,        ``aiming1_subject1.bvh``
                                                {S}Toe
cmu                 same                        CMU/ASF conversions:           ``12_01.bvh``
                                                LHipJoint, LowerBack, Spine1
mixamo              same                        ``mixamorig:`` prefix          ``Walking.bvh`` (a Mixamo export)
poser               {s}Shldr/ForeArm/Hand,      Poser/DAZ names (hip,          ``01_01.bvh`` (a DAZ-friendly CMU
                    {s}Thigh/Shin/Foot          abdomen, chest, {s}Collar)     conversion), three.js examples
arm_forearm         same as beat                any other file with these      ``AV_8Walk_Meredith.bvh`` (PyMO)
                                                limb names
==================  ==========================  =============================  ====================================

``{S}`` is ``Left``/``Right``, ``{s}`` ``l``/``r``; ``LEFTARM``, ``leftarm`` and
``mixamorig:leftarm`` all match ``LeftArm``. In the ``Arm/ForeArm`` family ``{S}Shoulder``
is the clavicle, in the ``Shoulder/Elbow`` family it is the upper arm; the presence of
``{S}Elbow`` decides. The chest (``torso_link``) is the nearest common ancestor of the two
upper arms, so Spine1 (CMU), Spine2 (LAFAN1, Mixamo), Spine3 (BEAT), chest (Poser) or
Chest2 (SeG, mocapbank) come out without a list per convention.

A skeleton no preset fits gets a :class:`~proact.errors.RetargetError` naming the closest
preset: the one with the fewest differences, each missing joint and a missing required
prefix counting one.

Map files (JSON, or YAML when PyYAML is installed)::

    {"base": "beat",                       # optional: start from a preset
     "pelvis": "Hips", "left_elbow_link": "LeftForeArm", ...,
     "left_knee_link": null,               # null drops a frame (upper-body maps)
     "hip_joints": ["LeftUpLeg", "RightUpLeg"]}
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from proact.errors import ConfigError, RetargetError

# robot frame -> (frame type, position cost, orientation cost). Zero-cost frames are
# chain anchors only (no task).
ROBOT_FRAMES: dict[str, tuple[str, float, float]] = {
    "pelvis": ("body", 2.0, 1.0),  # a task only when the pelvis is tracked
    "torso_link": ("body", 0.0, 1.0),
    "head": ("site", 0.5, 0.0),
    # shoulders: chain anchors only -- their position follows from the torso yaw, and a
    # task adds ~10 % solve time for no change in any frame's error (measured)
    "left_shoulder_roll_link": ("body", 0.0, 0.0),
    "right_shoulder_roll_link": ("body", 0.0, 0.0),
    # with bone-vector tasks (ik_task="bone") each cost weighs one bone's vector; the
    # upper arm as much as the forearm (at 1.0 a lagging upper arm lost the shoulder's
    # speed to the forearm: 21 deg p95 on the CMU walk's T-pose start, 4 at 2.0)
    "left_elbow_link": ("body", 2.0, 0.0),
    "right_elbow_link": ("body", 2.0, 0.0),
    "left_palm": ("site", 2.0, 0.05),
    "right_palm": ("site", 2.0, 0.05),
    "left_hip_roll_link": ("body", 0.0, 0.0),
    "right_hip_roll_link": ("body", 0.0, 0.0),
    "left_knee_link": ("body", 1.0, 0.0),
    "right_knee_link": ("body", 1.0, 0.0),
    # ankle orientation: a soft hint only -- at 0.3 the sole-flat target of a crouch
    # (the foot pitched against a tilted pelvis, beyond the ankle's -0.87..0.52 rad)
    # pulled the whole leg 25 deg off the human thigh on mocapbank.bvh; 0.1 gives 9 deg
    "left_ankle_roll_link": ("body", 1.0, 0.1),
    "right_ankle_roll_link": ("body", 1.0, 0.1),
}
MAP_FIELDS: tuple[str, ...] = tuple(ROBOT_FRAMES)
LEG_FRAMES = tuple(
    f"{s}_{j}" for s in ("left", "right") for j in ("hip_roll_link", "knee_link", "ankle_roll_link")
)
_LIMB_FRAMES = ("shoulder_roll_link", "elbow_link", "palm", "hip_roll_link", "knee_link", "ankle_roll_link")


@dataclass(frozen=True)
class _Preset:
    limbs: tuple[str, str, str, str, str, str]  # shoulder, elbow, palm, hip, knee, ankle ({S})
    signature: tuple[str, ...] = ()  # names (after the prefix) that single this preset out
    prefix: str | None = None  # required prefix (lower case), e.g. "mixamorig"
    pelvis: str = "Hips"
    head: str = "Head"
    sides: tuple[str, str] = ("Left", "Right")  # what {S} stands for


_AF = ("{S}Arm", "{S}ForeArm", "{S}Hand", "{S}UpLeg", "{S}Leg", "{S}Foot")
PRESETS: dict[str, _Preset] = {
    "synthetic": _Preset(
        ("{S}Shoulder", "{S}Elbow", "{S}Hand", "{S}Hip", "{S}Knee", "{S}Ankle"), ("UpperChest",)
    ),
    "seg51": _Preset(
        ("{S}Shoulder", "{S}Elbow", "{S}Finger2", "{S}Hip", "{S}Knee", "{S}Ankle"), ("{S}Finger2",)
    ),
    "shoulder_elbow": _Preset(("{S}Shoulder", "{S}Elbow", "{S}Wrist", "{S}Hip", "{S}Knee", "{S}Ankle")),
    "mixamo": _Preset(_AF, prefix="mixamorig"),
    "beat": _Preset(_AF, ("Spine3", "Neck1")),
    "lafan1": _Preset(_AF, ("Spine2", "{S}Toe")),
    "cmu": _Preset(_AF, ("LowerBack", "Spine1")),
    "poser": _Preset(
        ("{S}Shldr", "{S}ForeArm", "{S}Hand", "{S}Thigh", "{S}Shin", "{S}Foot"),
        ("abdomen", "chest"),
        pelvis="hip",
        head="head",
        sides=("l", "r"),
    ),
    "arm_forearm": _Preset(_AF),
}


@dataclass
class ResolvedMap:
    """A joint map checked against one skeleton.

    Attributes:
        name: the preset name, ``"file:<path>"`` or ``"custom"``.
        joints: robot frame -> source joint (full names, prefix included).
        hip_joints: (left, right) source joints for the heading.
        unmapped: source joints no robot frame reads (listed in reports).
        notes: how the map was found (detection, dropped frames, heading joints).
    """

    name: str
    joints: dict[str, str]
    hip_joints: tuple[str, str]
    unmapped: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def upper_body_only(self) -> bool:
        return not any(f in self.joints for f in LEG_FRAMES)


def _strip(name: str) -> str:
    return name.rsplit(":", 1)[-1]


def _prefix_of(names: list[str]) -> str:
    """The ``prefix:`` every joint name shares ('' when none)."""
    pre = {n.rsplit(":", 1)[0] + ":" if ":" in n else "" for n in names}
    return pre.pop() if len(pre) == 1 else ""


def _common_ancestor(skeleton: Any, a: int, b: int) -> int:
    chain = set(skeleton.chain(a))
    for j in reversed(skeleton.chain(b)):
        if j in chain:
            return j
    return 0


def _try_preset(skeleton: Any, name: str, p: _Preset) -> tuple[dict[str, str] | None, list[str]]:
    """(map, []) when the skeleton has every joint of preset ``p`` (names compared without
    case), else (None, what differs: each missing joint, a missing required prefix)."""
    prefix = _prefix_of(skeleton.names)
    missing = []
    if p.prefix is not None and prefix.rstrip(":").lower() != p.prefix:
        missing.append(f"prefix {p.prefix}:")
    short = {_strip(n).lower(): n for n in skeleton.names}
    left, right = p.sides
    missing += [s.format(S=S) for s in p.signature for S in p.sides if s.format(S=S).lower() not in short]
    m: dict[str, str] = {}
    for fld, want in (("pelvis", p.pelvis), ("head", p.head)):
        if want.lower() in short:
            m[fld] = short[want.lower()]
        else:
            missing.append(want)
    for S, side in ((left, "left"), (right, "right")):
        for frame, pat in zip(_LIMB_FRAMES, p.limbs, strict=True):
            j = pat.format(S=S)
            if j.lower() in short:
                m[f"{side}_{frame}"] = short[j.lower()]
            else:
                missing.append(j)
    if missing:
        return None, sorted(set(missing))
    # in the Arm/ForeArm family a {S}Elbow joint means the names are the other family
    if "ForeArm" in p.limbs[1] and ("leftelbow" in short or "rightelbow" in short):
        return None, ["(has LeftElbow: Shoulder/Elbow naming)"]
    la, ra = skeleton.index(m["left_shoulder_roll_link"]), skeleton.index(m["right_shoulder_roll_link"])
    m["torso_link"] = skeleton.names[_common_ancestor(skeleton, la, ra)]
    if m["torso_link"] == m["pelvis"]:
        return None, ["(arms hang from the root: no chest joint)"]
    return m, []


def detect_joint_map(skeleton: Any) -> str:
    """The name of the first preset (in :data:`PRESETS` order) the skeleton's names fit.

    Raises RetargetError naming the closest preset and the joints it lacks."""
    best, best_missing = None, None
    for name, p in PRESETS.items():
        m, missing = _try_preset(skeleton, name, p)
        if m is not None:
            return name
        if best_missing is None or len(missing) < len(best_missing):
            best, best_missing = name, missing
    raise RetargetError(
        f"source skeleton (joints {skeleton.names[:8]}...) matches no joint-map preset; closest '{best}' "
        f"lacks {best_missing}: pass joint_map=<map.json|yaml> or map.<robot_frame>=<joint> options "
        f"(fields: {', '.join(MAP_FIELDS)}, hip_joints)"
    )


def preset_map(skeleton: Any, name: str) -> dict[str, str]:
    """Preset ``name`` resolved against ``skeleton`` (RetargetError naming missing joints)."""
    if name not in PRESETS:
        raise ConfigError(
            f"unknown joint map preset {name!r}; have {sorted(PRESETS)} (or 'auto', or a map file)"
        )
    m, missing = _try_preset(skeleton, name, PRESETS[name])
    if m is None:
        # the signature only chooses between presets; a named preset needs its joints
        p = PRESETS[name]
        m, missing = _try_preset(skeleton, name, _Preset(p.limbs, (), p.prefix, p.pelvis, p.head, p.sides))
        if m is None:
            raise RetargetError(
                f"source skeleton has no joint(s) {missing} (needed by the joint map '{name}')"
            )
    return m


def load_map_file(path: str | Path) -> dict[str, Any]:
    """A JSON or YAML map file -> dict (ConfigError naming the file and the problem)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"joint map file {p} does not exist")
    text = p.read_text()
    try:
        if p.suffix.lower() in (".yaml", ".yml"):
            try:
                import yaml
            except ImportError:
                raise ConfigError(
                    f"{p}: reading YAML maps needs PyYAML (pip install pyyaml), or write JSON"
                ) from None
            d = yaml.safe_load(text)
        else:
            d = json.loads(text)
    except (json.JSONDecodeError, ValueError) as exc:
        raise ConfigError(
            f"joint map file {p} is not valid {p.suffix.lstrip('.') or 'JSON'}: {exc}"
        ) from None
    if not isinstance(d, dict):
        raise ConfigError(
            f"joint map file {p} must hold a mapping robot_frame -> joint, got {type(d).__name__}"
        )
    return d


def parse_map_arg(value: Any) -> str | dict[str, Any]:
    """A CLI ``joint_map=`` value: 'auto', a preset name, a map file path, or an inline
    JSON mapping. Python-style quotes (``{'pelvis': 'Hips'}``) are a ConfigError, not a
    preset lookup."""
    if isinstance(value, dict):
        return value
    s = str(value).strip()
    if s.startswith("{") or s.startswith("["):
        try:
            d = json.loads(s)
        except json.JSONDecodeError as exc:
            hint = " (use JSON double quotes, not Python's single quotes)" if "'" in s else ""
            raise ConfigError(f"joint_map={s!r} is not a JSON mapping{hint}: {exc}") from None
        if not isinstance(d, dict):
            raise ConfigError(f"joint_map={s!r} must be a JSON object robot_frame -> joint")
        return d
    if s.lower().endswith((".json", ".yaml", ".yml")):
        return {"file": s}
    if s != "auto" and s not in PRESETS:
        raise ConfigError(
            f"joint_map={s!r} is neither 'auto', a preset ({', '.join(PRESETS)}) nor a .json/.yaml file"
        )
    return s


def resolve_joint_map(
    skeleton: Any, joint_map: str | dict[str, Any] = "auto", hip_joints: tuple[str, str] | list[str] | None = None,
    overrides: dict[str, str | None] | None = None,
) -> ResolvedMap:  # fmt: skip
    """Resolve ``joint_map`` ('auto', preset, ``{"file": path}`` or a mapping with an
    optional ``base``) plus per-field ``overrides`` (None drops a frame) on ``skeleton``."""
    notes: list[str] = []
    spec: dict[str, Any]
    if isinstance(joint_map, str):
        name = detect_joint_map(skeleton) if joint_map == "auto" else joint_map
        if joint_map == "auto":
            notes.append(f"preset '{name}' detected from the joint names")
        spec = {"base": name}
    else:
        spec = dict(joint_map)
        name = "custom"
        if "file" in spec:
            path = spec.pop("file")
            spec = load_map_file(path) | spec
            name = f"file:{path}"
    base = spec.pop("base", None)
    hips_spec = spec.pop("hip_joints", None)
    joints: dict[str, str] = {}
    if base is not None:
        joints = preset_map(skeleton, str(base))
        if name == "custom":
            name = f"{base}+custom"
        elif name.startswith("file:"):
            name = f"{name} (base {base})"
        else:
            name = str(base)
    unknown = sorted(set(spec) - set(MAP_FIELDS))
    if unknown:
        raise ConfigError(
            f"joint_map names unknown robot frames {unknown}; known: {', '.join(MAP_FIELDS)}, hip_joints, base"
        )
    for f, j in list(spec.items()) + list((overrides or {}).items()):
        if f not in MAP_FIELDS:
            raise ConfigError(f"map.{f}: unknown robot frame; known: {', '.join(MAP_FIELDS)}")
        if j is None or str(j).lower() in ("", "none", "null"):
            joints.pop(f, None)
            notes.append(f"{f} dropped")
        else:
            joints[f] = str(j)
    if "pelvis" not in joints:
        raise ConfigError("joint_map must map 'pelvis' (the chain root)")
    missing = sorted({j for j in joints.values() if j not in skeleton.names})
    if missing:
        raise RetargetError(f"source skeleton has no joint(s) {missing} (needed by the joint map '{name}')")
    hips = hip_joints if hip_joints is not None else hips_spec
    if hips is not None:
        hips = tuple(hips)
        if len(hips) != 2:
            raise ConfigError(f"hip_joints must be (left, right), got {hips!r}")
    elif "left_hip_roll_link" in joints and "right_hip_roll_link" in joints:
        hips = (joints["left_hip_roll_link"], joints["right_hip_roll_link"])
    elif "left_shoulder_roll_link" in joints and "right_shoulder_roll_link" in joints:
        hips = (joints["left_shoulder_roll_link"], joints["right_shoulder_roll_link"])
        notes.append(f"no hips mapped: heading from the shoulders {hips}")
    else:
        raise ConfigError("map without hip or shoulder joints: set hip_joints=(left, right) for the heading")
    for h in hips:
        if h not in skeleton.names:
            raise RetargetError(f"source skeleton has no joint '{h}' (hip_joints)")
    used = set(joints.values()) | set(hips)
    # joints between mapped ones (spine, collar) are read through FK; list only the rest
    below = set()
    for j in used:
        below.update(skeleton.chain(j))
    unmapped = [n for i, n in enumerate(skeleton.names) if i not in below]
    return ResolvedMap(name, joints, (str(hips[0]), str(hips[1])), unmapped, notes)
