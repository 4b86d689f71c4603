"""The choices of the controller and the evaluation, importable without pybullet (CLI help)."""

#: the three controllers: the paper's (Eq. III.19) and its two baselines (Sec. III.8.2)
MODES: tuple[str, ...] = ("full", "pd", "pd_gravity")
#: the evaluation's tests
TESTS: tuple[str, ...] = ("lift", "hold6", "balls", "pulses", "mass", "friction", "transfer")
#: how grasp synthesis may check its candidate grasps before answering (physics_control.pickup)
PLAN_CHECKS: tuple[str, ...] = ("pickup", "none")


def plan_check(name: str):
    """The synthesizer's plan check called ``name`` (None for "none"; pybullet is imported
    only for "pickup"); ValueError naming the choices for any other name."""
    if name not in PLAN_CHECKS:
        raise ValueError(f"check must be one of {', '.join(PLAN_CHECKS)}, not {name!r}")
    if name == "none":
        return None
    from .pickup import pickup_check

    return pickup_check
