"""Numerical parts with a rigid connection block, for the VPT, VP-coupling and FBS tests.

A part is a rigid *flange* (six coordinates: the translations and rotations of its
virtual point, labelled ``<name>:VP1+X`` … ``+RZ``) carrying lumped masses rigidly, plus
point masses (three coordinates each, ``<name>:<node>+X/Y/Z``) hung on it by isotropic
springs at their own positions, optionally grounded by soft springs. Triaxial sensors
and impacts sit on the flange: the model observes them through the rigid modes
(:func:`pyibs.vpt.interface_modes`), so a VPT of their IRFs is exact by construction.
"""

from __future__ import annotations

import numpy as np

from pyibs import vpt
from pyibs.models import FEModel

AXES = ("+X", "+Y", "+Z")


def _rigid(r: np.ndarray) -> np.ndarray:
    """3 × 6 map of the flange's coordinates to the displacement of a point at ``r``."""
    skew = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    return np.hstack([np.eye(3), -skew])


def flange_part(
    name: str,
    rng: np.random.Generator,
    *,
    vp=(0.0, 0.0, 0.0),
    n_masses: int = 2,
    support: float = 0.0,
    rayleigh=(40.0, 2e-6),
):
    """A part, its sensor and impact tables and its virtual point (seeded by ``rng``).

    Returns ``(model, sensors, impacts, point, masses)``: an :class:`FEModel` observing
    VP, point-mass, sensor and impact labels; the two :class:`pyibs.vpt.Positions`
    tables; the :class:`pyibs.vpt.VirtualPoint`; the point-mass DOF labels.
    """
    vp = np.asarray(vp, dtype=float)
    size = 0.04  # m: the flange's extent
    lumps = vp + rng.uniform(-size, size, (4, 3))
    m_f = np.zeros((6, 6))
    for p in lumps:
        a = _rigid(p - vp)
        m_f += 0.1 * a.T @ a  # 0.1 kg each
    n = 6 + 3 * n_masses
    M, K = np.zeros((n, n)), np.zeros((n, n))
    M[:6, :6] = m_f
    masses = []
    for j in range(n_masses):
        pos = vp + rng.uniform(-3 * size, 3 * size, 3)
        sl = slice(6 + 3 * j, 9 + 3 * j)
        M[sl, sl] = np.eye(3) * rng.uniform(0.2, 0.5)
        k = rng.uniform(2e6, 6e6)
        a = _rigid(pos - vp)
        K[:6, :6] += k * a.T @ a
        K[:6, sl] -= k * a.T
        K[sl, :6] -= k * a
        K[sl, sl] += k * np.eye(3)
        K[sl, sl] += support * np.eye(3)
        masses += [f"{name}:{j + 1}{d}" for d in AXES]
    point = f"{name}:VP1"
    sensors = vpt.Positions.join(
        [
            vpt.Positions.triaxial(
                f"{name}:{101 + s}",
                vp + rng.uniform(-size, size, 3),
                np.linalg.qr(rng.normal(size=(3, 3)))[0],
            )
            for s in range(3)
        ]
    )
    dirs = np.eye(3)[[0, 1, 2, 0, 1, 2, 2, 0, 1]] * rng.choice([-1.0, 1.0], (9, 1))
    hit_labels = tuple(
        f"{name}:{201 + i}{'+' if d.sum() > 0 else '-'}{'XYZ'[int(np.argmax(np.abs(d)))]}"
        for i, d in enumerate(dirs)
    )
    impacts = vpt.Positions(hit_labels, vp + rng.uniform(-size, size, (9, 3)), dirs)
    obs = [np.eye(n)]
    for table in (sensors, impacts):
        rows = np.zeros((len(table), n))
        rows[:, :6] = vpt.interface_modes(table, vp)
        obs.append(rows)
    labels = (*vpt.vp_labels(point), *masses, *sensors.labels, *impacts.labels)
    alpha, beta = rayleigh
    model = FEModel(M, alpha * M + beta * K, K, labels, np.vstack(obs))
    vpoint = vpt.VirtualPoint(point, vp, sensors.labels, impacts.labels)
    return model, sensors, impacts, vpoint, tuple(masses)
