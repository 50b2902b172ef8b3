"""SeG loader, label->file quirks, prepare script and the re-annotation pipeline, on
files this test writes in the documented layout (no SeG data is used)."""

from __future__ import annotations

import asyncio
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from proact.cli import load_defaults
from proact.data import seg as S
from proact.data.bvh.clip import BVHMotion
from proact.data.bvh.parse import parse_hierarchy
from proact.data.bvh.write import write_bvh
from proact.errors import DataError
from proact.motion.skeleton import seg51_bvh_header

REPO = Path(__file__).resolve().parents[2]
LABELS = ["ARM FLEX [1]", "Don't know, maybe [2]", "Wave-Hello [3]", "POINT LEFT [4]"]
FILES = [
    "ARM_FLEX-1",
    "ARM_FLEX-3",
    "ARM_FLEX-4",
    "Dont_know_maybe-2",
    "Wave_Hello",
    "POINT_LEFT-1",
    "STRAY-1",
]


def _bvh(path: Path, frames: int, seed: int) -> None:
    sk, channels = parse_hierarchy(seg51_bvh_header())
    n = sum(len(c) for c in channels)
    rng = np.random.default_rng(seed)
    data = np.zeros((frames, n))
    data[:, 1] = 89.5  # Hips height in cm
    t = np.arange(frames)[:, None] / 60
    data[:, 3:] = 20 * np.sin(2 * np.pi * 0.5 * t + rng.uniform(0, 6, size=n - 3)) * rng.uniform(0, 1, n - 3)
    write_bvh(path, BVHMotion(sk, channels, 1 / 60, data))


def _sheet(path: Path, labels: list[str]) -> None:
    import openpyxl

    wb = openpyxl.Workbook()
    ws = wb.active
    ws.append(["SeG gesture list"])
    ws.append(["notes row"])
    ws.append(list(S.COLUMNS))
    for i, lab in enumerate(labels):
        side = "with the left hand" if "LEFT" in lab else "with both hands"
        ws.append([f"{i + 1:04d}", "src", lab, f"Moves the arms {side}", "agreement", "I see."])
    wb.save(path)


@pytest.fixture(scope="module")
def seg_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("SeG")
    for i, f in enumerate(FILES):
        _bvh(d / f"{f}.bvh", frames=240 if i % 2 else 400, seed=i)  # 4 s and 6.7 s at 60 fps
    _sheet(d / "SeG_list.xlsx", LABELS)
    return d


def test_label_to_stem_quirks() -> None:
    assert S.label_to_stem("ARM FLEX [1]") == "ARM_FLEX"
    assert S.label_to_stem("Don't know, maybe [2]") == "Dont_know_maybe"
    assert S.label_to_stem("Wave-Hello [3]") == "Wave_Hello"


def test_sheet_and_file_matching(seg_dir: Path) -> None:
    entries, unclaimed = S.match_files(S.read_sheet(seg_dir / "SeG_list.xlsx"), seg_dir)
    files = {e.stem: [f.stem for f in e.files] for e in entries}
    assert files["ARM_FLEX"] == ["ARM_FLEX-1", "ARM_FLEX-3", "ARM_FLEX-4"]  # non-contiguous k
    assert files["Wave_Hello"] == ["Wave_Hello"]  # a file without suffix
    assert [f.stem for f in unclaimed] == ["STRAY-1"]
    assert entries[0].row == 4 and entries[0].index == "0001"


def test_prepare_seg_writes_text_motion_clips(seg_dir: Path, tmp_path: Path) -> None:
    spec = importlib.util.spec_from_file_location("prep_seg", REPO / "data_prep/prepare_seg.py")
    prep = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(prep)
    cache = tmp_path / "caps.jsonl"
    cache.write_text(
        json.dumps(
            {
                "clip_id": "ARM_FLEX-1",
                "captions": {
                    "intent": "The person flexes to show strength.",
                    "pose": "The person holds both arms bent.",
                    "motion": "The person bends both elbows upward.",
                },
            }
        )
        + "\n"
    )
    m = prep.main([f"src={seg_dir}", f"out={tmp_path / 'seg'}", f"captions={cache}"])
    clips = {c["id"]: c for c in m["clips"]}
    # 400 frames at 60 fps -> 200 at 30 fps -> two 150-frame windows (the second end-aligned)
    assert {"ARM_FLEX-1_00", "ARM_FLEX-1_01"} <= set(clips)
    # 240 frames at 60 fps -> 120 at 30 fps -> one window padded by holding the last pose
    assert "ARM_FLEX-3_01" not in clips and clips["ARM_FLEX-3_00"]["meta"]["padded_frames"] == 30
    assert "Dont_know_maybe-2_00" in clips
    assert clips["ARM_FLEX-1_00"]["captions"][0] == "The person flexes to show strength."
    assert clips["Wave_Hello_00"]["meta"]["caption_source"] == "sheet"
    assert m["motion_format"]["dim"] == 51 * 3 + 6 and m["audio"] == "gaussian_noise"
    assert {c["split"] for c in m["clips"] if c["label"] == "ARM_FLEX"} == {"train", "val", "test"}
    summary = json.loads((tmp_path / "seg" / "prepare_summary.json").read_text())
    assert summary["unclaimed_files"] == ["STRAY-1.bvh"] and summary["captions_from_annotation"] == 1


