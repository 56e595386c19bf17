"""The linear-edge milling coefficients with the wear-land terms (``EdgeCoefficients``): one set
per material, scaled per tool, stacked per machine.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym._util.validation import finite_scalar
from cnc_gym.process.materials import Material


@dataclass(frozen=True)
class EdgeCoefficients:
    """Linear-edge milling coefficients and the wear-land terms.

    K_tc, K_rc, K_ac : cutting (shearing) coefficients [Pa]
    K_te, K_re, K_ae : edge (ploughing) coefficients of a sharp tool [N/m]
    flank_stress : sigma_VB, normal stress on the flank wear land [Pa]
    flank_friction : mu_VB on the wear land [-]

    A wear land of width VB adds sigma_VB VB per unit edge length radially and
    mu_VB sigma_VB VB tangentially (Smithey, Kapoor, DeVor 2001; Waldorf et al. 1998):
    K_re(VB) = K_re + sigma_VB VB, K_te(VB) = K_te + mu_VB sigma_VB VB.
    """

    K_tc: float
    K_rc: float
    K_ac: float
    K_te: float
    K_re: float
    K_ae: float
    flank_stress: float
    flank_friction: float

    def __post_init__(self) -> None:
        for name in ("K_tc", "K_rc", "K_ac", "K_te", "K_re", "K_ae", "flank_stress", "flank_friction"):
            object.__setattr__(self, name, finite_scalar(name, getattr(self, name), nonnegative=True))

    @classmethod
    def for_material(cls, material: Material) -> "EdgeCoefficients":
        k_tc, k_rc, k_ac, k_te, k_re, k_ae = material.cutting_coefficients
        return cls(k_tc, k_rc, k_ac, k_te, k_re, k_ae, material.flank_stress, material.flank_friction)

    def edge_terms(self, vb) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(K_te, K_re, K_ae) [N/m] with flank wear VB [m]."""
        vb = np.asarray(vb, dtype=float)
        if np.any(~np.isfinite(vb)) or np.any(vb < 0):
            raise ValueError(f"vb must be non-negative and finite, got {vb}")
        land = self.flank_stress * vb
        return self.K_te + self.flank_friction * land, self.K_re + land, self.K_ae + 0.0 * vb

    def scaled(self, *, K_tc=1.0, K_rc=1.0, K_ac=1.0, K_te=1.0, K_re=1.0, K_ae=1.0, strength=1.0) -> "EdgeCoefficients":
        """A new coefficient set with each coefficient multiplied by its factor (> 0, finite).

        ``strength`` multiplies every cutting and edge coefficient and the wear-land stress
        sigma_VB together -- a harder or stronger work material raises the shear flow stress
        that all of them are proportional to (Altintas 2012, sec. 2.2: K_tc, K_rc ~ tau_s);
        the per-coefficient factors model a tool-to-tool spread (coating, edge preparation).
        mu_VB is unchanged. Works on a :meth:`per_machine` set too (factors then broadcast
        against its (N, 1) fields, e.g. (N, 1) arrays of per-machine factors).
        """
        factors = {"K_tc": K_tc, "K_rc": K_rc, "K_ac": K_ac, "K_te": K_te, "K_re": K_re, "K_ae": K_ae,
                   "strength": strength}
        for name, value in factors.items():
            arr = np.asarray(value, dtype=float)
            if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
                raise ValueError(f"scale factor {name} must be positive and finite, got {value!r}")
        values = {name: getattr(self, name) * factors[name] * strength
                  for name in ("K_tc", "K_rc", "K_ac", "K_te", "K_re", "K_ae")}
        values["flank_stress"] = self.flank_stress * strength
        values["flank_friction"] = self.flank_friction
        if all(np.ndim(v) == 0 for v in values.values()):
            return EdgeCoefficients(**{k: float(v) for k, v in values.items()})
        stacked = object.__new__(EdgeCoefficients)  # a per-machine set: (N, 1) fields
        for name, value in values.items():
            object.__setattr__(stacked, name, np.asarray(value, dtype=float))
        return stacked

    #: The fields in the order of :meth:`table` (the compiled force kernel's columns).
    FIELDS = ("K_tc", "K_rc", "K_ac", "K_te", "K_re", "K_ae", "flank_stress", "flank_friction")

    @classmethod
    def from_table(cls, table) -> "EdgeCoefficients":
        """A :meth:`per_machine` set from an (n, 8) :meth:`table`."""
        table = np.asarray(table, dtype=float)
        if table.ndim != 2 or table.shape[1] != len(cls.FIELDS):
            raise ValueError(f"table must be (n, {len(cls.FIELDS)}) coefficients, got shape {table.shape}")
        stacked = object.__new__(cls)
        for j, name in enumerate(cls.FIELDS):
            object.__setattr__(stacked, name, table[:, j : j + 1].copy())
        return stacked

    def table(self, n: int) -> np.ndarray:
        """(n, 8) the coefficients of each of n machines, columns in ``FIELDS`` order (a
        single set is repeated; a :meth:`per_machine` set gives its rows)."""
        out = np.empty((n, len(self.FIELDS)))
        for j, name in enumerate(self.FIELDS):
            out[:, j] = np.asarray(getattr(self, name), dtype=float).reshape(-1)
        return out

    @staticmethod
    def per_machine(coefficients: "list[EdgeCoefficients]") -> "EdgeCoefficients":
        """One coefficient set per machine, stacked as (N, 1) arrays in the same fields, so
        that ``mechanistic_forces`` evaluates N machines with different materials at once."""
        stacked = object.__new__(EdgeCoefficients)
        for name in ("K_tc", "K_rc", "K_ac", "K_te", "K_re", "K_ae", "flank_stress", "flank_friction"):
            object.__setattr__(stacked, name, np.array([getattr(c, name) for c in coefficients])[:, None])
        return stacked
