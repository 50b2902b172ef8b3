"""Feature look-ahead as a recorded property: the corpus manifest, training's corpus check
and the config default (issue 15). The checkpoint and runtime side: test_runtime_loop.py."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

pytest.importorskip("librosa")

from proact.audio.layout import feature_config  # noqa: E402
from proact.core.constants import CONFIG_DIR, DEFAULT_TEMPOGRAM  # noqa: E402
from proact.errors import ConfigError, DataError  # noqa: E402


@pytest.fixture(scope="module")
def centred_corpus(tmp_path_factory) -> Path:
    from proact.data.synthdyad import build_synthdyad

    root = tmp_path_factory.mktemp("data") / "synthdyad"
    build_synthdyad(root, n_clips=2, n_export=0, progress=False, tempogram="centered")
    return root


def test_manifest_records_the_features_and_training_refuses_another_mode(centred_corpus) -> None:
    pytest.importorskip("lightning")
    from proact.training.data import corpus_dims, ensure_corpora

    man = json.loads((centred_corpus / "manifest.json").read_text())
    assert man["config"]["features"] == feature_config("centered")
    assert corpus_dims(centred_corpus)["features"]["tempogram"] == "centered"
    data_cfg = {"root": str(centred_corpus)}
    assert ensure_corpora(data_cfg, False, 0, tempogram="centered")["features"] == feature_config("centered")
    with pytest.raises(DataError, match=r"manifest\.json.*tempogram='centered'.*tempogram='causal'"):
        ensure_corpora(data_cfg, False, 0, tempogram="causal")


def test_prepare_synthetic_takes_the_mode_and_rebuilds_on_a_change(centred_corpus) -> None:
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "data_prep"))
    import prepare_synthetic as ps

    assert ps.parse_args([])["tempogram"] == DEFAULT_TEMPOGRAM == "causal"
    with pytest.raises(ConfigError, match="tempogram='full'"):
        ps.parse_args(["tempogram=full"])
    want = {"corpus": "synthdyad", "seed": 0, "n_clips": 2}
    # the same corpus is up to date for its own features and stale for the other mode
    assert ps._up_to_date(centred_corpus, {**want, "features": feature_config("centered")})
    assert not ps._up_to_date(centred_corpus, {**want, "features": feature_config("causal")})


def test_train_config_default_is_the_core_default() -> None:
    from omegaconf import OmegaConf

    from proact.training.resolvers import register_resolvers

    register_resolvers()
    raw = yaml.safe_load((CONFIG_DIR / "train.yaml").read_text())["tempogram"]
    assert raw == "${core:DEFAULT_TEMPOGRAM}"  # named, not repeated
    assert OmegaConf.create({"tempogram": raw}).tempogram == DEFAULT_TEMPOGRAM


def test_train_records_the_corpus_features_in_model_pt_and_refuses_a_mismatch(tmp_path) -> None:
    torch = pytest.importorskip("torch")
    from proact.train import train
    from proact.training.fixtures import compose_train, write_tiny_data_dir

    data = write_tiny_data_dir(tmp_path / "data", audio=(8, 4), text=(4, 4))
    base = ["debug=fast_dev", f"paths.data_dir={data}", "threads=1", "prepare_missing_data=false"]
    # a corpus without a record (built before manifests carried one): the model claims nothing
    train(compose_train(base, tmp_path / "unrecorded"))
    raw = torch.load(tmp_path / "unrecorded" / "model.pt", map_location="cpu", weights_only=True)
    assert raw["config"]["features"] is None
    # the same corpus recording centred features: the model records them, a causal run is refused
    man_path = data / "synthdyad" / "manifest.json"
    man = json.loads(man_path.read_text())
    man.setdefault("config", {})["features"] = feature_config("centered")
    man_path.write_text(json.dumps(man))
    train(compose_train([*base, "tempogram=centered"], tmp_path / "centred"))
    raw = torch.load(tmp_path / "centred" / "model.pt", map_location="cpu", weights_only=True)
    assert raw["config"]["features"] == feature_config("centered")
    with pytest.raises(DataError, match="tempogram='centered'.*tempogram='causal'"):
        train(compose_train(base, tmp_path / "causal"))
