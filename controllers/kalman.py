"""The report's Kalman filter (section 3.2.2) tracking the features and the Jacobian.

State x = [s, rows of J] with m features and n joints (m + m*n entries); transition
x(k+1) = [[I, W], [0, I]] x(k) + v, W = blockdiag(w^T, ..., w^T) built from the joint
displacement w (rad); measurement y = [I 0] x + r; Var(r) = alpha I (px^2). The report
takes Var(v) = beta I; here Var(v) = diag(beta_s I_m, beta I_mn), and beta_s = beta
gives the report's choice. They are apart because the two blocks have different units
(px^2 and (px/rad)^2): noise on the s block makes the filter explain a surprise by a
drifting s instead of a changed J, so J follows the PKM less closely. Built on
``filterpy.kalman.KalmanFilter``.

A feature not measured at a step (hidden: ``visible`` False in its row) is predicted
but not corrected: its s keeps moving by its row of J times w, and its row of J keeps
its value while its variance grows.
"""

from __future__ import annotations

import numpy as np


def transition_matrix(w: np.ndarray, n_features: int) -> np.ndarray:
    """[[I_m, W], [0, I_mn]] for joint displacement ``w`` (n,) rad."""
    w = np.asarray(w, dtype=float)
    n = len(w)
    size = n_features * (n + 1)
    transition = np.eye(size)
    transition[:n_features, n_features:] = np.kron(np.eye(n_features), w[None, :])
    return transition


def noise_variances(alpha: float, beta: float, beta_s: float | None) -> tuple[float, float, float]:
    """(alpha, beta, beta_s) as floats, beta_s = beta when None (the report's single
    beta); ValueError unless alpha > 0 and both betas >= 0."""
    beta_s = beta if beta_s is None else beta_s
    if alpha <= 0 or beta < 0 or beta_s < 0:
        raise ValueError(f"need alpha > 0, beta >= 0, beta_s >= 0; got {alpha}, {beta}, {beta_s}")
    return float(alpha), float(beta), float(beta_s)


def checked_jacobian(jacobian: np.ndarray, m: int, n: int) -> np.ndarray:
    """``jacobian`` as a float (m, n) array, px/rad; ValueError for another shape."""
    jacobian = np.asarray(jacobian, dtype=float)
    if jacobian.shape != (m, n):
        raise ValueError(f"jacobian must be {(m, n)}, got {jacobian.shape}")
    return jacobian


class FeatureJacobianFilter:
    """Tracks s (px) and J (px/rad) from the features measured after each move."""

    def __init__(
        self,
        n_features: int,
        n_joints: int,
        alpha: float,
        beta: float,
        beta_s: float | None = None,
    ) -> None:
        alpha, beta, beta_s = noise_variances(alpha, beta, beta_s)
        # Imported here: filterpy brings scipy.stats (about 1 s), which only this filter needs.
        from filterpy.kalman import KalmanFilter

        self.m, self.n = int(n_features), int(n_joints)
        self.alpha, self.beta, self.beta_s = alpha, beta, beta_s
        self.kf = KalmanFilter(dim_x=self.m * (self.n + 1), dim_z=self.m)
        self.kf.H = np.hstack([np.eye(self.m), np.zeros((self.m, self.m * self.n))])
        self.kf.R = self.alpha * np.eye(self.m)
        self.kf.Q = np.diag(
            np.concatenate([np.full(self.m, self.beta_s), np.full(self.m * self.n, self.beta)])
        )

    def start(self, s: np.ndarray, jacobian: np.ndarray, jacobian_variance: float) -> None:
        """Initial state: features ``s`` (m,) px, ``jacobian`` (m, n) px/rad, with variance
        alpha on s and ``jacobian_variance`` ((px/rad)^2) on each Jacobian entry."""
        jacobian = checked_jacobian(jacobian, self.m, self.n)
        self.kf.x = np.concatenate([np.asarray(s, float), jacobian.ravel()])[:, None]
        variances = np.concatenate(
            [np.full(self.m, self.alpha), np.full(self.m * self.n, float(jacobian_variance))]
        )
        self.kf.P = np.diag(variances)

    def update(self, w: np.ndarray, y: np.ndarray, visible: np.ndarray | None = None) -> None:
        """Predict across joint displacement ``w`` (n,) rad, then correct with the
        measured features ``y`` (m,) px: the rows ``visible`` (m,) bool, or all (None)."""
        self.kf.predict(F=transition_matrix(w, self.m))
        y = np.asarray(y, dtype=float)
        if visible is None:
            self.kf.update(y[:, None])
        elif visible.any():
            rows = np.flatnonzero(visible)
            self.kf.update(y[rows, None], R=self.alpha * np.eye(len(rows)), H=self.kf.H[rows])

    @property
    def features(self) -> np.ndarray:
        """Filtered features (m,) px."""
        return self.kf.x[: self.m, 0].copy()

    @property
    def jacobian(self) -> np.ndarray:
        """Estimated Jacobian (m, n) px/rad."""
        return self.kf.x[self.m :, 0].reshape(self.m, self.n).copy()


