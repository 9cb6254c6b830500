"""What an environment episode keeps for its metrics: e, τ, the reported θ̂ and W, the plant."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from arm_clac.metrics import RunMetrics, summarize_run


@dataclass
class PhysicsView:
    """The plant of the episode, as dm_control's ``physics``: ``model`` and ``data``.

    The raw MuJoCo bindings (``mujoco.MjModel``, ``mujoco.MjData``); read them, the
    environment steps them.
    """

    model: mujoco.MjModel
    data: mujoco.MjData


class EnvRecord:
    """Samples 0..N−1 of one episode: the plant's e, the actions and the controller's report.

    θ̂ is 0 until the controller reports one; W and its eigenvalues are NaN (undefined) until
    it reports a W, so a controller that keeps no W has no λ(W), rank or θ̃ split.

    Args:
        n_samples: N, the samples of a whole episode (steps + 1).
        n: Joints.
        p: Parameters.
        dt: Control period [s].
    """

    def __init__(self, n_samples: int, n: int, p: int, dt: float) -> None:
        self.time = np.array([round(k * dt, 12) for k in range(n_samples)])
        self.error = np.full((n_samples, n), np.nan)
        self.tau = np.zeros((n_samples, n))
        self.theta_hat = np.zeros((n_samples, p))
        self.eigenvalues = np.full((n_samples, p), np.nan)  # undefined until W is reported
        self.W = np.full((p, p), np.nan)
        self.count = 0
        self.divergence: tuple[float, str] | None = None

    def sample(self, k: int, error: np.ndarray) -> None:
        """Record sample k's plant error; θ̂ and λ(W) carry over until reported."""
        self.error[k] = error
        if k > 0:
            self.theta_hat[k] = self.theta_hat[k - 1]
            self.eigenvalues[k] = self.eigenvalues[k - 1]
        self.count = k + 1

    def report(self, k: int, theta_hat: np.ndarray, w: np.ndarray | None) -> None:
        """The controller's θ̂ (and W: its eigenvalues, ascending) at sample k."""
        self.theta_hat[k] = np.asarray(theta_hat, dtype=float)
        if w is not None:
            self.W = np.array(w, dtype=float)
            finite = np.isfinite(self.W).all()
            self.eigenvalues[k] = np.linalg.eigvalsh(self.W) if finite else np.nan

    def metrics(
        self,
        k: int,
        theta_true: np.ndarray,
        threshold: float,
        limits: np.ndarray,
        wall_time: float,
        name: str,
    ) -> RunMetrics:
        """The metrics of samples ``0..count−1`` (those before a divergence)."""
        c = self.count
        div = self.divergence
        return summarize_run(
            time=self.time[:c],
            tracking_error=self.error[:c],
            eigenvalues=self.eigenvalues[:c],
            excitation_matrix_final=self.W,
            theta_true=np.asarray(theta_true, dtype=float),
            theta_hat_final=self.theta_hat[c - 1],
            threshold=threshold,
            wall_time=wall_time,
            divergence_time=None if div is None else div[0],
            divergence_reason=None if div is None else div[1],
            extra={
                "variant": name,
                "loop": "env",
                "steps": c - 1,
                "saturated_samples": int(np.sum(np.any(np.abs(self.tau[:k]) > limits, axis=1))),
            },
        )
