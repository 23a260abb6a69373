"""Outputs of a run: saved arrays and summary, figures, the standalone HTML replay."""
