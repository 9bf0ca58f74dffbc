"""Segment frames and hip angles (vectorised over frames).

Frames are (n, 3, 3) rotation matrices with the segment axes as columns (Plug-in Gait
axes: x anterior, y left, z along the segment towards proximal / superior).
"""

from __future__ import annotations

import numpy as np

from gaitsym.biomech.joint_centres import unit

__all__ = ["thigh_frame", "shank_frame", "foot_frame", "cardan_yxz_rad", "hip_angles_deg"]


def _frame_from_z_and_lateral(z_vec: np.ndarray, lateral_ref: np.ndarray, side: str):
    """z along ``z_vec``; x = z cross ref (right) or ref cross z (left), y = z cross x."""
    z = unit(z_vec)
    x = unit(np.cross(z, lateral_ref) if side == "right" else np.cross(lateral_ref, z))
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)


def thigh_frame(hjc: np.ndarray, kjc: np.ndarray, kne: np.ndarray, side: str) -> np.ndarray:
    """Femur axes: z = KJC->HJC, x normal to the plane (HJC, KJC, KNE) pointing anterior."""
    return _frame_from_z_and_lateral(hjc - kjc, kne - hjc, side)


def shank_frame(kjc: np.ndarray, ajc: np.ndarray, ank: np.ndarray, side: str) -> np.ndarray:
    """Tibia axes: z = AJC->KJC, x normal to the plane (KJC, AJC, ANK) pointing anterior."""
    return _frame_from_z_and_lateral(kjc - ajc, ank - kjc, side)


def foot_frame(ajc: np.ndarray, toe: np.ndarray, shank: np.ndarray) -> np.ndarray:
    """Foot axes: z = TOE->AJC (Plug-in Gait's uncorrected foot), y from the shank's y."""
    z = unit(ajc - toe)
    x = unit(np.cross(shank[..., 1], z))
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)


def cardan_yxz_rad(proximal: np.ndarray, distal: np.ndarray):
    """Angles (a, b, c) of R = P^T D = Ry(a) Rx(b) Rz(c): the flexion-first Cardan sequence
    (about the proximal y, then the floating x, then the distal z)."""
    r = np.einsum("nji,njk->nik", proximal, distal)
    a = np.arctan2(r[:, 0, 2], r[:, 2, 2])
    b = np.arcsin(np.clip(-r[:, 1, 2], -1.0, 1.0))
    c = np.arctan2(r[:, 1, 0], r[:, 1, 1])
    return a, b, c


def hip_angles_deg(pelvis: np.ndarray, thigh: np.ndarray, side: str) -> np.ndarray:
    """Hip angles (n, 3) in degrees, Plug-in Gait signs: flexion +, adduction +, internal
    rotation +. Flexion is the rotation of the thigh about the pelvis' lateral axis."""
    a, b, c = cardan_yxz_rad(pelvis, thigh)
    flex = -a
    if side == "right":
        add, rot = b, c
    else:
        add, rot = -b, -c
    return np.degrees(np.column_stack([flex, add, rot]))