def test_bad_sheets_name_file_and_row(tmp_path: Path) -> None:
    bad = tmp_path / "SeG_list.xlsx"
    bad.write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(DataError, match=r"SeG_list\.xlsx: not a readable xlsx"):
        S.read_sheet(bad)
    import openpyxl

    wb = openpyxl.Workbook()
    ws = wb.active
    ws.append(["n"])
    ws.append(["n"])
    ws.append(list(S.COLUMNS))
    ws.append(["0001", "src", None, "d", "m", "e"])
    wb.save(bad)
    with pytest.raises(DataError, match="row 4: empty Label"):
        S.read_sheet(bad)


# ---------------------------------------------------------------- re-annotation


def test_caption_validation_rules() -> None:
    from proact.data.annotate import check_captions

    good = {
        "intent": "The person greets someone",
        "pose": "The individual raises the right hand.",
        "motion": "The person waves the right hand side to side.",
    }
    assert check_captions(good, lateral=True)["intent"].endswith(".")
    with pytest.raises(ValueError, match="more than one sentence"):
        check_captions(good | {"pose": "The person stands. Then waves."}, lateral=False)
    with pytest.raises(ValueError, match="must start with"):
        check_captions(good | {"intent": "A man greets."}, lateral=False)
    with pytest.raises(ValueError, match="left or right"):
        check_captions(
            good | {"pose": "The person raises a hand.", "motion": "The person waves."}, lateral=True
        )


def test_annotation_validates_retries_resumes_and_counts_tokens(
    seg_dir: Path, tmp_path: Path, monkeypatch
) -> None:
    from tests.llm_server import LLMTestServer

    spec = importlib.util.spec_from_file_location("annot", REPO / "data_prep/annotate_seg.py")
    annot = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(annot)
    calls = {"n": 0}

    def responder(body):
        calls["n"] += 1
        if calls["n"] == 1:  # the first answer breaks the one-sentence rule: must be retried
            return {
                "intent": "The person agrees. Strongly.",
                "pose": "The person stands.",
                "motion": "The person moves.",
            }
        return {
            "intent": "The person signals agreement.",
            "pose": "The person lifts the left arm.",
            "motion": "The person raises the left arm and lowers it.",
        }

    monkeypatch.setenv("PROACT_TEST_KEY", "sk-secret-annot-123")
    out = tmp_path / "caps.jsonl"
    with LLMTestServer(responder=responder) as srv:
        cfg = dict(
            load_defaults("data_prep/annotate_seg"),
            src=str(seg_dir),
            out=str(out),
            base_url=srv.url,
            model="vlm",
            api_key_env="PROACT_TEST_KEY",
            frames=2,
            limit=2,
            concurrency=1,
        )
        first = asyncio.run(annot.run(cfg))
        assert first["done"] == 2 and first["rejected_answers"] == 1 and first["prompt_tokens"] > 0
        assert len(srv.requests) == 3
        img = srv.requests[0]["body"]["messages"][1]["content"][1]["image_url"]["url"]
        assert img.startswith("data:image/jpeg;base64,")
        # an interrupted run resumes: the two finished clips are not paid for again
        cfg["limit"] = 4
        second = asyncio.run(annot.run(cfg))
        assert second["skipped_cached"] == 2 and second["done"] == 2 and len(srv.requests) == 5
    recs = [json.loads(line) for line in out.read_text().splitlines()]
    assert len({r["clip_id"] for r in recs}) == 4
    for f in tmp_path.iterdir():
        assert "sk-secret-annot-123" not in f.read_text(errors="ignore")
    assert S.load_captions(out)["ARM_FLEX-1"]["pose"] == "The person lifts the left arm."


def test_prepare_seg_cli_on_a_zero_frame_file_is_one_error_line(seg_dir: Path, tmp_path: Path) -> None:
    import os
    import shutil
    import subprocess
    import sys

    src = tmp_path / "SeG"
    shutil.copytree(seg_dir, src)
    bad = src / "ARM_FLEX-3.bvh"
    head = bad.read_text().split("MOTION")[0]
    bad.write_text(head + "MOTION\nFrames: 0\nFrame Time: 0.016667\n")
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, str(REPO / "data_prep/prepare_seg.py"), f"src={src}", f"out={out}"],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("error: ")]
    assert errors == [
        f"error: {bad}: bvh_to_vectors needs at least 1 frame(s) of motion, but the file has 0 (Frames: 0)"
    ], proc.stderr
    assert not (out / "manifest.json").exists()
