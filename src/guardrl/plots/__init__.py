"""Figures: each module reads a tidy table and writes one file; none trains or evaluates."""
