"""Dynamics error compensation (Takenaka 2009): models, limiter, FF, FB."""
