"""Tests of gaitfix.generate."""
