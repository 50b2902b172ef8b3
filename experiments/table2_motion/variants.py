"""Table 2's metric variants side by side on the GT test clips of a synthdyad corpus.

    PYTHONPATH=. python experiments/table2_motion/variants.py data=<corpus root> out=<folder> \
        [text_data=<text corpus root> retrieval=<retrieval model.pt>]

For the GT test clips (and the same clips with half of them replaced by the mean pose, the
nearest-neighbour retrieval and random-train baselines, GT against wrong audio) it prints and
writes every BeatAlign variant (``proact.eval.motion.beats``), the reference ports of
``tests/eval/test_beat_metric_variants.py`` run on the same clips (their relative difference),
Div_kin proact and bailando, and the paired per-clip bootstrap of each row against GT.
A constructed check: 0.1 mm of jitter on the still joints of a perfectly aligned clip. With
``text_data=`` and ``retrieval=``: R-precision / MM-Dist ``t2m`` of the GT text test clips
against their first caption, beside the MotionLCM port on the same embeddings.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from proact.eval.metrics import div_kinetic, paired_bootstrap  # noqa: E402
from proact.eval.motion import AudioScorer, load_corpus  # noqa: E402
from proact.eval.motion.baselines import load_train, nn_audio_retrieval, random_train  # noqa: E402
from proact.eval.motion.beats import VARIANTS, BeatClip, BeatScorer, central_speed  # noqa: E402
from proact.eval.motion.settings import DEFAULTS  # noqa: E402
from tests.eval.test_beat_metric_variants import (  # noqa: E402
    BEATS,
    librosa_onsets,
    librosa_tracked,
    onset_env,
    planted_motion,
    ref_bailando,
    ref_div_bailando,
    ref_emage_bc,
    ref_fact,
    ref_t2m,
)


def ports(scorer: AudioScorer, motion: np.ndarray) -> dict[str, float]:
    """The reference ports' mean over clips (each clip against its own audio)."""
    pos = scorer.positions(motion)
    ms = scorer.beats.mean_speed
    out: dict[str, list[float]] = {"fact": [], "bailando": [], "emage_bc": []}
    for i in range(len(pos)):
        env = scorer.env[i]
        tr, on = librosa_tracked(env), librosa_onsets(env)
        out["fact"].append(ref_fact(pos[i], tr))
        out["bailando"].append(ref_bailando(pos[i], tr))
        out["emage_bc"].append(ref_emage_bc(pos[i], on, ms, list(scorer.upper)))
    return {k: float(np.mean(v)) for k, v in out.items()}


def jitter_check() -> dict[str, dict[str, float]]:
    """A clip whose arms, neck and head move in step with the clicks while hips, spine, chest
    and legs stay still (EMAGE's mean speed: the clip's own + 1 mm/s); then 0.1 mm of
    Gaussian jitter on those still joints."""
    rng = np.random.default_rng(0)
    pos = planted_motion(BEATS)
    still = [0, 1, 2, *range(16, 24)]
    pos[:, still] = pos[:1, still]
    jit = pos.copy()
    jit[:, still] += rng.normal(scale=1e-4, size=jit[:, still].shape)
    env = onset_env(BEATS)
    sc = BeatScorer(list(range(1, 16)), central_speed(pos, 30.0).mean(0) + 1e-3)
    return {
        name: {v: sc.score(BeatClip(name, p, env), v).score for v in VARIANTS}
        for name, p in (("aligned", pos), ("aligned + 0.1 mm jitter on still joints", jit))
    }


def t2m_check(text_data: Path, retrieval: Path) -> dict[str, object]:
    """GT text test clips vs their first caption through the retrieval model: the project's
    ``r_precision_t2m`` and the port, same embeddings and shuffle."""
    from proact.eval.metrics import r_precision_t2m
    from proact.eval.motion.corpus import caption_lists, load_eval_model
    from proact.eval.motion.scorers import TextScorer

    tc = load_corpus(text_data, "text_data")
    ts = TextScorer(tc, load_eval_model(retrieval, "retrieval", tc, "retrieval"), [])
    m = ts.embed_motion(tc.motion)
    t = ts.embed_text([c[0] for c in caption_lists(tc)])
    got = r_precision_t2m(m, t, seed=0)
    port = ref_t2m(m.astype(np.float64), t.astype(np.float64), np.random.default_rng(0).permutation(len(m)))
    return {"test_clips": tc.n, "retrieval": str(retrieval), "project": got, "port": port}


def main(argv: list[str]) -> int:
    args = dict(a.split("=", 1) for a in argv)
    root, out = Path(args["data"]), Path(args.get("out", "outputs/table2_variants"))
    t0 = time.perf_counter()
    corpus = load_corpus(root, "data")
    cfg = dict(DEFAULTS, data=root)
    scorer = AudioScorer(corpus, None, cfg)
    gt = corpus.motion
    train = load_train(corpus)
    half = gt.copy()
    half[::2] = corpus.stats["motion_mean"]
    rows = {
        "GT": scorer.score(gt),
        "GT, half the clips mean pose": scorer.score(half),
        "GT, wrong audio": scorer.score(gt, wrong=True),
    }
    nn, _ = nn_audio_retrieval(corpus, train, gt.shape[1])
    rnd, _ = random_train(corpus, train, gt.shape[1])
    rows["NN audio retrieval"] = scorer.score(nn)
    rows["Random train clip"] = scorer.score(rnd)
    gt_pos = scorer.positions(gt)
    res = {
        "corpus": str(root),
        "test_clips": corpus.n,
        "train_clips": len(train),
        "rows": {
            k: {
                m: v[m]
                for m in (
                    *[f"beat_align_{x}" for x in VARIANTS],
                    "speed_corr",
                    "beat_align_audio_side",
                    *[f"clips_without_motion_beats_{x}" for x in VARIANTS],
                )
            }
            for k, v in rows.items()
        },
        "ports_on_gt": ports(scorer, gt),
        "ports_on_half_frozen": ports(scorer, half),
    }
    for k in ("GT", "NN audio retrieval", "Random train clip"):
        m = {"GT": gt, "NN audio retrieval": nn, "Random train clip": rnd}[k]
        p = scorer.positions(m)
        res["rows"][k]["div_kinetic_proact"] = div_kinetic(list(p), reference=list(gt_pos))
        res["rows"][k]["div_kinetic_bailando"] = div_kinetic(
            list(p), reference=list(gt_pos), variant="bailando"
        )
    res["div_kinetic_bailando_port_on_gt"] = ref_div_bailando(list(gt_pos), list(gt_pos))
    res["paired_vs_gt"] = {
        k: {
            m: paired_bootstrap(rows[k]["per_clip"][m], rows["GT"]["per_clip"][m])
            for m in rows["GT"]["per_clip"]
        }
        for k in rows
        if k != "GT"
    }
    res["jitter"] = jitter_check()
    if "text_data" in args and "retrieval" in args:
        res["t2m"] = t2m_check(Path(args["text_data"]), Path(args["retrieval"]))
    res["wall_s"] = round(time.perf_counter() - t0, 1)
    out.mkdir(parents=True, exist_ok=True)
    (out / "variants.json").write_text(json.dumps(res, indent=1))
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
