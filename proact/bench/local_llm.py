"""``llm=local_gguf``: ProActBench against a real local model, one command.

``python -m proact.bench proactbench llm=local_gguf [gguf=PATH] [n_ctx=4096] [llm_threads=1]``
starts :class:`~proact.cognitive.llm.gguf.GGUFServer` (llama.cpp's OpenAI-compatible server on
loopback, the ``local-llm`` extra), replays the suite through the ordinary OpenAI backend
against it, and stops the server, also on an error. Nothing else differs from a remote model:
the same backend code, retries, cassettes, scoring and logs.

* The schema reaches the server as ``{"type": "json_object", "schema": ...}``, which llama.cpp
  compiles to a grammar: every sampled token keeps the output inside the planner's schema.
  :func:`check_grammar` refuses a schema the converter cannot express *before* the run (the
  server would otherwise fall back to plain JSON without a word). What still fails to parse
  or validate is a decision failure, as for any model.
* SmolLM2's chat template takes a message's content as one string, so text parts are joined
  (``content=text``); the bench sends no images (its frames are captions).
* The server answers one request at a time, so trials run one after another
  (``concurrency`` is forced to 1): otherwise queued requests would time out and the
  per-cycle latency would be queueing, not the model.
* The log header's ``backend`` names the weights file, its size and sha256, and ``n_ctx``.
* A cassette recorded against it is keyed by ``local_gguf:sha256:<weights>`` instead of the
  server's URL, whose port is new every run: a later ``cassette_mode=replay`` run (or a strict
  replay) finds the same entries.
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from proact.cognitive.llm.gguf import GGUFServer, model_file
from proact.errors import ConfigError

KIND = "local_gguf"


def check_grammar(schema: dict[str, Any], name: str) -> None:
    """ConfigError when llama.cpp cannot turn ``schema`` into a grammar (no silent fallback)."""
    from llama_cpp.llama_grammar import json_schema_to_gbnf

    try:
        json_schema_to_gbnf(json.dumps(schema))
    except Exception as exc:  # the converter raises plain exceptions on unsupported constructs
        raise ConfigError(f"the {name} schema cannot be compiled to a llama.cpp grammar: {exc}") from exc


def planner_schemas() -> dict[str, dict[str, Any]]:
    """Every schema the Cognitive System sends, by name."""
    from proact.cognitive.memory import memory_schema
    from proact.cognitive.plan import plan_schema

    return {
        "memory_bank": memory_schema(),
        "behavior_plan": plan_schema(True),
        "behavior_plan_no_scores": plan_schema(False),
    }


@contextlib.contextmanager
def local_gguf(args: dict[str, Any], out: Path) -> Iterator[tuple[dict[str, Any], dict[str, Any]]]:
    """Start the server for ``args`` and yield (backend config, log-header fields); stop it after."""
    if int(args["n_ctx"]) < 256:
        raise ConfigError(f"n_ctx must be >= 256, got {args['n_ctx']}")
    model = model_file(args["gguf"])
    server = GGUFServer(
        model, log_path=out / "llm_server.log", n_ctx=int(args["n_ctx"]), n_threads=int(args["llm_threads"])
    )
    for name, schema in planner_schemas().items():
        check_grammar(schema, name)
    with server:
        cfg = {
            "kind": "openai",
            "model": server.alias,
            "base_url": server.base_url,
            "timeout_s": float(args["timeout_s"]),
            "response_format": "json_object_schema",
            "content": "text",
        }
        # the cassette key names the weights, not the port this run happened to get
        header = {
            **model.describe(),
            "server": "llama_cpp.server",
            "n_ctx": server.n_ctx,
            "llm_threads": server.n_threads,
            "endpoint": f"{KIND}:sha256:{model.sha256}",
        }
        yield cfg, header
