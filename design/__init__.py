"""hingeaxis design: the simulator, motion primitives, calibration protocols and the CLI."""

__all__: list[str] = []
