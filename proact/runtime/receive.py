"""Receive a motion stream and save what arrives.

    python -m proact.runtime.receive --url ws://127.0.0.1:8765/motion [frames=0] [out=received.bvh] [sink=g1]
    python -m proact.runtime.receive host=127.0.0.1 port=N [frames=0] [out=received.bvh]

``url``: a motion service's WebSocket (``python -m proact.runtime serve``). Frames are
joint vectors with sequence numbers; a gap in the numbers is frames this client lost (the
service dropped them from its queue because the client read too slowly), counted as
``lost``. ``sink=g1`` plays every frame on the simulated MuJoCo G1 (G1 joint vectors) and
reports its real-time factor. ``out`` gets a BVH file for human formats, else ``.npy``.

``host``/``port``: the raw BVH socket of ``python -m proact.runtime run`` (a Blender
operator can call :func:`proact.runtime.sinks.receive_bvh` with a callback that keys the
armature)."""

from __future__ import annotations

import asyncio
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from proact._lazy import require
from proact.cli import parse_command
from proact.errors import ConfigError
from proact.runtime.sinks import receive_bvh


def _small_buffer_socket(url: str, timeout_s: float) -> Any:
    """A connected non-blocking socket with a 4 KiB receive buffer (the stalled reader's)."""
    import socket
    from urllib.parse import urlparse

    u = urlparse(url)
    sock = socket.socket()
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    sock.settimeout(timeout_s)
    sock.connect((u.hostname or "127.0.0.1", u.port or 80))
    sock.setblocking(False)
    return sock


def _record_frame(out: dict, msg: dict, last: int | None, on_frame: Any) -> int:
    """One ``frame`` message into ``out`` (a sequence gap counts as lost) -> its sequence."""
    if last is not None and msg["seq"] > last + 1:
        out["lost"] += msg["seq"] - last - 1
    out["received"] += 1
    out["seq"].append(msg["seq"])
    out["t"].append(msg["t"])
    out["time"].append(msg["time"])
    out["audio_t"].append(msg.get("audio_t"))  # the audio time the motion shows
    out["held"].append(bool(msg.get("held", False)))
    if "values" in msg:
        out["values"].append(msg["values"])
        if on_frame is not None:
            on_frame(msg["t"], np.asarray(msg["values"], np.float64))
    else:
        out["lines"].append(msg["line"])
    return int(msg["seq"])


async def receive_ws(
    url: str,
    frames: int = 0,
    timeout_s: float = 10.0,
    on_frame: Any = None,
    read_delay_s: float = 0.0,
    stall_s: float = 0.0,
) -> dict:
    """Read a motion service's stream until ``frames`` frames, its ``end`` message, or
    ``timeout_s`` without a message. Returns hello, counts (received, lost by sequence gaps,
    interrupts), the frames (``values`` (n, D) or ``lines``) and their stamps (``t``: session
    time published, ``audio_t``: the audio time shown, ``held``, ``time``: unix s).

    ``read_delay_s`` sleeps after every message: a deliberately slow reader. ``stall_s``
    stops reading for that long after the first frame, on a socket with a 4 KiB receive buffer
    and no client-side queue, so the service's buffers fill as they would for a robot
    client that hangs (tests; a stalled client looks like this to the service).
    """
    websockets = require("websockets", "the motion service client")
    out: dict[str, Any] = {
        "hello": None,
        "received": 0,
        "lost": 0,
        "interrupts": [],
        "seq": [],
        "values": [],
        "lines": [],
        "ended": False,
        "t": [],
        "time": [],
        "audio_t": [],
        "held": [],
    }
    last = None
    kw: dict[str, Any] = {"max_queue": None}
    if stall_s:
        kw = {"max_queue": 1, "sock": _small_buffer_socket(url, timeout_s)}
    async with websockets.connect(url, open_timeout=timeout_s, **kw) as ws:
        while not frames or out["received"] < frames:
            try:
                raw = await asyncio.wait_for(ws.recv(), timeout=timeout_s)
            except (TimeoutError, websockets.ConnectionClosed):
                break
            msg = json.loads(raw)
            kind = msg.get("type")
            if kind == "hello":
                out["hello"] = msg
            elif kind == "error":
                raise ConfigError(f"{url}: {msg.get('error')}")
            elif kind == "frame":
                last = _record_frame(out, msg, last, on_frame)
                if stall_s and out["received"] == 1:
                    await asyncio.sleep(stall_s)
            elif kind == "interrupt":
                out["interrupts"].append(msg)
            elif kind == "end":
                out["ended"] = True
                break
            if read_delay_s:
                await asyncio.sleep(read_delay_s)
    return out


