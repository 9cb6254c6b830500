"""Repairing link inertias that MuJoCo's compiler refuses (URDF ``<inertial>``).

MuJoCo refuses a body whose rotational inertia ``I`` [kg·m²] (about its centre of mass)
has a principal moment ``λ_k ≤ 0`` ("inertia must have positive eigenvalues") or breaks
the triangle inequality ``λ_a + λ_b ≥ λ_c`` that every physical rigid body satisfies.
Public URDFs carry such inertias, mostly on tiny decorative links (TIAGo's antennas:
mass 1e-6 kg, a moment of −3.5e-8 kg·m²). :func:`repair_urdf_inertias` repairs them in
the parsed file, so that both engines read the same repaired link:

1. ``I = R diag(λ) Rᵀ`` (eigendecomposition); negative moments are set to 0:
   ``λ' = max(λ, 0)``;
2. if ``λ'`` still breaks the triangle inequality (or has a zero), every moment becomes
   their mean, as MuJoCo's ``balanceinertia`` compiler option does for a diagonal
   inertia; when that mean is 0 too, the small valid inertia
   ``SMALL_INERTIA_RADIUS² · m`` (a point mass spread over a few millimetres) is used;
3. ``I' = R diag(λ') Rᵀ`` is written back (the principal axes are kept).

All-zero inertias are left alone (MuJoCo accepts massless fixed links; a movable one is
refused later with its own message). Each repair is one :class:`InertiaRepair`, which
says whether the link moves with a controlled joint: there the repair changes the
controlled dynamics (a model change, said in the note), elsewhere it changes nothing
that is simulated or estimated.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Collection
from dataclasses import dataclass

import numpy as np

SMALL_INERTIA_RADIUS = 1e-3
"""Radius of gyration [m] of the small valid inertia ``r² m`` used when nothing is left."""

TRIANGLE_RTOL = 1e-9
"""Relative slack of the triangle inequality (round-off of the file's six digits)."""

_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
_ENTRIES = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


@dataclass(frozen=True)
class InertiaRepair:
    """One repaired link.

    Attributes:
        link: The link's name.
        moments: Principal moments of the file's inertia [kg·m²], ascending.
        repaired: Principal moments after the repair [kg·m²], same axes.
        reason: ``"not positive definite"`` or ``"breaks the triangle inequality"``.
    """

    link: str
    moments: tuple[float, ...]
    repaired: tuple[float, ...]
    reason: str

    def note(self, controlled: bool) -> str:
        """The ``model_notes`` sentence; ``controlled``: the link moves with a controlled joint."""
        where = (
            "inside the controlled chain: a model change of the controlled dynamics"
            if controlled
            else "outside the controlled chain: nothing simulated or estimated changes"
        )
        old = ", ".join(f"{v:.3g}" for v in self.moments)
        new = ", ".join(f"{v:.3g}" for v in self.repaired)
        return (
            f"link {self.link!r}: inertia {self.reason} (principal moments {old} kg·m²), "
            f"repaired to {new} kg·m² (balanceinertia rule); {where}"
        )


def repaired_moments(moments: np.ndarray, mass: float) -> np.ndarray | None:
    """The repaired principal moments (module docstring), or None when ``moments`` are valid.

    Args:
        moments: (3,) principal moments [kg·m²], ascending.
        mass: The link's mass [kg] (scale of the small valid inertia).
    """
    lam = np.asarray(moments, dtype=float)
    if not lam.any():
        return None
    slack = TRIANGLE_RTOL * float(np.max(np.abs(lam)))
    if lam[0] > 0 and lam[0] + lam[1] >= lam[2] - slack:
        return None
    fixed = np.maximum(lam, 0.0)
    if fixed[0] <= 0 or fixed[0] + fixed[1] < fixed[2] - slack:
        mean = float(fixed.mean())
        fixed = np.full(3, mean if mean > 0 else SMALL_INERTIA_RADIUS**2 * max(mass, 0.0))
    return fixed if fixed[0] > 0 else None


def repair_urdf_inertias(root: ET.Element) -> list[InertiaRepair]:
    """Repair, in place, every ``<link><inertial><inertia>`` MuJoCo would refuse.

    Returns:
        The repairs, in file order (empty: the tree is unchanged).
    """
    out = []
    for link in root.iter("link"):
        element = link.find("inertial/inertia")
        if element is None:
            continue
        mass_element = link.find("inertial/mass")
        mass = float(mass_element.get("value", 0.0)) if mass_element is not None else 0.0
        ixx, ixy, ixz, iyy, iyz, izz = (float(element.get(k, 0.0)) for k in _KEYS)
        inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        lam, axes = np.linalg.eigh(inertia)
        fixed = repaired_moments(lam, mass)
        if fixed is None:
            continue
        new = axes @ np.diag(fixed) @ axes.T
        for key, (i, j) in zip(_KEYS, _ENTRIES, strict=True):
            element.set(key, repr(float(new[i, j])))
        reason = "not positive definite" if lam[0] <= 0 else "breaks the triangle inequality"
        out.append(
            InertiaRepair(
                str(link.get("name", "?")),
                tuple(float(v) for v in lam),
                tuple(float(v) for v in fixed),
                reason,
            )
        )
    return out


def moved_links(root: ET.Element, joints: Collection[str]) -> set[str]:
    """The URDF links that move with at least one of ``joints`` (their child subtrees)."""
    children: dict[str, list[tuple[str, str]]] = {}
    for joint in root.iter("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            continue
        children.setdefault(str(parent.get("link")), []).append(
            (str(joint.get("name")), str(child.get("link")))
        )
    out: set[str] = set()
    stack = [child for kids in children.values() for name, child in kids if name in set(joints)]
    while stack:
        link = stack.pop()
        if link in out:
            continue
        out.add(link)
        stack.extend(child for _, child in children.get(link, ()))
    return out
