"""Tests of gaitfix.replay."""
