r"""Analytic equilibrium of an adhered, actively contracting elastic disk.

The cell is modelled as an axisymmetric, linearly elastic disk of radius
:math:`R_C` with a concentric nucleus of radius :math:`R_N`.  Both
compartments carry an isotropic active (contractile) stress and the disk is
anchored to the substrate by an elastic foundation of stiffness density
:math:`Y`, either everywhere in the cell or on an outer adhesive ring only.
The radial displacement is piecewise a combination of modified Bessel
functions (adhered regions) or of :math:`r` and :math:`1/r` (free regions);
the coefficients follow from regularity at the axis, continuity of the
displacement and of the radial traction at every interface, and a free outer
edge.  See ``docs/analytic.md`` for the derivation.

Units: lengths in µm, Young's moduli and the active stress in kPa
(= nN/µm²).  In plane stress all moduli and stresses are integrated over the
thickness :math:`d` (nN/µm) and the adhesion density is in nN/µm³; in plane
strain stresses are in kPa and the adhesion density is in nN/µm⁴ (kPa/µm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real

import numpy as np
from scipy.special import ive, kve

__all__ = ["AdheredDisk", "adhered_disk_displacement"]

_GEOMETRIES = ("plane-stress", "plane-strain")


@dataclass(frozen=True)
class _Region:
    """One annulus ``start <= r < end`` with constant coefficients."""

    start: float  # inner radius, µm
    end: float  # outer radius, µm
    lame_lambda: float  # λ (nN/µm in plane stress, kPa in plane strain)
    lame_mu: float  # μ
    active: float  # s, isotropic active stress (same unit as λ)
    adhesion: float  # Y
    innermost: bool

    @property
    def longitudinal(self) -> float:
        """P-wave-like modulus λ + 2μ."""
        return self.lame_lambda + 2.0 * self.lame_mu

    @property
    def decay_length(self) -> float:
        """Adhesion length l = sqrt((λ+2μ)/Y); ``inf`` when Y = 0."""
        if self.adhesion == 0.0:
            return math.inf
        return math.sqrt(self.longitudinal / self.adhesion)


def _ive1_over_x(x: np.ndarray) -> np.ndarray:
    """``ive(1, x) / x`` with its limit 1/2 at ``x = 0``."""
    x = np.asarray(x, dtype=float)
    out = np.full_like(x, 0.5)
    nonzero = x != 0.0
    out[nonzero] = ive(1, x[nonzero]) / x[nonzero]
    return out


def _basis(region: _Region, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scaled basis functions of one region and their derivatives.

    Returns ``(phi, dphi, phi_over_r)``, each of shape ``(2, r.size)``: row 0
    is the regular solution (I1 or r), row 1 the one singular at the axis
    (K1 or 1/r).  For the innermost region row 1 is set to zero (its
    coefficient is fixed to zero by the regularity condition).

    With ``x = r/l`` the adhered basis is

        phi_0 = ive(1, x) exp((r - end)/l)   = I1(x) exp(-end/l),
        phi_1 = kve(1, x) exp(-(r - start)/l) = K1(x) exp(start/l),

    both of modulus <= O(1) inside the region, so no overflow occurs for any
    r/l.  The free basis is ``r/end`` and ``start/r``.
    """
    r = np.asarray(r, dtype=float)
    phi = np.zeros((2, r.size))
    dphi = np.zeros((2, r.size))
    phi_r = np.zeros((2, r.size))
    if region.adhesion > 0.0:
        ell = region.decay_length
        x = r / ell
        grow = np.exp((r - region.end) / ell)
        i1 = ive(1, x)
        i1_x = _ive1_over_x(x)
        phi[0] = i1 * grow
        dphi[0] = (ive(0, x) - i1_x) * grow / ell  # I1' = I0 - I1/x
        phi_r[0] = i1_x * grow / ell
        if not region.innermost:
            decay = np.exp(-(r - region.start) / ell)
            k1 = kve(1, x)
            phi[1] = k1 * decay
            dphi[1] = (-kve(0, x) - k1 / x) * decay / ell  # K1' = -K0 - K1/x
            phi_r[1] = k1 / x * decay / ell
    else:
        phi[0] = r / region.end
        dphi[0] = 1.0 / region.end
        phi_r[0] = 1.0 / region.end
        if not region.innermost:
            phi[1] = region.start / r
            dphi[1] = -region.start / r**2
            phi_r[1] = region.start / r**2
    return phi, dphi, phi_r


