"""Evaluation: episodes, scoring, metrics, runners and reports."""
