"""Tests of gaitfix.geometry."""
