"""A real OpenAI-compatible chat-completions server on 127.0.0.1 for tests and benchmarks.

It runs ``http.server.ThreadingHTTPServer`` in a daemon thread (one thread per request, so
concurrent calls overlap exactly as they would against a real server) and answers
``POST /v1/chat/completions``. Nothing is mocked on the client side: the openai SDK, its
HTTP stack, timeouts and retries all run for real.

It lives in the package (not only under tests/) so that ``python -m proact.eval speed
suite=cognitive`` and the ProActBench tests can start it too; ``tests/llm_server.py``
re-exports it.

Usage::

    with LLMTestServer(latency={"memory_bank": 0.3, "behavior_plan": 0.5}) as srv:
        backend = OpenAIBackend(model="test", base_url=srv.url, ...)
        srv.fail_next("429", retry_after=0.2)       # the next request gets a 429
        ...
        srv.requests                                  # every received body + headers

Knobs:
  * ``latency``: seconds before answering; a float, a dict keyed by the request's
    ``response_format.json_schema.name`` (key "*" = default) or ``callable(body) -> float``.
  * ``responder``: ``callable(body) -> dict | str`` giving the assistant content (a dict is
    JSON-encoded). Default: :func:`schema_instance` of the request's JSON schema, i.e. a
    minimal valid object (integers at their minimum, strings "ok.").
  * failure modes, consumed one per request in FIFO order (optionally only for one schema
    name): "timeout" (hang ``hang_s`` before answering), "429" (with a Retry-After header),
    "500", "malformed_json" (content that is not JSON), "out_of_range" (every bounded
    integer set above its maximum), "empty" (empty content), "disconnect" (close the socket).
  * usage: ``prompt_tokens`` counts the tokens of every text part of the messages plus
    ``image_tokens`` per image; ``completion_tokens`` those of the content. ``tokenizer``
    "words" (default) counts whitespace-separated words, a tokenizer-free proxy that is
    deterministic and proportional to prompt size; a bpe-openai encoding name
    ("o200k_base", "cl100k_base") counts real BPE tokens offline.
  * ``n_ctx``: a context window; a request whose prompt tokens plus ``max_tokens`` exceed it
    gets the 400 ``context_length_exceeded`` answer that llama.cpp's server gives.
"""

from __future__ import annotations

import json
import socket
import threading
import time
from collections import Counter, deque
from collections.abc import Callable
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

FAILURE_MODES = ("timeout", "429", "500", "malformed_json", "out_of_range", "empty", "disconnect")


def _resolve(node: dict[str, Any], root: dict[str, Any]) -> dict[str, Any]:
    while "$ref" in node:
        ref = node["$ref"]
        if not ref.startswith("#/"):
            raise ValueError(f"unsupported $ref {ref}")
        target: Any = root
        for part in ref[2:].split("/"):
            target = target[part]
        node = target
    return node


def schema_instance(schema: dict[str, Any] | None, root: dict[str, Any] | None = None) -> Any:
    """A minimal instance of a JSON schema (deterministic)."""
    if schema is None:
        return {}
    root = root if root is not None else schema
    node = _resolve(schema, root)
    if "enum" in node:
        return node["enum"][0]
    if "const" in node:
        return node["const"]
    for key in ("anyOf", "oneOf"):
        if key in node:
            options = [o for o in node[key] if _resolve(o, root).get("type") != "null"]
            return schema_instance((options or node[key])[0], root)
    kind = node.get("type")
    if isinstance(kind, list):
        kind = next((k for k in kind if k != "null"), "null")
    if kind == "object" or "properties" in node:
        return {k: schema_instance(v, root) for k, v in node.get("properties", {}).items()}
    if kind == "array":
        return []
    if kind == "integer":
        return int(node.get("minimum", 0))
    if kind == "number":
        return float(node.get("minimum", 0.0))
    if kind == "boolean":
        return False
    if kind == "string":
        return "ok."
    return None


