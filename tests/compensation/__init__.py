"""Tests of gaitfix.compensation."""
