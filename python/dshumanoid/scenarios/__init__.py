"""Runnable scenarios (`dshumanoid run <name>`)."""
