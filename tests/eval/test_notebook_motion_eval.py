"""notebooks/motion_eval.ipynb runs top to bottom on an eval run this test makes first
(tiny random models on tiny corpora: the notebook is checked, not the models)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.notebook_run import execute_notebook

NOTEBOOK = Path(__file__).resolve().parents[2] / "notebooks" / "motion_eval.ipynb"


def test_notebook_executes_on_an_eval_run(tmp_path, monkeypatch):
    pytest.importorskip("nbformat")  # skip before the costly set-up, not after it
    pytest.importorskip("nbclient")
    from proact.eval import motion as em
    from proact.training.fixtures import write_tiny_corpus
    from tests.eval.test_eval_motion import make_models

    audio = write_tiny_corpus(tmp_path / "synthdyad", "audio", n_train=4, n_val=1, n_test=3, seed=0)
    text = write_tiny_corpus(tmp_path / "synthdyad_text", "text", n_train=4, n_val=1, n_test=3, seed=1)
    ck = make_models(tmp_path, audio, text)
    run = tmp_path / "run"
    em.evaluate(
        dict(
            em.DEFAULTS,
            ckpt=ck["backbone"],
            controlnet=ck["controlnet"],
            fgd_ae=ck["fgd_ae"],
            retrieval=ck["retrieval"],
            data=audio,
            text_data=text,
            seeds=2,
            steps=1,
            out=run,
            progress=False,
            plot=False,
        )
    )
    monkeypatch.setenv("PROACT_EVAL_MOTION_RUN", str(run))
    monkeypatch.delenv("MPLBACKEND", raising=False)  # the notebook draws inline
    text_out, images = execute_notebook(NOTEBOOK, tmp_path)
    assert "REPORT.md matches results.json" in text_out
    assert "drawn audio rows: ['gt', 'backbone', 'controlnet']" in text_out
    assert "drawn text rows: ['text_gt', 'text_controlnet', 'text_backbone']" in text_out
    assert len(images) >= 4
