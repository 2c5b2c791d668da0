"""hingeaxis analysis: identifiability, Fisher information, Cramer-Rao bounds, landscapes and reports."""

__all__: list[str] = []
