"""The per-sample loop of FF and FB: inverted pendulum and flywheel, their stabilisers, the limits
(friction, support polygon; Fig. 10), in Python and in C (:mod:`.compiled`)."""
