"""Agents: SysNav and the baselines, all on the same perception and base autonomy."""
