"""Model-free baselines of the Cognitive System (no LLM): the rule-based heuristic.

The other model-free condition, ``behavioral_only``, never acts and needs no code here
(see :mod:`proact.cognitive.conditions`).
"""
