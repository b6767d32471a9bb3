"""Tests of gaitfix.io."""
