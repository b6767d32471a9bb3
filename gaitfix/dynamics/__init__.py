"""What the detailed model asks of the ground: ground reaction force and moment about the desired ZMP,
the ZMP error (:mod:`~gaitfix.dynamics.centroidal`), and the support polygons (:mod:`~gaitfix.dynamics.support`)."""
