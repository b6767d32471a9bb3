"""The robot's kinematics over a pattern: the whole tree batched over samples, the legs' IK and where
it starts, the standard posture, the CoM held by body height, CoM input converted to the root."""
