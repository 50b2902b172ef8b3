"""The bottom layer: constants defined once and the ``model.pt`` file format.

Nothing here imports another part of proact except :mod:`proact.errors`, so every layer
above (motion, audio, data, robot, training, eval, cognitive, bench, runtime, the CLIs) can
depend on it without a cycle; ``pyproject.toml``'s ``[tool.importlinter]`` contracts keep it
that way. Heavy extras (torch, omegaconf) are imported inside the functions that need them,
so importing :mod:`proact.core` costs numpy at most.

- :mod:`proact.core.constants`: frame rate, feature dimensions, streaming defaults, version;
- :mod:`proact.core.export`: writing, reading and verifying exported models (``model.pt``);
- :mod:`proact.core.deadline`: the one count of chunks done after their deadline, kept by the
  streaming generator and the runtime's playback schedule.

The motion-format registry (:func:`proact.motion.formats.get_motion_format`) sits one layer
up, in :mod:`proact.motion`, because it builds skeleton-backed formats.
"""