class DecoupledFeatureJacobianFilter:
    """The same filter, feature by feature. With Var(r), Var(v) and the initial P all
    diagonal, feature j's block [s_j, row j of J] never couples to another's, and every
    block's covariance follows the same recursion (it depends on w, alpha and the betas,
    not on the measurements). So one (n+1) x (n+1) covariance and gain serve all m
    features: O(m n + n^3) per step instead of O((m n)^3). Matches
    ``FeatureJacobianFilter`` to rounding (the tests hold it to 1e-12). A feature once
    hidden leaves the shared recursion for a covariance of its own (``_own``), kept
    for the rest of the episode."""

    def __init__(
        self,
        n_features: int,
        n_joints: int,
        alpha: float,
        beta: float,
        beta_s: float | None = None,
    ) -> None:
        alpha, beta, beta_s = noise_variances(alpha, beta, beta_s)
        self.m, self.n = int(n_features), int(n_joints)
        self.alpha = alpha
        self._noise = np.diag(np.concatenate([[beta_s], np.full(self.n, beta)]))
        self._state = np.zeros((self.m, self.n + 1))  # row j: [s_j, dJ_j/dq]
        self._identity = np.eye(self.n + 1)
        self._covariance = np.eye(self.n + 1)
        self._own: dict[int, np.ndarray] = {}  # row -> its covariance, once it diverged

    def start(self, s: np.ndarray, jacobian: np.ndarray, jacobian_variance: float) -> None:
        """As ``FeatureJacobianFilter.start``."""
        jacobian = checked_jacobian(jacobian, self.m, self.n)
        self._state = np.hstack([np.asarray(s, float)[:, None], jacobian])
        self._covariance = np.diag(
            np.concatenate([[self.alpha], np.full(self.n, float(jacobian_variance))])
        )
        self._own = {}

    def update(self, w: np.ndarray, y: np.ndarray, visible: np.ndarray | None = None) -> None:
        """As ``FeatureJacobianFilter.update``."""
        transition = self._identity.copy()
        transition[0, 1:] = w
        self._state[:, 0] += self._state[:, 1:] @ w
        covariance = transition @ self._covariance @ transition.T + self._noise
        y = np.asarray(y, float)
        if visible is None and not self._own:
            gain, self._covariance = self._correct(covariance)
            self._state += np.outer(y - self._state[:, 0], gain)
            return
        own = {row: transition @ p @ transition.T + self._noise for row, p in self._own.items()}
        hidden = np.zeros(self.m, bool) if visible is None else ~np.asarray(visible, bool)
        for row in np.flatnonzero(hidden):
            own.setdefault(int(row), covariance.copy())  # leaves the shared recursion
        shared = np.array([row not in own for row in range(self.m)])
        if shared.any():
            gain, self._covariance = self._correct(covariance)
            self._state[shared] += np.outer(y[shared] - self._state[shared, 0], gain)
        self._own = {}
        for row, predicted in own.items():
            if hidden[row]:
                self._own[row] = predicted
                continue
            gain, self._own[row] = self._correct(predicted)
            self._state[row] += (y[row] - self._state[row, 0]) * gain

    def _correct(self, covariance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Kalman gain (n+1,) and corrected covariance of one feature's block from its
        predicted covariance."""
        gain = covariance[:, 0] / (covariance[0, 0] + self.alpha)
        # Joseph form, as filterpy's update uses, so the two agree to rounding
        keep = self._identity.copy()
        keep[:, 0] -= gain
        return gain, keep @ covariance @ keep.T + self.alpha * np.outer(gain, gain)

    @property
    def features(self) -> np.ndarray:
        return self._state[:, 0].copy()

    @property
    def jacobian(self) -> np.ndarray:
        return self._state[:, 1:].copy()
