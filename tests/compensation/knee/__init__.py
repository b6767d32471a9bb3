"""Tests of gaitfix.compensation.knee."""
