"""Tests of gaitfix.numerics."""