def _break_bounds(value: Any, schema: dict[str, Any], root: dict[str, Any]) -> Any:
    node = _resolve(schema, root)
    if isinstance(value, dict):
        props = node.get("properties", {})
        return {k: _break_bounds(v, props.get(k, {}), root) for k, v in value.items()}
    if isinstance(value, bool):
        return value
    if isinstance(value, int) and "maximum" in node:
        return int(node["maximum"]) + 4
    return value


def count_words(text: str) -> int:
    return len(text.split())


class LLMTestServer:
    """See the module docstring."""

    def __init__(
        self,
        latency: float | dict[str, float] | Callable[[dict[str, Any]], float] = 0.0,
        responder: Callable[[dict[str, Any]], dict[str, Any] | str] | None = None,
        hang_s: float = 5.0,
        image_tokens: int = 85,
        model: str = "loopback-test",
        tokenizer: str = "words",
        n_ctx: int | None = None,
    ) -> None:
        self.latency = latency
        self.n_ctx = n_ctx
        self.responder = responder
        self.hang_s = hang_s
        self.image_tokens = image_tokens
        self.model = model
        self.tokenizer = tokenizer
        self._encoding: Any = None
        if tokenizer != "words":
            try:
                import bpe_openai
            except ImportError as exc:
                raise ValueError(
                    f"tokenizer {tokenizer!r} needs the bpe-openai package (or use 'words')"
                ) from exc
            try:
                self._encoding = bpe_openai.get_encoding(tokenizer)
            except Exception as exc:  # bpe-openai raises its own UnsupportedModelError
                raise ValueError(f"unknown tokenizer {tokenizer!r}: {exc}") from exc
        self.requests: list[dict[str, Any]] = []
        self.modes_served: Counter[str] = Counter()
        self._failures: deque[tuple[str, str | None, float]] = deque()
        self._lock = threading.Lock()
        self._httpd: ThreadingHTTPServer | None = None
        self._thread: threading.Thread | None = None

    # -- control --------------------------------------------------------------------------
    def fail_next(self, mode: str, n: int = 1, schema: str | None = None, retry_after: float = 0.1) -> None:
        """Queue ``n`` failures of ``mode`` (only for requests of ``schema`` if given)."""
        if mode not in FAILURE_MODES:
            raise ValueError(f"unknown failure mode {mode!r}; known: {FAILURE_MODES}")
        with self._lock:
            for _ in range(n):
                self._failures.append((mode, schema, retry_after))

    def clear_failures(self) -> None:
        with self._lock:
            self._failures.clear()

    @property
    def url(self) -> str:
        if self._httpd is None:
            raise RuntimeError("server not started")
        host, port = self._httpd.server_address[:2]
        if isinstance(host, bytes):  # typeshed allows bytes for AF_UNIX-style addresses
            host = host.decode()
        return f"http://{host}:{port}/v1"

    def start(self) -> LLMTestServer:
        server = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *args: Any) -> None:  # keep test output quiet
                pass

            def do_POST(self) -> None:  # noqa: N802
                server._handle(self)

        self._httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self._httpd.daemon_threads = True
        self._thread = threading.Thread(target=self._httpd.serve_forever, name="llm-test-server", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        if self._httpd is not None:
            self._httpd.shutdown()
            self._httpd.server_close()
            self._httpd = None

    def __enter__(self) -> LLMTestServer:
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.stop()

    # -- request handling -----------------------------------------------------------------
    @staticmethod
    def schema_name(body: dict[str, Any]) -> str:
        fmt = body.get("response_format") or {}
        return (fmt.get("json_schema") or {}).get("name", "") if isinstance(fmt, dict) else ""

    def count_tokens(self, text: str) -> int:
        if self._encoding is None:
            return count_words(text)
        return len(self._encoding.encode(text))

    def count_prompt_tokens(self, body: dict[str, Any]) -> int:
        total = 0
        for msg in body.get("messages", []):
            content = msg.get("content")
            if isinstance(content, str):
                total += self.count_tokens(content)
            elif isinstance(content, list):
                for part in content:
                    if part.get("type") == "text":
                        total += self.count_tokens(part.get("text", ""))
                    elif part.get("type") == "image_url":
                        total += self.image_tokens
        return total

    def _latency_for(self, body: dict[str, Any]) -> float:
        if callable(self.latency):
            return float(self.latency(body))
        if isinstance(self.latency, dict):
            name = self.schema_name(body)
            return float(self.latency.get(name, self.latency.get("*", 0.0)))
        return float(self.latency)

    def _take_failure(self, name: str) -> tuple[str, float] | None:
        with self._lock:
            for i, (mode, schema, retry_after) in enumerate(self._failures):
                if schema is None or schema == name:
                    del self._failures[i]
                    return mode, retry_after
        return None

    def _send(
        self,
        h: BaseHTTPRequestHandler,
        status: int,
        payload: dict[str, Any],
        headers: dict[str, str] | None = None,
    ) -> None:
        data = json.dumps(payload).encode()
        try:
            h.send_response(status)
            h.send_header("Content-Type", "application/json")
            h.send_header("Content-Length", str(len(data)))
            for k, v in (headers or {}).items():
                h.send_header(k, v)
            h.end_headers()
            h.wfile.write(data)
            h.wfile.flush()
        except (BrokenPipeError, ConnectionResetError, OSError):
            pass  # the client gave up (timeout test): nothing to answer

    def _context_refusal(self, body: dict[str, Any]) -> dict[str, Any] | None:
        """llama.cpp's 400 body when the prompt plus ``max_tokens`` exceed ``n_ctx``, else None."""
        if self.n_ctx is None:
            return None
        used, budget = self.count_prompt_tokens(body), int(body.get("max_tokens") or 0)
        if used + budget <= self.n_ctx:
            return None
        msg = (
            f"This model's maximum context length is {self.n_ctx} tokens. However, you requested "
            f"{used + budget} tokens ({used} in the messages, {budget} in the completion)."
        )
        return {"error": {"message": msg, "type": "invalid_request_error", "code": "context_length_exceeded"}}

    def _completion_text(self, body: dict[str, Any], mode: str) -> str:
        """The reply's content: the responder's (else an instance of the request's schema),
        broken as the failure ``mode`` says (out of range, malformed JSON, empty)."""
        schema = ((body.get("response_format") or {}).get("json_schema") or {}).get("schema")
        if self.responder is not None:
            content: Any = self.responder(body)
        else:
            content = schema_instance(schema)
        if mode == "out_of_range" and isinstance(content, dict) and schema:
            content = _break_bounds(content, schema, schema)
        text = content if isinstance(content, str) else json.dumps(content)
        if mode == "malformed_json":
            text = '{"scores": {"user_intent": 3,, "reasoning": unterminated'
        elif mode == "empty":
            text = ""
        return text

    def _handle(self, h: BaseHTTPRequestHandler) -> None:
        length = int(h.headers.get("Content-Length", "0"))
        raw = h.rfile.read(length)
        try:
            body = json.loads(raw)
        except json.JSONDecodeError:
            self._send(
                h, 400, {"error": {"message": "request body is not JSON", "type": "invalid_request_error"}}
            )
            return
        if h.path.rstrip("/") not in ("/v1/chat/completions", "/chat/completions"):
            self._send(h, 404, {"error": {"message": f"no route {h.path}", "type": "not_found"}})
            return
        name = self.schema_name(body)
        with self._lock:
            self.requests.append({"body": body, "headers": dict(h.headers.items()), "t": time.monotonic()})
        refusal = self._context_refusal(body)
        if refusal is not None:
            self._send(h, 400, refusal)
            return
        failure = self._take_failure(name)
        mode = failure[0] if failure else "ok"
        with self._lock:
            self.modes_served[mode] += 1
        delay = self._latency_for(body)
        if mode == "timeout":
            delay = max(delay, self.hang_s)
        if delay > 0:
            time.sleep(delay)
        if mode == "429":
            self._send(
                h,
                429,
                {"error": {"message": "rate limited", "type": "rate_limit_error"}},
                {"Retry-After": f"{failure[1]:.3f}" if failure else "0.1"},
            )
            return
        if mode == "500":
            self._send(h, 500, {"error": {"message": "internal error", "type": "server_error"}})
            return
        if mode == "disconnect":
            try:
                h.connection.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            h.close_connection = True
            return

        text = self._completion_text(body, mode)
        prompt_tokens = self.count_prompt_tokens(body)
        completion_tokens = self.count_tokens(text)
        self._send(
            h,
            200,
            {
                "id": f"chatcmpl-{len(self.requests)}",
                "object": "chat.completion",
                "created": int(time.time()),
                "model": body.get("model", self.model),
                "choices": [
                    {"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": "stop"}
                ],
                "usage": {
                    "prompt_tokens": prompt_tokens,
                    "completion_tokens": completion_tokens,
                    "total_tokens": prompt_tokens + completion_tokens,
                    # what the counts count: "words" (whitespace) or the BPE encoding's name
                    "count_unit": self.tokenizer,
                },
            },
        )


def growing_memory_responder(body: dict[str, Any]) -> dict[str, Any] | str:
    """A worst-case model for the memory bound: every memory field repeats the previous memory's
    field and appends the newest user words, so it grows every cycle unless the memory bank
    enforces its bound. Plans are the schema's minimal instance (no action)."""
    schema = ((body.get("response_format") or {}).get("json_schema") or {}).get("schema")
    if LLMTestServer.schema_name(body) != "memory_bank":
        return schema_instance(schema)
    text = ""
    for msg in body.get("messages", []):
        content = msg.get("content")
        parts = content if isinstance(content, list) else [{"type": "text", "text": content or ""}]
        text += "\n".join(p.get("text", "") for p in parts if p.get("type") == "text")
    prev: dict[str, str] = {}
    if "## Previous memory bank" in text:
        block = text.split("## Previous memory bank", 1)[1].split("##", 1)[0]
        try:
            levels = json.loads(block.strip())
            for fields in levels.values():
                prev.update(fields)
        except json.JSONDecodeError:
            prev = {}
    said = [ln.split(": ", 1)[1] for ln in text.splitlines() if "] user: " in ln]
    newest = said[-1].rstrip(".!?") if said else "nothing new"
    props = (schema or {}).get("properties", {})
    out = {}
    for k in props:
        old = prev.get(k, "").rstrip(".")
        out[k] = f"{old}, then {newest}." if old else f"{newest}."
    return out


def _serve_in_child(kwargs: dict[str, Any], urls: Any, stop: Any) -> None:
    with LLMTestServer(**kwargs) as srv:
        urls.put(srv.url)
        stop.wait()


class LoopbackProcess:
    """The server in a child process, for timings: in-process server threads would share the
    GIL (and the CPU-time counter) with the client being measured. Only picklable knobs
    (``latency`` as a float or dict, ``hang_s``, ``image_tokens``; no responder/failures)."""

    def __init__(self, **kwargs: Any) -> None:
        import multiprocessing as mp

        self._ctx = mp.get_context("spawn")
        self._kwargs = kwargs
        self._proc: Any = None
        self.url = ""

    def __enter__(self) -> LoopbackProcess:
        urls, self._stop = self._ctx.Queue(), self._ctx.Event()
        self._proc = self._ctx.Process(
            target=_serve_in_child, args=(self._kwargs, urls, self._stop), daemon=True
        )
        self._proc.start()
        self.url = urls.get(timeout=60)
        return self

    def __exit__(self, *exc: Any) -> None:
        self._stop.set()
        self._proc.join(timeout=10)
        if self._proc.is_alive():
            self._proc.terminate()