def _g1_player() -> tuple[Any, Any]:
    from proact.robot.sim import SimG1
    from proact.runtime.check import SimSink

    sim = SimG1(meshes=False)
    return sim, SimSink(sim)


def _normalise(argv: list[str]) -> list[str]:
    """``--url X`` (two words) as ``url=X``, the form the parser takes."""
    out, i = [], 0
    while i < len(argv):
        a = argv[i]
        if a.startswith("--") and "=" not in a and i + 1 < len(argv):
            out.append(f"{a[2:]}={argv[i + 1]}")
            i += 2
        else:
            out.append(a)
            i += 1
    return out


def main(argv: list[str] | None = None) -> int:
    cfg = parse_command(_normalise(list(sys.argv[1:] if argv is None else argv)), "runtime/receive")
    if cfg["url"]:
        sim = player = None
        if cfg["sink"] == "g1":
            sim, player = _g1_player()
        elif cfg["sink"] != "none":
            raise ConfigError(f"sink={cfg['sink']!r}; expected none or g1")
        t0 = time.perf_counter()
        res = asyncio.run(
            receive_ws(
                str(cfg["url"]),
                int(cfg["frames"]),
                float(cfg["timeout_s"]),
                on_frame=player.push if player is not None else None,
                read_delay_s=float(cfg["read_delay_s"]),
                stall_s=float(cfg["stall_s"]),
            )
        )
        wall = time.perf_counter() - t0
        hello = res["hello"] or {}
        out = Path(cfg["out"])
        if res["lines"] and hello.get("bvh_header"):
            out.write_text(
                hello["bvh_header"].replace("Frames: 0", f"Frames: {len(res['lines'])}")
                + "\n".join(res["lines"])
                + "\n"
            )
        else:
            out = out.with_suffix(".npy")
            np.save(out, np.asarray(res["values"], np.float32))
        summary = {
            "url": cfg["url"],
            "format": hello.get("format"),
            "received": res["received"],
            "lost": res["lost"],
            "interrupts": len(res["interrupts"]),
            "ended": res["ended"],
            "wall_s": round(wall, 3),
            "out": str(out),
        }
        if sim is not None:
            if player is not None and hasattr(player, "close"):  # set with sim by _g1_player
                player.close()
            rep = sim.report().summary()
            summary["g1"] = {k: rep[k] for k in ("frames", "real_time_factor") if k in rep}
        print(json.dumps(summary))
        return 0
    if cfg["port"] is None:
        raise ConfigError("give url=ws://host:port/motion (the motion service) or host= port= (a BVH socket)")
    lines: list[str] = []
    header, n = receive_bvh(
        cfg["host"],
        int(cfg["port"]),
        lambda v: lines.append(" ".join(f"{x:.4f}" for x in v)),
        max_frames=int(cfg["frames"]) or None,
        timeout_s=float(cfg["timeout_s"]),
    )
    Path(cfg["out"]).write_text(header.replace("Frames: 0", f"Frames: {n}") + "\n".join(lines) + "\n")
    print(f"received {n} frames -> {cfg['out']}")
    return 0


if __name__ == "__main__":
    from proact.cli import run_cli

    run_cli(main)
