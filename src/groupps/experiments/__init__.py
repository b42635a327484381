"""Experiments: single runs, sweeps over seeds, and their result files."""
