"""JSON schemas for structured LLM output, in the form OpenAI's strict mode wants.

Every object is closed (no extra properties) and lists all its properties as required.
Servers differ in enforcing ``minimum``/``maximum``, so callers re-validate with the models.
"""

from __future__ import annotations

import copy
from typing import Any

from pydantic import BaseModel


def strict_schema(model: type[BaseModel]) -> dict[str, Any]:
    """The model's JSON schema with every object closed and all properties required."""
    return _strictify(model.model_json_schema())


def _strictify(schema: dict[str, Any]) -> dict[str, Any]:
    """Make every object closed with all properties required (OpenAI strict mode)."""

    def walk(node: Any) -> None:
        if isinstance(node, dict):
            node.pop("title", None)
            node.pop("default", None)
            if node.get("type") == "object" and "properties" in node:
                node["additionalProperties"] = False
                node["required"] = list(node["properties"])
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)

    schema = copy.deepcopy(schema)
    walk(schema)
    return schema
