"""Scoring a capture: against exact ground truth (synthetic clips) and against reference landmarks."""
