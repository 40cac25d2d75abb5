"""Shared fixtures; tolerances are named where they are used, each with its reason."""
import os

os.environ.setdefault("MPLBACKEND", "Agg")
