"""Synthetic ground truth: pose problems for the solver (and renders of the puppet)."""
