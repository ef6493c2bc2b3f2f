"""Algebraic conic fits of image curves: a x^2 + b xy + c y^2 + d x + e y + f = 0 through
points given in pixels, the discriminant that tells ellipse from hyperbola, and the
fit residual in pixels."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ConicFit:
    """A conic fitted to image points. Coefficients (a, b, c, d, e, f) act on normalised
    coordinates ``(p - centre) / scale`` (p in px), unit norm."""

    coefficients: np.ndarray
    centre: np.ndarray  # px
    scale: float  # px
    max_residual_px: float  # largest Sampson (first-order geometric) distance, px

    @property
    def normalised_discriminant(self) -> float:
        """(b^2 - 4ac) / (2a^2 + b^2 + 2c^2), in [-1, 1]: -1 a circle, < 0 an ellipse,
        0 a parabola or a degenerate (line) conic, > 0 a hyperbola, 1 a rectangular one.
        Invariant to rotating, shifting and uniformly scaling the image."""
        a, b, c = self.coefficients[:3]
        return float((b * b - 4 * a * c) / (2 * a * a + b * b + 2 * c * c))

    def values(self, x_px: np.ndarray, y_px: np.ndarray) -> np.ndarray:
        """The conic's polynomial at pixel coordinates (zero on the curve), for contours."""
        x = (np.asarray(x_px) - self.centre[0]) / self.scale
        y = (np.asarray(y_px) - self.centre[1]) / self.scale
        return _monomials(x, y) @ self.coefficients


def _monomials(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.stack([x * x, x * y, y * y, x, y, np.ones_like(x)], axis=-1)


def fit_conic(points_px: np.ndarray) -> ConicFit:
    """Least-squares algebraic conic through image points (k >= 6, shape (k, 2), px):
    the right singular vector of the monomial matrix with the smallest singular value,
    after centring and scaling the points for conditioning."""
    points_px = np.asarray(points_px, dtype=float)
    if len(points_px) < 6:
        raise ValueError(f"a conic fit needs at least 6 points, got {len(points_px)}")
    centre = points_px.mean(axis=0)
    scale = float(np.sqrt(np.mean(np.sum((points_px - centre) ** 2, axis=1))))
    x, y = ((points_px - centre) / scale).T
    monomials = _monomials(x, y)
    coefficients = np.linalg.svd(monomials)[2][-1]
    a, b, c, d, e, _ = coefficients
    gradient = np.hypot(2 * a * x + b * y + d, b * x + 2 * c * y + e)
    sampson = np.abs(monomials @ coefficients) / gradient * scale
    return ConicFit(coefficients, centre, scale, float(sampson.max()))


def line_width_px(points_px: np.ndarray) -> float:
    """Largest distance (px) of image points from their principal line: 0 for points
    on one line segment, the degenerate conic of the report's crease."""
    offsets = np.asarray(points_px, dtype=float) - np.mean(points_px, axis=0)
    normal = np.linalg.svd(offsets)[2][-1]
    return float(np.max(np.abs(offsets @ normal)))
