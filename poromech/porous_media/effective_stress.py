"""Effective, net and total stress of unsaturated porous media (seed 000, Eqs. 73-78 and 156).

Conventions: stress positive in tension; pore pressures ``p_w``, ``p_a`` positive in compression;
matric suction ``s = p_a - p_w``; ``psi_w`` = degree of saturation of water, ``psi_a = 1 - psi_w``;
Biot-type coefficient ``B = 1 - K / K_s`` (``K`` drained bulk modulus of the skeleton, ``K_s`` of
the grains). Seed 000 Eq. 156::

    sigma_bar = sigma + B (psi_w p_w + psi_a p_a) 1
              = sigma + B p_a 1 - B psi_w s 1

Net stress ``sigma_net = sigma + p_a 1`` (total stress in excess of the air pressure), so with
passive air at the reference pressure (p_a = 0) and B = 1, ``sigma_bar = sigma_net - S_r s 1``:
suction makes the effective stress more compressive. Saturated limit (psi_w = 1): the Terzaghi /
Biot effective stress ``sigma' = sigma + B p 1`` (seed 000 Eq. 82; seed 002 Eq. 1 with B = 1).

Functions work on Mandel 6-vectors or (3, 3) tensors alike: only the normal components change,
through ``identity_like``.
"""

from __future__ import annotations

import numpy as np


def identity_like(stress: np.ndarray) -> np.ndarray:
    """The identity in the layout of ``stress``: (..., 3, 3) tensors or (..., 6) Mandel vectors."""
    stress = np.asarray(stress, dtype=float)
    if stress.shape[-2:] == (3, 3):
        return np.eye(3)
    if stress.shape[-1] == 6:
        return np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    raise ValueError(f"stress must be (..., 3, 3) or (..., 6), got shape {stress.shape}")


def _add_isotropic(stress, amount):
    """stress + amount * 1, with ``amount`` a scalar or an array over the leading axes."""
    stress = np.asarray(stress, dtype=float)
    eye = identity_like(stress)
    amount = np.asarray(amount, dtype=float)
    return stress + amount.reshape(amount.shape + (1,) * eye.ndim) * eye


def biot_coefficient(drained_bulk_modulus: float, grain_bulk_modulus: float) -> float:
    """B = 1 - K / K_s [-]; incompressible grains (K_s = inf) give B = 1."""
    if not drained_bulk_modulus > 0 or not grain_bulk_modulus > 0:
        raise ValueError("bulk moduli must be positive")
    return 1.0 - drained_bulk_modulus / grain_bulk_modulus


def suction(air_pressure, water_pressure):
    """s = p_a - p_w [Pa]."""
    return np.asarray(air_pressure) - np.asarray(water_pressure)


def mean_pore_pressure(water_pressure, air_pressure, saturation):
    """psi_w p_w + psi_a p_a [Pa, compression positive]: the pressure the fluids exert on the grains."""
    saturation = np.asarray(saturation, dtype=float)
    return saturation * np.asarray(water_pressure) + (1.0 - saturation) * np.asarray(air_pressure)


def effective_stress(total, water_pressure, air_pressure=0.0, saturation=1.0, biot=1.0):
    """sigma_bar = sigma + B (psi_w p_w + psi_a p_a) 1 (Eq. 156)."""
    return _add_isotropic(total, biot * mean_pore_pressure(water_pressure, air_pressure, saturation))


def total_stress(effective, water_pressure, air_pressure=0.0, saturation=1.0, biot=1.0):
    """Inverse of :func:`effective_stress`."""
    return _add_isotropic(effective, -biot * mean_pore_pressure(water_pressure, air_pressure, saturation))


def net_stress(total, air_pressure=0.0):
    """sigma_net = sigma + p_a 1 [Pa]."""
    return _add_isotropic(total, air_pressure)


def effective_from_net(net, suction_value, saturation, air_pressure=0.0, biot=1.0):
    """sigma_bar = sigma_net - (1 - B) p_a 1 - B psi_w s 1: the net stress / suction split (Eqs. 75-77)."""
    shift = (1.0 - biot) * np.asarray(air_pressure) + biot * np.asarray(saturation) * np.asarray(suction_value)
    return _add_isotropic(net, -shift)
