"""``python -m proact.eval motion``: the paper's Table 2 protocol on any corpus the library loads.

Usage::

    python -m proact.eval motion ckpt=<backbone model.pt> [controlnet=...] [joint=...] [diffusion=...] \\
        fgd_ae=<model.pt> retrieval=<model.pt> data=<audio-motion corpus> text_data=<text-motion corpus> \\
        seeds=3 steps=50 max_clips=0 out=outputs/eval_motion \\
        [recaption.base_url=http://... recaption.model=...] [bertscore_model=minilm]

Protocol (every choice is recorded in ``results.json``):

- Sampling: every test clip is generated through :class:`~proact.motion.streaming.StreamingGenerator`
  with the runtime's chunking (window 60, overlap 30: 30 new frames per chunk after 30 cached
  ones), fed both audio streams of the clip. Each (seed, clip) pair gets its own noise
  stream (``seed * 100003 + clip index``), so seeds are independent repetitions.
- Systems: GT; the backbone; the ControlNet (with no intention its branch is skipped, so its
  audio metrics are the backbone's by construction -- checked on one clip and recomputed
  only if the check fails); the joint-training baseline (no intention on audio data); the
  DDIM baseline; a mean-pose baseline (the train-split mean vector held still); "wrong
  audio" rows: GT and backbone motion scored against another test clip's audio (a fixed
  derangement: clip i against clip (i + N/2) mod N).
- FGD: the FGD autoencoder's latent of every 60-frame window (hop 30) of the normalised
  motion (the autoencoder's own normalisation stats), generated vs GT test windows. GT's own
  FGD is 0 by definition; ``fgd_gt_train`` (GT train vs GT test) is reported as the floor a
  perfect model could reach on this split.
- BeatAlign: one column per ``beat_variants=`` entry (:mod:`proact.eval.motion.beats`:
  ``fact``, ``bailando``, ``emage_bc`` as published, ``proact`` the project's own; Python:
  :func:`~proact.eval.motion.beats.beat_align_variant`); every clip counts (a clip without
  motion beats scores 0, counted; bad clips are typed errors naming the clip). The ``proact``
  variant: averaged over motion beats, sigma 0.1 s (see :mod:`proact.eval.metrics`); motion
  beats = upper-body speed minima; audio beats = onsets
  of the agent (speaking) stream picked by ``librosa.onset.onset_detect`` on the stream's
  onset-strength feature (dimension 52 of 181, 30 frames/s = 15360 Hz / hop 512, the rate
  it was computed at), which is what ``onset_detect(y=wave)`` does on the same envelope.
  Per clip, then averaged over clips. Extra: its audio side, and, where the corpus stores
  them (synthdyad), BeatAlign against the ground-truth stressed-syllable onsets.
- Baselines and significance (:mod:`~proact.eval.motion.baselines`): nearest-neighbour audio
  retrieval from the train split and a random train clip as rows; per-clip paired
  differences against the backbone with percentile bootstrap intervals.
- Div_k: audio2photoreal's temporal variance of the raw motion vector (the paper's Div_k);
  Div_kin ``proact`` and ``bailando`` (z-normalised with GT); diversity: closer to GT is better.
- FGD: every row gives N windows, the latent dimension and the GT-vs-GT floor at the same N;
  a warning when N < 10 x the latent dimension.
- Text (held-out paraphrases): each text test clip's intention is one of its captions (the
  test split holds the held-out paraphrase set; the fraction never seen in the train split
  is reported), set at chunk 0, with N(0, 1) noise audio in normalised units as in the
  ControlNet's training. R-precision top-1/2/3 (batches of 32) and MM-Dist of the retrieval
  model (``r_precision=t2m``: texts rank motions, full batches only; fewer than 32 pairs are
  marked "not the T2M protocol"); gesture accuracy = the retrieval model's nearest label (label prototypes from
  every caption of the corpus). BERTScore only by re-captioning with a configured
  vision-language backend; otherwise the column says it was not measured.

One job per module: :mod:`~proact.eval.motion.settings` (defaults, system labels, config
checks), :mod:`~proact.eval.motion.corpus` (test splits, models, streaming generation),
:mod:`~proact.eval.motion.beats` (the named BeatAlign variants),
:mod:`~proact.eval.motion.scorers` (audio and text metrics, re-captioning),
:mod:`~proact.eval.motion.baselines` (retrieval / random-train rows, paired bootstrap),
:mod:`~proact.eval.motion.protocol` (the run: :func:`evaluate`),
:mod:`~proact.eval.motion.report` (REPORT.md and the plot), :mod:`~proact.eval.motion.cli`.
"""

from proact.eval.motion.beats import VARIANTS as BEAT_VARIANTS
from proact.eval.motion.beats import beat_align_variant, training_mean_speed
from proact.eval.motion.cli import main
from proact.eval.motion.corpus import Corpus, generate_clips, load_corpus, load_text_corpus, noise_audio
from proact.eval.motion.protocol import evaluate
from proact.eval.motion.report import plot_metrics, report_markdown
from proact.eval.motion.scorers import AudioScorer, TextScorer, derangement, onset_times
from proact.eval.motion.settings import AUDIO_METRICS, DEFAULTS, NOT_MEASURED_VLM, SYSTEM_LABELS, TEXT_METRICS

__all__ = [
    "AUDIO_METRICS",
    "BEAT_VARIANTS",
    "DEFAULTS",
    "NOT_MEASURED_VLM",
    "SYSTEM_LABELS",
    "TEXT_METRICS",
    "AudioScorer",
    "Corpus",
    "TextScorer",
    "derangement",
    "evaluate",
    "generate_clips",
    "load_corpus",
    "load_text_corpus",
    "main",
    "beat_align_variant",
    "noise_audio",
    "onset_times",
    "plot_metrics",
    "report_markdown",
    "training_mean_speed",
]
