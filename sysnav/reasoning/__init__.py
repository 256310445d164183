"""High level, part two: goals, and the reasoner used for room-level decisions, object
attributes and spatial relations (the paper's VLM reasoning). ``PriorReasoner`` is the offline
default; ``VLMReasoner`` talks to any OpenAI-compatible endpoint and falls back to the prior.
"""
