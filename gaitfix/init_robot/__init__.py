"""`gaitfix init-robot`: a robot config written from a URDF alone (legs, knees, soles, body axes)."""
