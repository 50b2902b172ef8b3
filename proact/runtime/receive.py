"""``python -m proact.runtime.receive host=127.0.0.1 port=N [frames=0] [out=received.bvh]``:
connect to a BVH stream of ``python -m proact.runtime run`` and save what arrives.

This is the receiving half a virtual-character tool would embed (a Blender operator can
call :func:`proact.runtime.sinks.receive_bvh` with a callback that keys the armature)."""

from __future__ import annotations

import sys
from pathlib import Path

from proact.cli import parse_overrides
from proact.runtime.sinks import receive_bvh


def main(argv: list[str] | None = None) -> int:
    cfg = parse_overrides(sys.argv[1:] if argv is None else argv,
                          {"host": "127.0.0.1", "port": None, "frames": 0, "out": "received.bvh", "timeout_s": 10.0})
    lines: list[str] = []
    header, n = receive_bvh(cfg["host"], int(cfg["port"]), lambda v: lines.append(" ".join(f"{x:.4f}" for x in v)),
                            max_frames=int(cfg["frames"]) or None, timeout_s=float(cfg["timeout_s"]))
    Path(cfg["out"]).write_text(header.replace("Frames: 0", f"Frames: {n}") + "\n".join(lines) + "\n")
    print(f"received {n} frames -> {cfg['out']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
