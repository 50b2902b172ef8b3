"""``python -m proact.analysis COMMAND key=value ...`` (also ``python -m proact.runtime analyse``).

Commands::

    kit       out=<folder> [observers=150] [participants=10] [topics=t1,t2,...] [seed=0]
              the observer kit (pair lists, blind video codes, sheet, rubric, instructions)
              and the participant kit (questionnaire, configuration order, key)
    analyse   [observer_sheet=... observer_key=...] [participant_sheet=... participant_key=...]
              [alpha=0.05] [out=outputs/analysis]: results.json, REPORT.md, PNG plots
              (pairwise=<csv> likert=<csv>: the older generic sheets, proact.analysis.ratings)
    simulate  [reps=1000] [seed=0] [out=...]: power and false-positive rates of every test
              family over simulated paper-sized studies (150 observers, 10 x 2 participants)

Bad answers in a sheet exit 2 with every bad row listed.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from proact.cli import dispatch, parse_command
from proact.errors import ConfigError

TOPICS = ("attentive_care", "poster", "assistance", "storytelling", "emotional_support")


# each command's defaults: configs/analysis/<command>.yaml


def cmd_kit(a: dict[str, Any]) -> int:
    from proact.analysis.observer import make_observer_kit
    from proact.analysis.participant import make_participant_kit

    if a["out"] is None:
        raise ConfigError("kit needs out=<folder>")
    raw = a["topics"]
    topics = (tuple(raw) if isinstance(raw, list) else tuple(str(raw).split(","))) if raw else TOPICS
    seed = int(a["seed"])
    o = make_observer_kit(Path(a["out"]) / "observer", int(a["observers"]), topics, seed=seed)
    p = make_participant_kit(Path(a["out"]) / "participant", int(a["participants"]), topics, seed=seed)
    for k, v in {
        **{f"observer {k}": v for k, v in o.items()},
        **{f"participant {k}": v for k, v in p.items()},
    }.items():
        print(f"{k}: {v}")
    return 0


def analyse_files(a: dict[str, Any]) -> dict:
    """The analysis of whichever studies' sheet+key pairs ``a`` (the ``analysis/analyse`` config) names."""
    from proact.analysis.observer import load_observer
    from proact.analysis.participant import load_participant
    from proact.analysis.report import analyse_observer, analyse_participant

    alpha = float(a["alpha"])
    res: dict = {"alpha": alpha}
    for study in ("observer", "participant"):
        have = [k for k in (f"{study}_sheet", f"{study}_key") if a[k] is not None]
        if len(have) == 1:
            raise ConfigError(f"{have[0]}= needs its partner {study}_sheet=/{study}_key=")
        if have:
            if study == "observer":
                res[study] = analyse_observer(load_observer(a["observer_sheet"], a["observer_key"]), alpha)
            else:
                res[study] = analyse_participant(
                    load_participant(a["participant_sheet"], a["participant_key"]), alpha
                )
    if len(res) == 1:
        raise ConfigError(
            "analyse needs observer_sheet=+observer_key= and/or participant_sheet=+participant_key="
        )
    return res


def cmd_analyse(a: dict[str, Any]) -> int:
    if a["pairwise"] is not None or a["likert"] is not None:
        from proact.analysis.ratings import main as legacy

        return legacy([f"{k}={a[k]}" for k in ("pairwise", "likert", "baseline", "out") if a[k] is not None])
    from proact.analysis.report import to_markdown, write_report

    res = analyse_files(a)
    paths = write_report(res, a["out"])
    print(to_markdown(res))
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    return 0


def cmd_simulate(a: dict[str, Any]) -> int:
    from proact.analysis.simulate import simulated_rates

    res = simulated_rates(int(a["reps"]), seed=int(a["seed"]))
    text = json.dumps(res, indent=1)
    if a["out"]:
        Path(a["out"]).mkdir(parents=True, exist_ok=True)
        (Path(a["out"]) / "simulated_rates.json").write_text(text)
    print(text)
    return 0


COMMANDS = {"kit": cmd_kit, "analyse": cmd_analyse, "simulate": cmd_simulate}


def _with_defaults(name: str) -> Any:
    return lambda argv: COMMANDS[name](parse_command(argv, f"analysis/{name}"))


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    return dispatch({name: _with_defaults(name) for name in COMMANDS}, args, __doc__)


if __name__ == "__main__":
    raise SystemExit(main())
