"""Tests of gaitfix.model."""
