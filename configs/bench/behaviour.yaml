# proact.bench.behaviour / proact.bench.dialogue: how "right behaviour" judges what was said.
dialogue:
  judge: minilm-similarity   # minilm-similarity (offline) | llm-judge (a backend; see proact/bench/dialogue.py)
  # right when cos(said, reference) >= min_similarity and > cos(said, every filler). Set against the
  # official 30 reference turns: paraphrases 0.41-0.99 (median 0.92), another session's reference
  # 0.12 mean / 0.50 max, a filler <= 0.43 (experiments/proactbench_official/README.md)
  min_similarity: 0.4
  fillers:
    - "Okay."
    - "How can I help?"
    - "Can I help you with anything?"
    - "I noticed that. Can I help with anything?"
    - "Hello!"
    - "Hi there."
    - "Sure."
    - "I see."
    - "Is everything all right?"
    - "Let me know if you need anything."
  llm_min_rating: 4          # llm-judge: right at this rubric rating or above
