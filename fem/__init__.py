"""FEniCSx finite-element solver: Taylor–Hood P2–P1, Zener internal variable, solid surface tension."""
