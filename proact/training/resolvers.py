"""OmegaConf resolvers through which the training configs read values from the data.

``configs/model/*.yaml`` say where a number comes from instead of leaving it to Python to
fill in:

* ``${data_info:motion_dim}`` (also ``audio_dim``, ``motion_format``): from the manifest of
  the first corpus the ``data`` config reads (:func:`proact.training.data.corpus_dims`);
* ``${core:AUDIO_DIM}`` (any name of :mod:`proact.core.constants`): a value every layer shares,
  registered by :func:`proact.cli.register_core_resolver` (the CLI defaults use the same one);
* ``${backbone_net:${.backbone_ckpt}}``: the ``build_dit`` arguments stored in a trained
  backbone's checkpoint, so a ControlNet's base has exactly the backbone's architecture.
* ``${backbone_sampling:${backbone_ckpt}}``: that checkpoint's sampling defaults.

:func:`resolve_config` resolves a composed config once, after the corpora exist.
"""

from __future__ import annotations

from typing import Any

from proact.cli import register_core_resolver
from proact.core.export import read_export
from proact.errors import ConfigError, ProactError
from proact.training.nets import backbone_net_config

DATA_INFO_KEYS = ("motion_dim", "audio_dim", "motion_format", "labels")


def _first_corpus(root_cfg: Any) -> dict:
    from omegaconf import OmegaConf

    from proact.training.data import corpus_dims, iter_roots  # imports lightning

    roots = list(iter_roots(OmegaConf.to_container(root_cfg.data, resolve=True)))
    if not roots:
        raise ConfigError("data config names no corpus 'root'")
    return corpus_dims(roots[0])


def data_info(key: str, _root_: Any) -> Any:
    """``${data_info:<key>}``: ``motion_dim``, ``audio_dim``, ``motion_format`` or ``labels``
    (the train clips' distinct non-empty labels, sorted) of the data."""
    if key not in DATA_INFO_KEYS:
        raise ConfigError(f"${{data_info:{key}}}: unknown key, use one of {', '.join(DATA_INFO_KEYS)}")
    return _first_corpus(_root_)[key]


def backbone_net(backbone_ckpt: str | None, _root_: Any) -> dict:
    """``${backbone_net:<checkpoint>}``: the backbone's ``build_dit`` arguments (plain dict)."""
    if not backbone_ckpt:
        raise ConfigError(
            f"stage={_root_.get('stage')} needs a trained backbone: add backbone_ckpt=<run folder, "
            "model.pt or last.ckpt of a `python -m proact.train` (stage=backbone) run>"
        )
    return backbone_net_config(str(backbone_ckpt), motion_dim=_first_corpus(_root_)["motion_dim"])


def backbone_sampling(backbone_ckpt: str | None) -> dict:
    """``${backbone_sampling:<checkpoint>}``: the backbone's sampling defaults (its audio
    guidance and seam blend), carried into a ControlNet's model.pt: the audio guidance for the
    chunks it runs without intention, the seam blend for every chunk."""
    if not backbone_ckpt:
        return {}
    return dict(read_export(str(backbone_ckpt))["config"].get("sampling") or {})


def register_resolvers() -> None:
    """Register ``core`` (:func:`proact.cli.register_core_resolver`), ``data_info``,
    ``backbone_net`` and ``backbone_sampling`` with OmegaConf (idempotent)."""
    from omegaconf import OmegaConf

    register_core_resolver()
    for name, fn in (
        ("data_info", data_info),
        ("backbone_net", backbone_net),
        ("backbone_sampling", backbone_sampling),
    ):
        if not OmegaConf.has_resolver(name):
            OmegaConf.register_new_resolver(name, fn)


def resolve_config(cfg: Any) -> Any:
    """A fully resolved copy of ``cfg`` (a DictConfig): every interpolation evaluated once.

    OmegaConf wraps an exception raised inside a resolver (and drops the explicit cause
    unless ``OC_CAUSE=1``, so the implicit context is followed too); a :class:`ProactError`
    (a missing backbone checkpoint, a broken manifest) is re-raised as itself so the message
    names the file and the problem.
    """
    from omegaconf import OmegaConf
    from omegaconf.errors import InterpolationResolutionError

    register_resolvers()
    try:
        return OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    except InterpolationResolutionError as exc:
        cause: BaseException | None = exc
        while cause is not None and not isinstance(cause, ProactError):
            cause = cause.__cause__ or cause.__context__
        if cause is not None:
            raise cause from exc
        raise
