"""Exceptions raised by granframe."""


class InelasticCollapseError(RuntimeError):
    """Spheres collided ever faster (inelastic collapse); the run cannot continue as composed.

    Attributes: ``particles`` (indices), ``time`` (s). Remedies are strategy choices: sustained
    contacts (the collision rule's ``t_contact`` > 0, e.g. 1e-5 s, the contact time of steel spheres)
    or a TC-model collision rule. Cascades of spheres pressed together by the substrate or into a
    wall are ended by the engine at its time resolution ``collapse_dt`` whatever the rule, so what
    is left is a multi-body cascade without a pressing force, or a rule that keeps the spheres
    colliding at intervals below ``collapse_dt`` although they separate faster than that.
    """

    def __init__(self, particles, time, count):
        self.particles = tuple(particles)
        self.time = float(time)
        super().__init__(
            f"inelastic collapse at t = {time:.17g} s: particles {self.particles} collided more than {count} "
            "times in a row at intervals below collapse_dt; turn on sustained contacts (the collision rule's "
            "t_contact > 0, e.g. 1e-5 s) or use a TC-model collision rule"
        )
