"""Exporting a scenario's system for other tools: ssp.py, an SSP 1.0 archive."""
