"""Retargeting the captured expression onto other faces (SPEC §4–5): RBF correspondence first."""
