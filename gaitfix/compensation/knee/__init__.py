"""The knee bending compensation (paper Sec. V, Eq. 15/16) and whether to run it (:mod:`.choice`)."""
