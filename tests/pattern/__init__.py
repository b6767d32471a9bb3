"""Tests of gaitfix.pattern."""
