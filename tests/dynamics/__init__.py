"""Tests of gaitfix.dynamics."""