def _lame(modulus: float, poisson: float, thickness: float, geometry: str) -> tuple[float, float]:
    """(λ, μ) of one compartment for the chosen geometry."""
    if geometry == "plane-stress":
        lam = poisson * modulus * thickness / (1.0 - poisson**2)
        mu = modulus * thickness / (2.0 * (1.0 + poisson))
    else:
        lam = poisson * modulus / ((1.0 + poisson) * (1.0 - 2.0 * poisson))
        mu = modulus / (2.0 * (1.0 + poisson))
    return lam, mu


def _check_real(name: str, value, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, Real):
        raise TypeError(f"{name} must be a real number (in {unit}), got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        shown = f"{value} {unit}".strip()
        raise ValueError(f"{name} = {shown} is not finite; {name} must be a finite number")
    return value


def _out_of_range(name: str, value: float, unit: str, allowed: str) -> ValueError:
    shown = f"{value:g} {unit}".strip()
    return ValueError(f"{name} = {shown} is outside the allowed range {allowed}")


def _parameter_units(geometry: str) -> dict:
    """Unit of each numeric parameter of :class:`AdheredDisk` in ``geometry``."""
    length, modulus = "µm", "kPa"
    return dict(cell_radius=length, nucleus_radius=length, cytoplasm_modulus=modulus,
                nucleus_modulus=modulus,
                adhesion="nN/µm³" if geometry == "plane-stress" else "nN/µm⁴",
                active_stress=modulus, cytoplasm_poisson="", nucleus_poisson="", f="",
                ring_radius=length, thickness=length)


def _check_ranges(values: dict, geometry: str, adhesion_unit: str) -> None:
    """ValueError naming the first parameter of :class:`AdheredDisk` outside
    its allowed range (``values``: the checked real numbers)."""
    cell_radius = values["cell_radius"]
    if not cell_radius > 0.0:
        raise _out_of_range("cell_radius", cell_radius, "µm", "cell_radius > 0 µm")
    for name in ("nucleus_radius", "ring_radius"):
        if not 0.0 <= values[name] < cell_radius:
            raise _out_of_range(name, values[name], "µm",
                                f"0 <= {name} < cell_radius = {cell_radius:g} µm")
    for name in ("cytoplasm_modulus", "nucleus_modulus"):
        if not values[name] > 0.0:
            raise _out_of_range(name, values[name], "kPa", f"{name} > 0 kPa")
    if not values["adhesion"] >= 0.0:
        raise _out_of_range("adhesion", values["adhesion"], adhesion_unit,
                            f"adhesion >= 0 {adhesion_unit}")
    plane_stress = geometry == "plane-stress"
    upper = "<= 0.5" if plane_stress else "< 0.5"
    for name in ("cytoplasm_poisson", "nucleus_poisson"):
        value = values[name]
        if not (-1.0 < value <= 0.5 if plane_stress else -1.0 < value < 0.5):
            raise _out_of_range(name, value, "", f"-1 < {name} {upper} ({geometry})")
    if not 0.0 <= values["f"] <= 1.0:
        raise _out_of_range("f", values["f"], "", "0 <= f <= 1")
    if not values["thickness"] > 0.0:
        raise _out_of_range("thickness", values["thickness"], "µm", "thickness > 0 µm")


class AdheredDisk:
    r"""Equilibrium of an adhered, actively contracting disk with a nucleus.

    Small-strain, axisymmetric linear elasticity of a disk of radius
    ``cell_radius`` containing a concentric nucleus of radius
    ``nucleus_radius``, bound to the substrate by an elastic foundation.
    The solution is computed once at construction; the instance is
    immutable.

    Parameters
    ----------
    cell_radius : float
        Cell radius :math:`R_C`, µm; > 0.
    nucleus_radius : float
        Nucleus radius :math:`R_N`, µm; ``0 <= nucleus_radius <
        cell_radius``.  0 means no nucleus.
    cytoplasm_modulus : float
        Young's modulus :math:`E_C` of the cytoplasm, kPa; > 0.
    nucleus_modulus : float
        Young's modulus :math:`E_N` of the nucleus, kPa; > 0.
    adhesion : float
        Foundation stiffness density :math:`Y_0`, nN/µm³ in plane stress
        (force per area per displacement), nN/µm⁴ = kPa/µm in plane strain;
        >= 0.
    active_stress : float
        Active stress :math:`\sigma_0`, kPa; > 0 is contractile.  Any finite
        value.
    cytoplasm_poisson, nucleus_poisson : float, optional
        Poisson ratios :math:`\nu_C, \nu_N` (dimensionless), default 0.5;
        ``-1 < nu <= 0.5`` in plane stress, ``-1 < nu < 0.5`` in plane
        strain.
    f : float, optional
        Fraction by which the nuclear active stress is reduced (the nucleus
        carries :math:`(1-f)\sigma_0`), dimensionless, ``0 <= f <= 1``;
        default 0.
    ring_radius : float, optional
        Inner radius :math:`R_Y` of the adhesive ring, µm,
        ``0 <= ring_radius < cell_radius``.  Adhesion acts on
        :math:`R_Y \le r \le R_C`; 0 (default) means adhesion everywhere.
    thickness : float, optional
        Cell thickness :math:`d`, µm; > 0, default 1.  Used only in plane
        stress.
    geometry : {"plane-stress", "plane-strain"}, optional
        Plane-stress thin disk (default) or plane strain.

    Raises
    ------
    ValueError
        If a parameter is non-finite or outside its allowed range; the
        message names the parameter, its value, unit and the allowed range.
    TypeError
        If a numeric parameter is not a real number.

    Notes
    -----
    Compartment :math:`\alpha \in \{C, N\}` has the (thickness-integrated in
    plane stress) Lamé coefficients

    .. math::

        \lambda_\alpha = \frac{\nu_\alpha E_\alpha d}{1-\nu_\alpha^2},\quad
        \mu_\alpha = \frac{E_\alpha d}{2(1+\nu_\alpha)}
        \quad\text{(plane stress)},\qquad
        \lambda_\alpha = \frac{\nu_\alpha E_\alpha}{(1+\nu_\alpha)(1-2\nu_\alpha)},\quad
        \mu_\alpha = \frac{E_\alpha}{2(1+\nu_\alpha)}
        \quad\text{(plane strain)},

    and the active stress :math:`s_C = \sigma_0 d`,
    :math:`s_N = (1-f)\sigma_0 d` (no factor :math:`d` in plane strain).
    With :math:`\varepsilon_{rr} = u'`, :math:`\varepsilon_{\theta\theta} =
    u/r`,

    .. math::

        \Sigma_{rr} = (\lambda+2\mu) u' + \lambda u/r + s,\qquad
        \Sigma_{\theta\theta} = \lambda u' + (\lambda+2\mu) u/r + s,

    and force balance
    :math:`\Sigma_{rr}' + (\Sigma_{rr}-\Sigma_{\theta\theta})/r = Y u`
    becomes, in each region of constant coefficients,

    .. math::

        (\lambda+2\mu)\left(u'' + \frac{u'}{r} - \frac{u}{r^2}\right) = Y u .

    Hence :math:`u = A I_1(r/\ell) + B K_1(r/\ell)` with
    :math:`\ell = \sqrt{(\lambda+2\mu)/Y}` where :math:`Y = Y_0 > 0`, and
    :math:`u = a r + b/r` where :math:`Y = 0`.  The regions are separated by
    the sorted distinct radii :math:`\{R_N, R_Y\} \cap (0, R_C)`.  The
    :math:`2n` coefficients of :math:`n` regions follow from :math:`u(0)=0`
    (no :math:`K_1` or :math:`1/r` term at the axis), continuity of
    :math:`u` and :math:`\Sigma_{rr}` at every interface and
    :math:`\Sigma_{rr}(R_C) = 0`.  Exponentially scaled Bessel functions
    keep the system well scaled for :math:`R_C/\ell` of several hundred.

    At an interface radius the fields are those of the outer region (this
    matters only for :math:`\Sigma_{\theta\theta}`, which jumps there).

    Examples
    --------
    >>> disk = AdheredDisk(cell_radius=12.5, nucleus_radius=6.25,
    ...                    cytoplasm_modulus=1.0, nucleus_modulus=10.0,
    ...                    adhesion=0.8, active_stress=1.0)
    >>> disk.edge_displacement < 0
    True
    """

    _PARAMETERS = (
        "cell_radius",
        "nucleus_radius",
        "cytoplasm_modulus",
        "nucleus_modulus",
        "adhesion",
        "active_stress",
        "cytoplasm_poisson",
        "nucleus_poisson",
        "f",
        "ring_radius",
        "thickness",
        "geometry",
    )

    def __init__(
        self,
        *,
        cell_radius,
        nucleus_radius,
        cytoplasm_modulus,
        nucleus_modulus,
        adhesion,
        active_stress,
        cytoplasm_poisson=0.5,
        nucleus_poisson=0.5,
        f=0.0,
        ring_radius=0.0,
        thickness=1.0,
        geometry="plane-stress",
    ):
        values = self._validated(dict(
            cell_radius=cell_radius, nucleus_radius=nucleus_radius,
            cytoplasm_modulus=cytoplasm_modulus, nucleus_modulus=nucleus_modulus,
            adhesion=adhesion, active_stress=active_stress,
            cytoplasm_poisson=cytoplasm_poisson, nucleus_poisson=nucleus_poisson, f=f,
            ring_radius=ring_radius, thickness=thickness, geometry=geometry))
        for name, value in values.items():
            object.__setattr__(self, name, value)

        object.__setattr__(self, "_regions", self._build_regions())
        object.__setattr__(self, "_coefficients", self._solve())

    # ------------------------------------------------------------------
    # construction helpers
    # ------------------------------------------------------------------
    def __setattr__(self, name, value):
        raise AttributeError(f"{type(self).__name__} is immutable; create a new instance instead")

    @classmethod
    def _validated(cls, given: dict) -> dict:
        """The parameters ``given`` (name → value) as checked real numbers,
        in the order of ``_PARAMETERS`` (the first bad one is reported)."""
        geometry = given["geometry"]
        if geometry not in _GEOMETRIES:
            raise ValueError(
                f"geometry = {geometry!r} is not one of " + ", ".join(repr(g) for g in _GEOMETRIES)
            )
        units = _parameter_units(geometry)
        values = {name: _check_real(name, given[name], units[name])
                  for name in cls._PARAMETERS if name != "geometry"}
        _check_ranges(values, geometry, units["adhesion"])
        values["geometry"] = geometry
        return values

    def _build_regions(self) -> tuple[_Region, ...]:
        factor = self.thickness if self.geometry == "plane-stress" else 1.0
        lam_c, mu_c = _lame(self.cytoplasm_modulus, self.cytoplasm_poisson, self.thickness, self.geometry)
        lam_n, mu_n = _lame(self.nucleus_modulus, self.nucleus_poisson, self.thickness, self.geometry)
        s_c = self.active_stress * factor
        s_n = (1.0 - self.f) * self.active_stress * factor
        breaks = sorted({b for b in (self.nucleus_radius, self.ring_radius) if 0.0 < b < self.cell_radius})
        edges = [0.0, *breaks, self.cell_radius]
        regions = []
        for k, (start, end) in enumerate(zip(edges[:-1], edges[1:])):
            in_nucleus = end <= self.nucleus_radius
            adhered = self.ring_radius == 0.0 or start >= self.ring_radius
            regions.append(
                _Region(
                    start=start,
                    end=end,
                    lame_lambda=lam_n if in_nucleus else lam_c,
                    lame_mu=mu_n if in_nucleus else mu_c,
                    active=s_n if in_nucleus else s_c,
                    adhesion=self.adhesion if adhered else 0.0,
                    innermost=k == 0,
                )
            )
        return tuple(regions)

    @staticmethod
    def _rows(region: _Region, r: float) -> tuple[np.ndarray, np.ndarray]:
        """Displacement and elastic radial stress of both basis functions at r."""
        phi, dphi, phi_r = _basis(region, np.array([r]))
        sigma = region.longitudinal * dphi[:, 0] + region.lame_lambda * phi_r[:, 0]
        return phi[:, 0], sigma

    def _solve(self) -> np.ndarray:
        regions = self._regions
        n = len(regions)
        matrix = np.zeros((2 * n, 2 * n))
        rhs = np.zeros(2 * n)
        # Regularity at the axis: no K1 (or 1/r) term in the innermost region.
        matrix[0, 1] = 1.0
        row = 1
        for k in range(n - 1):
            inner, outer = regions[k], regions[k + 1]
            radius = inner.end
            u_in, s_in = self._rows(inner, radius)
            u_out, s_out = self._rows(outer, radius)
            cols_in = slice(2 * k, 2 * k + 2)
            cols_out = slice(2 * k + 2, 2 * k + 4)
            matrix[row, cols_in] = u_in
            matrix[row, cols_out] = -u_out
            row += 1
            # total Σ_rr continuous: σ_in + s_in = σ_out + s_out
            matrix[row, cols_in] = s_in
            matrix[row, cols_out] = -s_out
            rhs[row] = outer.active - inner.active
            row += 1
        _, s_edge = self._rows(regions[-1], self.cell_radius)
        matrix[row, 2 * n - 2 : 2 * n] = s_edge
        rhs[row] = -regions[-1].active
        # Row equilibration: displacement and stress rows carry different units.
        scale = np.max(np.abs(matrix), axis=1)
        matrix /= scale[:, None]
        rhs /= scale
        return np.linalg.solve(matrix, rhs)

    # ------------------------------------------------------------------
    # field evaluation
    # ------------------------------------------------------------------
    def _fields(self, radius) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
        """u, u', u/r and the active stress at ``radius`` (NaN beyond R_C)."""
        r = np.asarray(radius, dtype=float)
        scalar = r.ndim == 0
        flat = np.atleast_1d(r).ravel()
        if np.any(flat < 0.0):
            raise ValueError("radius must be >= 0 µm (distance from the cell centre)")
        u = np.full(flat.shape, np.nan)
        du = np.full(flat.shape, np.nan)
        u_r = np.full(flat.shape, np.nan)
        s = np.full(flat.shape, np.nan)
        inside = flat <= self.cell_radius  # also False for NaN
        breaks = np.array([reg.start for reg in self._regions[1:]])
        index = np.searchsorted(breaks, flat, side="right")
        for k, region in enumerate(self._regions):
            mask = inside & (index == k)
            if not np.any(mask):
                continue
            phi, dphi, phi_r = _basis(region, flat[mask])
            coef = self._coefficients[2 * k : 2 * k + 2]
            u[mask] = coef @ phi
            du[mask] = coef @ dphi
            u_r[mask] = coef @ phi_r
            s[mask] = region.active
        return u, du, u_r, s, scalar

    def _region_moduli(self, radius) -> tuple[np.ndarray, np.ndarray]:
        flat = np.atleast_1d(np.asarray(radius, dtype=float)).ravel()
        breaks = np.array([reg.start for reg in self._regions[1:]])
        index = np.searchsorted(breaks, flat, side="right")
        index = np.clip(index, 0, len(self._regions) - 1)
        lam = np.array([reg.lame_lambda for reg in self._regions])[index]
        mu = np.array([reg.lame_mu for reg in self._regions])[index]
        return lam, mu

    @staticmethod
    def _shape(values: np.ndarray, radius, scalar: bool):
        if scalar:
            return float(values[0])
        return values.reshape(np.shape(radius))

    def displacement(self, radius):
        """Radial displacement :math:`u_r(r)`.

        Parameters
        ----------
        radius : float or array_like
            Distance from the cell centre, µm, >= 0.

        Returns
        -------
        float or numpy.ndarray
            :math:`u_r` in µm (negative = inwards), same shape as
            ``radius``; NaN where ``radius > cell_radius``.

        Raises
        ------
        ValueError
            If any radius is negative.
        """
        u, _, _, _, scalar = self._fields(radius)
        return self._shape(u, radius, scalar)

    def radial_stress(self, radius):
        r"""Total radial stress :math:`\Sigma_{rr}(r)`, including the active part.

        Parameters
        ----------
        radius : float or array_like
            Distance from the cell centre, µm, >= 0.

        Returns
        -------
        float or numpy.ndarray
            :math:`\Sigma_{rr} = (\lambda+2\mu)u' + \lambda u/r + s`, in
            nN/µm (plane stress, thickness-integrated) or kPa (plane strain);
            NaN where ``radius > cell_radius``.
        """
        u, du, u_r, s, scalar = self._fields(radius)
        lam, mu = self._region_moduli(radius)
        return self._shape((lam + 2 * mu) * du + lam * u_r + s, radius, scalar)

    def hoop_stress(self, radius):
        r"""Total hoop stress :math:`\Sigma_{\theta\theta}(r)`, including the active part.

        Parameters
        ----------
        radius : float or array_like
            Distance from the cell centre, µm, >= 0.

        Returns
        -------
        float or numpy.ndarray
            :math:`\Sigma_{\theta\theta} = \lambda u' + (\lambda+2\mu) u/r +
            s`, in nN/µm (plane stress) or kPa (plane strain); NaN where
            ``radius > cell_radius``.  At an interface radius the value of
            the outer region is returned (the hoop stress jumps there).
        """
        u, du, u_r, s, scalar = self._fields(radius)
        lam, mu = self._region_moduli(radius)
        return self._shape(lam * du + (lam + 2 * mu) * u_r + s, radius, scalar)

    def stress_trace(self, radius):
        r"""In-plane stress trace :math:`\Sigma_{rr} + \Sigma_{\theta\theta}`.

        Parameters
        ----------
        radius : float or array_like
            Distance from the cell centre, µm, >= 0.

        Returns
        -------
        float or numpy.ndarray
            :math:`2(\lambda+\mu)(u' + u/r) + 2s`, in nN/µm (plane stress)
            or kPa (plane strain); NaN where ``radius > cell_radius``.
        """
        u, du, u_r, s, scalar = self._fields(radius)
        lam, mu = self._region_moduli(radius)
        return self._shape(2 * (lam + mu) * (du + u_r) + 2 * s, radius, scalar)

    @property
    def edge_displacement(self) -> float:
        """Radial displacement at the cell edge :math:`u_r(R_C)`, µm."""
        return self.displacement(self.cell_radius)

    def __repr__(self) -> str:
        args = ", ".join(f"{name}={getattr(self, name)!r}" for name in self._PARAMETERS)
        return f"{type(self).__name__}({args})"


def adhered_disk_displacement(radius, **parameters):
    """Radial displacement of an :class:`AdheredDisk`, in one call.

    Parameters
    ----------
    radius : float or array_like
        Distance from the cell centre, µm, >= 0.
    **parameters
        Keyword arguments of :class:`AdheredDisk` (``cell_radius`` in µm,
        ``nucleus_radius`` in µm, ``cytoplasm_modulus`` and
        ``nucleus_modulus`` in kPa, ``adhesion`` in nN/µm³, ``active_stress``
        in kPa, ...).

    Returns
    -------
    float or numpy.ndarray
        :math:`u_r` in µm, NaN where ``radius > cell_radius``.
    """
    return AdheredDisk(**parameters).displacement(radius)
