"""Tests of gaitfix.cli."""
