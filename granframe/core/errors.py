"""Exceptions raised by granframe."""


class InelasticCollapseError(RuntimeError):
    """Spheres collided ever faster (inelastic collapse); the run cannot continue as composed.

    Attributes: ``particles`` (indices), ``time`` (s). Remedies are strategy choices: sustained
    contacts (the collision rule's ``t_contact`` > 0, e.g. 1e-5 s, the contact time of steel spheres)
    or a TC-model collision rule. A velocity-dependent restitution alone does not prevent it where
    the substrate or a wall presses spheres together: bounces of speed v_k with e(v) → 1 as v → 0
    still come ever faster.
    """

    def __init__(self, particles, time, count):
        self.particles = tuple(particles)
        self.time = float(time)
        super().__init__(
            f"inelastic collapse at t = {time:.17g} s: particles {self.particles} collided more than {count} "
            "times in a row at intervals below collapse_dt; turn on sustained contacts (the collision rule's "
            "t_contact > 0, e.g. 1e-5 s) or use a TC-model collision rule"
        )
