"""How a robot names its tracks fleet-wide: the choices, in a module that loads nothing (the
command line lists them without loading the tracking, whose assignment loads SciPy).

"replica": a fleet tracker every robot replicates (:mod:`swarm.tracking.replica`), the
default. "rules": the naming rules over each robot's own tracks (:mod:`swarm.tracking.fleet`),
kept for ablation. Every robot of a fleet must use the same.
"""

NAMINGS = ("replica", "rules")
