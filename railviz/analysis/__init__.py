"""Analyses on top of the engine: Annex A metrics, sweeps, receptance, modes."""
