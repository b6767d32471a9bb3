"""Tests of gaitfix.kinematics."""
