"""Permeability from porosity: the laws of the C++ flow_solver (flow/permeability_law.hpp), with
the same names, defaults, floor and cap.

* "kozeny_carman": the paper's k = C e^3/(1+e) with e the void ratio phi/(1-phi), which is
  Kozeny-Carman C phi^3/(1-phi)^2; phi = 1 gives +inf, which the cap bounds.
* "paper_literal": the paper's formula with e read as the porosity, k = C phi^3/(1+phi).
* "constant": k = value everywhere.
After the law, k below the floor becomes the floor and k above the cap becomes the cap, so
phi -> 0 (a triangle full of grains) and phi -> 1 (an empty one) both stay solvable.
"""

from __future__ import annotations

import dataclasses

import numpy as np

LAWS = ("kozeny_carman", "paper_literal", "constant")


class PorosityError(ValueError):
    """A porosity that is non-finite or outside [0, 1]; names the triangle and the value."""

    def __init__(self, triangle: int, value: float):
        super().__init__(f"porosity of triangle {triangle} is {value!r} "
                         "(must be finite, in [0, 1])")
        self.triangle = triangle
        self.value = value


@dataclasses.dataclass
class PermeabilityLaw:
    law: str = "kozeny_carman"  # one of LAWS
    coefficient: float = 1.0e-10  # m^2, C
    value: float = 1.0e-12  # m^2, the constant law's k
    floor: float = 1.0e-18  # m^2, lower bound on k (phi -> 0)
    cap: float = 1.0e-6  # m^2, upper bound on k (phi -> 1)

    def __post_init__(self):
        if self.law not in LAWS:
            raise ValueError(f"unknown permeability law '{self.law}' (expected "
                             "kozeny_carman, paper_literal or constant)")
        if not (self.floor > 0.0 and self.cap >= self.floor and np.isfinite(self.cap)):
            raise ValueError("permeability bounds must satisfy 0 < floor <= cap < inf "
                             f"(floor = {self.floor} m^2, cap = {self.cap} m^2)")

    def raw(self, porosity) -> np.ndarray:
        """m^2 before floor and cap (0 or +inf at the ends)."""
        phi = np.asarray(porosity, dtype=np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.law == "kozeny_carman":
                s = 1.0 - phi
                return np.where(phi >= 1.0, np.inf, self.coefficient * phi * phi * phi / (s * s))
            if self.law == "paper_literal":
                return self.coefficient * phi * phi * phi / (1.0 + phi)
            return np.full_like(phi, self.value)

    def __call__(self, porosity) -> np.ndarray:
        """m^2 per triangle. Raises PorosityError naming the first bad triangle."""
        phi = np.asarray(porosity, dtype=np.float64)
        bad = ~(np.isfinite(phi) & (phi >= 0.0) & (phi <= 1.0))
        if np.any(bad):
            e = int(np.argmax(bad))
            raise PorosityError(e, float(phi[e]))
        k = self.raw(phi)
        if self.law == "constant" and not self.value > 0.0:
            raise ValueError(f"constant permeability {self.value} m^2 must be > 0")
        return np.minimum(np.maximum(k, self.floor), self.cap)
