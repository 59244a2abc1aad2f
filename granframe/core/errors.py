"""Exceptions raised by granframe."""


class InelasticCollapseError(RuntimeError):
    """Spheres collided ever faster (inelastic collapse); the run cannot continue as composed.

    Attributes: ``particles`` (indices), ``time`` (s). Remedies are strategy choices: a
    velocity-dependent restitution, or a TC-model collision rule.
    """

    def __init__(self, particles, time, count):
        self.particles = tuple(particles)
        self.time = float(time)
        super().__init__(
            f"inelastic collapse at t = {time:.17g} s: particles {self.particles} collided more than {count} "
            "times in a row at intervals below collapse_dt; use a velocity-dependent or TC-model collision rule"
        )
