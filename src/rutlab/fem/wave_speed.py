"""Stable step of anisotropic elements: the element eigenvalue bound, as a factor on the Courant estimate.

The element step of :mod:`rutlab.fem.kernels` is the Courant estimate dt_e = L / c with
L = V / A_max (the element's smallest height) and c = sqrt(M / rho), M the material's largest
wave modulus (LS-DYNA's estimate).  For an isotropic material that is the critical step of a
regular mesh: its highest modes alternate along one element direction k, and their frequency
is 2 c / h_k.  For a thin cord-rubber layer it pairs the cord-direction modulus (E1 ~ GPa) with
the layer thickness, across which the layer is as soft as its rubber skim, and is many times
too small: the generated tire's belts get 0.85 us, while the assembled tire's largest
eigenvalue gives a critical step of 6.07 us, set by its rubber (``tests/fem/test_wave_speed.py``).

For anisotropic materials the step is therefore the element eigenvalue bound (Irons &
Treharne 1971; Hughes, The Finite Element Method, 1987, section 9.2): the largest frequency of
the assembled mesh with lumped mass is at most the largest frequency of its elements taken
alone, each with its own share of the lumped mass::

    omega_max^2 <= max_e lambda_max(M_e^-1 K_e),    dt_e = 2 / sqrt(lambda_max(M_e^-1 K_e))

with the one-point element's stiffness at the reference configuration and F = I::

    K_e(ai, bk) = b_aj C_ijkl b_bl / V0   (b the Flanagan-Belytschko gradient vectors, C rotated
                  from the fibre frame)  +  k_hg sum_alpha gamma_alpha,a gamma_alpha,b delta_ik
    M_e         = diag(rho V_a) over the element's eight nodes (the node volumes of the lumping)

The bound needs no regular mesh and no assumption on the mode shape.  On a single cube it is
the Courant estimate with the largest eigenvalue of C (the old estimate); on a thin layer it
finds that the cord stiffness acts along the layer, over the element's in-plane size.  For
isotropic materials the factor is 1 (not computed): there the bound can lie up to sqrt(3) below
the regular mesh's critical step (a nearly incompressible cube's volumetric mode, which its
neighbours do not let it take) and the Courant estimate is kept.

The factor phi_e = dt_e / (L_e / c_e) is computed once, on the reference geometry; the kernel
divides the element's wave speed by it (c_e / phi_e, the speed of the element's highest mode
over its smallest height) in its current-configuration estimate and in the linear bulk
viscosity, so the element's current size enters as before and the viscosity damps the highest
mode at C_lin of critical (:mod:`rutlab.fem.kernels`).  The bound moves with the material frame, so a rigid
rotation leaves phi unchanged; the stiffening of a cord under strain (SVK: a few percent at the
strains of a tire's cords) is covered by the safety factor.
"""

from __future__ import annotations

import numpy as np


def element_eigen_steps(tensor: np.ndarray, frames: np.ndarray, b0: np.ndarray, volume: np.ndarray,
                        gamma: np.ndarray, hourglass_stiffness: np.ndarray, node_volume: np.ndarray,
                        density: float) -> np.ndarray:
    """2 / sqrt(lambda_max(M_e^-1 K_e)) (s) of n elements of one material (module docstring).

    tensor (3, 3, 3, 3) Pa in the fibre frame; frames (n, 3, 3) rows a1, a2, a3; b0 (n, 8, 3) m^2;
    volume (n,) m^3; gamma (n, 4, 8); hourglass_stiffness (n,) N/m; node_volume (n, 8) m^3 (the
    lumping's volume per node); density kg/m^3."""
    c = np.einsum("eai,ebj,eck,edl,abcd->eijkl", frames, frames, frames, frames, tensor)
    k = np.einsum("eaj,eijkl,ebl->eaibk", b0, c, b0) / volume[:, None, None, None, None]
    k_hg = np.einsum("e,eqa,eqb->eab", hourglass_stiffness, gamma, gamma)
    k = (k + np.einsum("eab,ik->eaibk", k_hg, np.eye(3))).reshape(-1, 24, 24)
    scale = np.repeat(1.0 / np.sqrt(density * node_volume), 3, axis=1)
    lam = np.linalg.eigvalsh(k * scale[:, :, None] * scale[:, None, :])[:, -1]
    return 2.0 / np.sqrt(lam)


def element_step_factor(geometry: dict, element_material: np.ndarray, materials, frames: np.ndarray,
                        hourglass_stiffness: np.ndarray) -> np.ndarray:
    """phi (E,): each anisotropic element's eigenvalue-bound step over the kernel's Courant
    estimate L / c at the reference (module docstring; the density cancels); 1 for the
    elements of isotropic materials (those without a ``tensor``).  ``geometry``:
    :func:`rutlab.fem.hex8.compute_reference_geometry` of the mesh."""
    phi = np.ones(element_material.shape[0])
    for mid, material in enumerate(materials):
        idx = np.flatnonzero(element_material == mid)
        if not hasattr(material, "tensor") or idx.size == 0:
            continue
        dt = element_eigen_steps(material.tensor(), frames[idx], geometry["b0"][idx], geometry["volume"][idx],
                                 geometry["gamma"][idx], hourglass_stiffness[idx], geometry["node_volume"][idx],
                                 1.0)
        phi[idx] = dt / (geometry["char_length"][idx] / np.sqrt(material.wave_modulus))
    return phi
