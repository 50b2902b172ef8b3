"""ProActBench: authored proactive-decision cases, replay through the Cognitive System,
model-free scoring from versioned logs, and reports.

* ``cases``: the case schema (pydantic), loader and 1 fps frame expansion;
  ``suites/proactbench_v1`` holds the 40 cases and the authoring rules.
* ``replay``: every case x condition x repeat on a virtual clock, in parallel under a limit.
* ``logs`` / ``scoring``: JSONL logs and every metric, recomputable without a model.
* ``report``: results.json, REPORT.md, plots, the annotation sheet and its import.
* ``python -m proact.bench proactbench | rescore | import-ratings | validate | schema``.

Nothing heavy is imported here.
"""
