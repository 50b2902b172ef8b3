"""The loopback OpenAI-compatible test server (re-exported from the package for tests).

See :mod:`proact.cognitive.llm.loopback` for the knobs (latency, responder, failure modes).
"""

from proact.cognitive.llm.loopback import FAILURE_MODES, LLMTestServer, count_words, schema_instance

__all__ = ["FAILURE_MODES", "LLMTestServer", "count_words", "schema_instance"]
