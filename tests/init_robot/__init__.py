"""Tests of gaitfix.init_robot."""
