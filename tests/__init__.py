"""gaitfix's tests: tests/<package>/test_<module>.py for gaitfix/<package>/<module>.py (README, "Layout")."""
