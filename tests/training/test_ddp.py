"""Training at scale: DDP in 2 CPU processes (gloo), per-rank seeds, per-trainer defaults, and
the accelerator paths that read the device back every n steps instead of every step.

The 2-process tests are ``slow`` (``make test-all``): each starts real ``python -m
proact.train trainer=ddp_cpu`` runs, as a user would. The fast tests compose the trainer
configs and force the every-n-steps paths on the CPU (``flush_every_n_steps``,
``finite_check_every_n_steps``), which an accelerator picks by default.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest
import torch

from proact.errors import TrainingError
from proact.train import train
from proact.training.callbacks import LossHistory, RankTrace
from proact.training.fixtures import compose_train, write_tiny_corpus

REPO = Path(__file__).resolve().parents[2]
N_TRAIN, WINDOWS_PER_CLIP = 20, 2  # 40 windows an epoch: 10 steps of a global batch of 4


@pytest.fixture(scope="module")
def corpora(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("data")
    write_tiny_corpus(root / "synthdyad", "audio", n_train=N_TRAIN, n_val=4, seed=0)
    write_tiny_corpus(root / "synthdyad_text", "text", n_train=12, n_val=4, seed=1)
    return root


def _base(data_dir: Path) -> list[str]:
    return ["debug=fast_dev", f"paths.data_dir={data_dir}", "threads=1", "prepare_missing_data=false"]


# ----- fast: configs ---------------------------------------------------------------------------


def test_trainer_configs_carry_their_own_scale_settings(tmp_path):
    """Each trainer brings its run settings (configs/trainer_run/): the CPU ones 1 thread and
    last.ckpt every 50 steps, the GPU ones torch's threads and every 5000 steps; ddp_cpu is 2
    gloo processes on the CPU, ddp takes num_nodes; the documented time-based checkpoint
    override builds a ModelCheckpoint."""
    from datetime import timedelta

    from hydra.utils import instantiate

    got = {}
    for name in ("cpu", "ddp_cpu", "gpu", "ddp"):
        cfg = compose_train(
            [f"trainer={name}", "trainer.num_nodes=2"] if name == "ddp" else [f"trainer={name}"], tmp_path
        )
        got[name] = (
            cfg.threads,
            cfg.callbacks.last_checkpoint.every_n_train_steps,
            cfg.trainer.accelerator,
            cfg.trainer.get("strategy"),
            cfg.trainer.devices,
            cfg.trainer.get("num_nodes"),
            cfg.trainer.log_every_n_steps,
        )
    assert got == {
        "cpu": (1, 50, "cpu", None, 1, None, 10),
        "ddp_cpu": (1, 50, "cpu", "ddp", 2, 1, 10),
        "gpu": (None, 5000, "gpu", None, 1, None, 50),
        "ddp": (None, 5000, "gpu", "ddp", "auto", 2, 50),
    }
    # an experiment that overrides the trainer gets that trainer's settings too
    cfg = compose_train(["experiment=backbone_paper_gpu"], tmp_path)
    assert (cfg.threads, cfg.callbacks.last_checkpoint.every_n_train_steps) == (None, 5000)
    cfg = compose_train(
        [
            "trainer=gpu",
            "callbacks.last_checkpoint.every_n_train_steps=null",
            "+callbacks.last_checkpoint.train_time_interval._target_=datetime.timedelta",
            "+callbacks.last_checkpoint.train_time_interval.minutes=30",
        ],
        tmp_path,
    )
    ckpt = instantiate(cfg.callbacks.last_checkpoint)
    assert ckpt._train_time_interval == timedelta(minutes=30) and ckpt._every_n_train_steps == 0


# ----- fast: the accelerator's every-n-steps paths, forced on the CPU -------------------------


def test_loss_history_written_every_n_steps_equals_every_step(corpora, tmp_path):
    """Rows buffered on the device and written 3 at a time (and before each checkpoint) give
    the same file as rows written every step; a run of 5 steps checkpointed at step 2 and 4
    leaves no row behind."""
    over = _base(corpora) + ["trainer.max_steps=5", "model.decay=none"]
    train(compose_train(over, tmp_path / "every1"))
    train(compose_train(over + ["callbacks.loss_history.flush_every_n_steps=3"], tmp_path / "every3"))
    a = (tmp_path / "every1" / "loss_history.csv").read_text()
    b = (tmp_path / "every3" / "loss_history.csv").read_text()
    assert [int(r.split(",")[0]) for r in a.splitlines()[1:]] == [0, 1, 2, 3, 4]
    assert a == b


def test_loss_history_flushes_before_a_checkpoint_so_a_killed_run_keeps_its_rows(corpora, tmp_path):
    """Rows kept for 100 steps still reach the file at each checkpoint: SIGKILL at step 5
    after the checkpoint at step 4 leaves rows 0..3 (the rows after it are lost, which a
    resume drops anyway)."""
    run = tmp_path / "run"
    cmd = [
        sys.executable,
        "-m",
        "proact.train",
        *_base(corpora),
        f"hydra.run.dir={run}",
        "trainer.max_steps=8",
        "callbacks.loss_history.flush_every_n_steps=100",
        "+callbacks.kill._target_=proact.training.callbacks.KillAtStep",
        "+callbacks.kill.step=5",
    ]
    out = subprocess.run(
        cmd,
        cwd=REPO,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == -9, out.stderr[-3000:]
    assert [int(r["step"]) for r in LossHistory.read(run / "loss_history.csv")] == [0, 1, 2, 3]
    with pytest.raises(ValueError, match="flush_every_n_steps"):
        LossHistory(str(tmp_path), flush_every_n_steps=0)


def test_deferred_finite_check_names_the_bad_step_and_writes_no_checkpoint_after_it(corpora, tmp_path):
    """finite_check_every_n_steps=4 (what an accelerator does with log_every_n_steps): a NaN
    batch at step 1 is reported as step 1 at the first read, and the checkpoint due at step 2
    is not written (the check settles before every save)."""
    over = _base(corpora) + [
        "trainer.max_steps=8",
        "+model.finite_check_every_n_steps=4",
        "+callbacks.nan._target_=proact.training.callbacks.InjectNaN",
        "+callbacks.nan.step=1",
    ]
    with pytest.raises(TrainingError, match=r"training step 1, batch 1: the loss or an input"):
        train(compose_train(over, tmp_path / "run"))
    assert not (tmp_path / "run" / "checkpoints" / "last.ckpt").exists()


# ----- slow: two processes ----------------------------------------------------------------------


def _proact_train(overrides: list[str], run: Path, timeout: int = 600) -> dict:
    cmd = [
        sys.executable,
        "-m",
        "proact.train",
        *overrides,
        f"hydra.run.dir={run}",
        "+callbacks.trace._target_=proact.training.callbacks.RankTrace",
        f"+callbacks.trace.dirpath={run}",
    ]
    out = subprocess.run(
        cmd,
        cwd=REPO,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert out.returncode == 0, out.stderr[-4000:]
    return json.loads((run / "results.json").read_text())


def _trace(run: Path, rank: int) -> list[dict[str, str]]:
    return RankTrace.read(run / "rank_trace" / f"rank{rank}.csv")


def _windows(rows: list[dict[str, str]], steps: range) -> Counter:
    return Counter(w for r in rows if int(r["step"]) in steps for w in r["clips"].split(";"))


def _ddp(data_dir: Path, *extra: str) -> list[str]:
    # per-rank batch 2: 2 ranks make the global batch 4 of the one-process runs
    return _base(data_dir) + ["trainer=ddp_cpu", "shrink.batch_size=2", *extra]


@pytest.mark.slow
def test_ddp_two_processes_train_like_one_with_the_same_global_batch(corpora, tmp_path):
    """2 gloo processes with batch 2 each vs 1 process with batch 4, 50 steps, same seed.

    What "the same loss" can honestly mean: with per-rank seeds the two runs draw different
    flow times, noise and audio augmentation (and Lightning's distributed sampler orders the
    epoch differently from one process), so step losses are different samples and cannot be
    compared one by one. What must agree is where training gets: the val loss of the final
    weights on one fixed evaluation set (every val window, batch 4, fixed per-batch noise),
    measured in one process for both runs (proact.training.validation.run_val_loss). The
    two must be within 2 % of each other (the issue's target) and that gap must be small
    beside what the 50 steps learned (the same evaluation of the shared initial weights), so
    the check cannot pass on runs that did not train.

    Also here: the distributed sampler splits every epoch between the ranks (half each,
    the union is the one-process epoch: the window list comes from the same data seed), the ranks draw different noise at every step, rank 0 alone writes the
    checkpoint, the model and the reports.
    """
    from proact.training.validation import run_val_loss

    steps = [
        "trainer.max_steps=50",
        "trainer.val_check_interval=50",
        "trainer.limit_val_batches=1.0",
        "model.decay=none",
    ]
    one, two = tmp_path / "one", tmp_path / "two"
    res1 = _proact_train(_base(corpora) + steps + ["initial_validation=true"], one)
    res2 = _proact_train(_ddp(corpora, *steps), two)
    assert res1["global_step"] == res2["global_step"] == 50

    initial = res1["val_loss_initial"]  # 1 process, batch 4, every val window: the fixed evaluation
    l1, l2 = run_val_loss(one, batch_size=4), run_val_loss(two, batch_size=4)
    rel = abs(l2 - l1) / l1
    print(
        f"fixed-eval val loss after 50 steps: 1 process {l1:.4f}, 2 processes {l2:.4f} "
        f"(rel diff {100 * rel:.2f} %); initial weights {initial:.4f}"
    )
    assert rel <= 0.02
    assert initial - max(l1, l2) > 5 * abs(l2 - l1), (
        "the runs did not train enough for the comparison to mean anything"
    )

    t0, t1, ref = _trace(two, 0), _trace(two, 1), _trace(one, 0)
    assert [int(r["step"]) for r in t0] == [int(r["step"]) for r in t1] == list(range(50))
    for epoch in range(5):  # 10 steps an epoch
        span = range(10 * epoch, 10 * epoch + 10)
        w0, w1 = _windows(t0, span), _windows(t1, span)
        assert sum(w0.values()) == sum(w1.values()) == 20
        # as multisets (an epoch may hold one clip twice at the same start by chance): each
        # rank half the epoch and together exactly the epoch, i.e. a split, nothing seen twice
        assert w0 != w1
        assert Counter(w.split(":")[0] for w in (w0 + w1).elements()) == Counter(
            {f"audio-train-{i:03d}": WINDOWS_PER_CLIP for i in range(N_TRAIN)}
        )
        assert w0 + w1 == _windows(ref, span), f"epoch {epoch}: the ranks' union is not the one-process epoch"
    assert all(a["first_draw"] != b["first_draw"] for a, b in zip(t0, t1, strict=True))

    assert sorted(p.name for p in (two / "checkpoints").iterdir()) == ["last.ckpt"]
    ckpt = torch.load(two / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=False)
    assert ckpt["global_step"] == 50
    with (two / "loss_history.csv").open(newline="") as f:
        assert [int(r["step"]) for r in csv.DictReader(f)] == list(range(50))  # one writer


@pytest.mark.slow
def test_ddp_is_reproducible_and_resumes_the_step_count(corpora, tmp_path):
    """Two identical 2-process runs: identical per-rank draws, batches and weights (the
    per-rank seeds are a function of the seed, nothing else). Then one of them continues to
    step 10 under DDP from its last.ckpt: the step count goes on from 6 on both ranks."""
    steps = [
        "trainer.val_check_interval=3",
        "callbacks.last_checkpoint.every_n_train_steps=3",
        "model.decay=none",
    ]
    a, b = tmp_path / "a", tmp_path / "b"
    _proact_train(_ddp(corpora, *steps, "trainer.max_steps=6"), a)
    _proact_train(_ddp(corpora, *steps, "trainer.max_steps=6"), b)
    for rank in (0, 1):
        assert _trace(a, rank) == _trace(b, rank)
    assert _trace(a, 0)[0]["first_draw"] != _trace(a, 1)[0]["first_draw"]
    wa = torch.load(a / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=False)["state_dict"]
    wb = torch.load(b / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=False)["state_dict"]
    assert list(wa) == list(wb) and all(torch.equal(wa[k], wb[k]) for k in wa)

    res = _proact_train(_ddp(corpora, *steps, "trainer.max_steps=10"), a)  # same folder: auto-resume
    assert res["resumed_from"].endswith("last.ckpt") and res["global_step"] == 10
    for rank in (0, 1):
        assert [int(r["step"]) for r in _trace(a, rank)] == list(range(6)) + list(range(6, 10))
    # the every-3-steps checkpointing went on after the resume: last.ckpt is step 9's
    ckpt = torch.load(a / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=False)
    assert ckpt["global_step"] == 9
    with (a / "loss_history.csv").open(newline="") as f:
        assert [int(r["step"]) for r in csv.DictReader(f)] == list(range(10))
