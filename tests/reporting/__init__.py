"""Tests of gaitfix.reporting."""
