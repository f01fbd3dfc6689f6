"""Write naca4412.dat and naca23012.dat from their analytic definitions (Selig format).

Run from this folder: ``python generate_naca.py``. Abbott & von Doenhoff, *Theory of Wing
Sections* (1959), Sec. 6.4 (4-digit thickness and mean line) and Sec. 6.6 (5-digit mean line
230: m = 0.2025, k1 = 15.957); standard thickness with its open trailing edge (0.1015 on x^4,
a base 0.25 % of the chord thick), thickness applied perpendicular to the mean line; 81
cosine-spaced stations per surface, 6 decimals. Independent of morphq's own generator.
"""

from __future__ import annotations

import numpy as np


def thickness(x: np.ndarray, t: float) -> np.ndarray:
    return (
        5 * t * (0.2969 * np.sqrt(x) - 0.1260 * x - 0.3516 * x**2 + 0.2843 * x**3 - 0.1015 * x**4)
    )


def camber_4digit(x: np.ndarray, m: float, p: float) -> tuple[np.ndarray, np.ndarray]:
    zc = np.where(
        x < p, m / p**2 * (2 * p * x - x**2), m / (1 - p) ** 2 * (1 - 2 * p + 2 * p * x - x**2)
    )
    dz = np.where(x < p, 2 * m / p**2 * (p - x), 2 * m / (1 - p) ** 2 * (p - x))
    return zc, dz


def camber_230(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    m, k1 = 0.2025, 15.957
    zc = np.where(
        x < m, k1 / 6 * (x**3 - 3 * m * x**2 + m**2 * (3 - m) * x), k1 * m**3 / 6 * (1 - x)
    )
    dz = np.where(x < m, k1 / 6 * (3 * x**2 - 6 * m * x + m**2 * (3 - m)), -k1 * m**3 / 6)
    return zc, dz


def write(name: str, title: str, t: float, camber) -> None:
    x = 0.5 * (1 - np.cos(np.pi * np.arange(81) / 80))
    yt = thickness(x, t)
    zc, dz = camber(x)
    th = np.arctan(dz)
    xu, zu = x - yt * np.sin(th), zc + yt * np.cos(th)
    xl, zl = x + yt * np.sin(th), zc - yt * np.cos(th)
    pts = np.concatenate([np.column_stack([xu, zu])[::-1], np.column_stack([xl, zl])[1:]])
    with open(name, "w", encoding="utf-8") as f:
        f.write(title + "\n")
        for px, pz in pts:
            f.write(f"{px:9.6f} {pz:10.6f}\n")


if __name__ == "__main__":
    write("naca4412.dat", "NACA 4412", 0.12, lambda x: camber_4digit(x, 0.04, 0.4))
    write("naca23012.dat", "NACA 23012", 0.12, camber_230)
