"""The embedded simulator: worlds, their mesh, ray-cast sensors, robot motion and scoring truth.

Everything here knows the world's truth. Agent code (scene, reasoning, planning, control,
perception) must not import it; ``tests/test_honesty.py`` enforces that.
"""
