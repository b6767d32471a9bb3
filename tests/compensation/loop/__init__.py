"""Tests of gaitfix.compensation.loop."""
