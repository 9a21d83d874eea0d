"""Frozen parameter dataclasses of the planar finger.

All fields carry SI units in their names. Values are validated at construction; an invalid value
raises :class:`ValueError` naming the field and the value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bionic_reflex._validation import Range, as_float_tuple, check_field_ranges, param

# The paper's finger (Sec. IV-A): proximal, middle and distal phalanx.
PAPER_LINK_LENGTHS_M = (0.040, 0.030, 0.020)
PAPER_LINK_MASSES_KG = (6.9580e-3, 5.2185e-3, 3.4790e-3)


@dataclass(frozen=True)
class FingerParams:
    """Inertial and geometric parameters of a planar serial chain of revolute joints about Z.

    Link ``i`` runs from joint ``i`` to joint ``i + 1`` (the last link ends at the fingertip).
    Joint angles are relative: ``q[i]`` is the angle of link ``i`` from link ``i - 1`` (from the
    base +X axis for ``i = 0``), positive counter-clockwise about +Z.

    Parameters
    ----------
    link_lengths_m : tuple of float
        Length of each link, joint to joint (m). Must be > 0.
    link_masses_kg : tuple of float
        Mass of each link (kg). Must be >= 0, with a positive total.
    com_distances_m : tuple of float, optional
        Distance of each link's centre of mass from its proximal joint, along the link (m),
        within the link (``0 <= com <= length``). Default: mid-length (uniform rods).
    link_inertias_kg_m2 : tuple of float, optional
        Moment of inertia of each link about its centre of mass, about Z (kg m^2).
        Default: ``m l^2 / 12`` (uniform slender rods).
    """

    link_lengths_m: tuple[float, ...] = param(range=Range(1e-4, 1.0))
    link_masses_kg: tuple[float, ...] = param(range=Range(0.0, 10.0))
    com_distances_m: tuple[float, ...] | None = param(None, range=Range(0.0, 1.0))
    link_inertias_kg_m2: tuple[float, ...] | None = param(None, range=Range(0.0, 1.0))

    def __post_init__(self) -> None:
        lengths = as_float_tuple("link_lengths_m", self.link_lengths_m)
        masses = as_float_tuple("link_masses_kg", self.link_masses_kg)
        n = len(lengths)
        if n < 1:
            raise ValueError("link_lengths_m must hold at least one link, got ()")
        if len(masses) != n:
            raise ValueError(
                f"link_masses_kg has {len(masses)} entries but link_lengths_m has {n}: {masses!r}"
            )
        for i, v in enumerate(lengths):
            if v <= 0.0:
                raise ValueError(f"link_lengths_m[{i}] must be > 0, got {v!r}")
        for i, v in enumerate(masses):
            if v < 0.0:
                raise ValueError(f"link_masses_kg[{i}] must be >= 0, got {v!r}")
        if sum(masses) <= 0.0:
            raise ValueError(f"link_masses_kg must have a positive total, got {masses!r}")

        if self.com_distances_m is None:
            coms = tuple(0.5 * v for v in lengths)
        else:
            coms = as_float_tuple("com_distances_m", self.com_distances_m)
            if len(coms) != n:
                raise ValueError(
                    f"com_distances_m has {len(coms)} entries but link_lengths_m has {n}: {coms!r}"
                )
            for i, (c, length) in enumerate(zip(coms, lengths, strict=True)):
                if not 0.0 <= c <= length:
                    raise ValueError(
                        f"com_distances_m[{i}] must lie within its link, in [0, "
                        f"link_lengths_m[{i}] = {length!r}] m, got {c!r}"
                    )
        if self.link_inertias_kg_m2 is None:
            inertias = tuple(m * v * v / 12.0 for m, v in zip(masses, lengths, strict=True))
        else:
            inertias = as_float_tuple("link_inertias_kg_m2", self.link_inertias_kg_m2)
            if len(inertias) != n:
                raise ValueError(
                    f"link_inertias_kg_m2 has {len(inertias)} entries but link_lengths_m has "
                    f"{n}: {inertias!r}"
                )
            for i, v in enumerate(inertias):
                if v < 0.0:
                    raise ValueError(f"link_inertias_kg_m2[{i}] must be >= 0, got {v!r}")
        if masses[-1] == 0.0 and inertias[-1] == 0.0:
            raise ValueError(
                f"link_masses_kg[{n - 1}] and link_inertias_kg_m2[{n - 1}] are both 0: the distal "
                "link would have no inertia and the mass matrix would be singular"
            )
        object.__setattr__(self, "link_lengths_m", lengths)
        object.__setattr__(self, "link_masses_kg", masses)
        object.__setattr__(self, "com_distances_m", coms)
        object.__setattr__(self, "link_inertias_kg_m2", inertias)
        check_field_ranges(self)

    @classmethod
    def paper(cls) -> FingerParams:
        """Return the paper's 3-link finger (Sec. IV-A): 40/30/20 mm, uniform rods."""
        return cls(link_lengths_m=PAPER_LINK_LENGTHS_M, link_masses_kg=PAPER_LINK_MASSES_KG)

    @property
    def n_links(self) -> int:
        """Number of links (and joints)."""
        return len(self.link_lengths_m)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Return (lengths, masses, com distances, inertias) as float64 arrays (SI)."""
        return (
            np.array(self.link_lengths_m, dtype=float),
            np.array(self.link_masses_kg, dtype=float),
            np.array(self.com_distances_m, dtype=float),
            np.array(self.link_inertias_kg_m2, dtype=float),
        )
