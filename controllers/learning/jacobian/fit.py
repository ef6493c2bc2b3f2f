"""The fit of a learned Jacobian (``jacobian_training``): a tanh network from the
midpoint of each logged move to J (px/rad), fitted by Adam on a cosine schedule to
minimise the mean squared pixel residual |J(q_mid) dq - ds|^2 over the points seen at
both ends of the moves; its settings (``JacobianConfig``) and its state for a
checkpoint."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from ...jacobian_net import JacobianNet
from ..state.jacobian_state import run_state, set_run_state
from .data import Moves, relative_errors


@dataclass(frozen=True)
class JacobianConfig:
    """Data and fitting budget. ``moves``: logged moves in all; ``arms``: vector-env arms
    moving together; ``hidden``: layer widths; Adam at ``learning_rate``, cosine-decayed
    to zero over ``epochs`` passes of minibatches of ``batch_size`` moves."""

    moves: int = 2_000_000
    arms: int = 1024
    hidden: tuple[int, ...] = (256, 256, 256)
    epochs: int = 15
    # Small minibatches: the fit is limited by gradient steps, not data (6 joints, 500k
    # moves, 10 epochs: batch 4096 stalled at 18 % median error against the exact
    # Jacobian, batch 512 reached 5.5 %; docs/learned.md).
    batch_size: int = 512
    learning_rate: float = 1e-3
    check_configurations: int = 2000


class _Network(torch.nn.Module):
    """A tanh MLP from the net's 3n inputs at q to the 2k n entries of J over the output
    scale."""

    def __init__(self, n_inputs: int, n_outputs: int, hidden: tuple[int, ...]) -> None:
        super().__init__()
        sizes = [n_inputs, *hidden]
        layers: list[torch.nn.Module] = []
        for a, b in zip(sizes[:-1], sizes[1:], strict=True):
            layers += [torch.nn.Linear(a, b), torch.nn.Tanh()]
        layers.append(torch.nn.Linear(sizes[-1], n_outputs))
        self.layers = torch.nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.layers(x)


def to_numpy(network: _Network, template: JacobianNet) -> JacobianNet:
    """The fitted ``network`` as a ``JacobianNet`` (float64 weights) with ``template``'s
    joint ranges, points and output scale."""
    linears = [m for m in network.layers if isinstance(m, torch.nn.Linear)]
    return JacobianNet(
        tuple(m.weight.detach().double().numpy().T.copy() for m in linears),
        tuple(m.bias.detach().double().numpy().copy() for m in linears),
        template.q_low,
        template.q_high,
        template.n_points,
        template.scale_px_per_rad,
    )


class Fitting:
    """A fit (module doc) under way: the network, Adam at ``config.learning_rate``, its
    cosine schedule to zero over every minibatch of ``config.epochs`` epochs, the
    generator of each epoch's minibatch order, and the learning-curve rows so far."""

    def __init__(
        self, template: JacobianNet, config: JacobianConfig, moves: int, generator: torch.Generator
    ) -> None:
        n, k = template.n_joints, template.n_points
        self.network = _Network(3 * n, 2 * k * n, config.hidden)
        self.optimiser = torch.optim.Adam(self.network.parameters(), lr=config.learning_rate)
        self.batches = max(1, moves // config.batch_size)
        self.schedule = torch.optim.lr_scheduler.CosineAnnealingLR(
            self.optimiser, config.epochs * self.batches
        )
        self.generator = generator
        self.rows: list[tuple] = []
        #: Seconds of fitting in the sessions before this one.
        self.seconds_before = 0.0

    def state(self, fit_s: float, digest: str) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """The fit's state for a checkpoint (``jacobian_state.run_state``), ``fit_s`` its
        seconds of fitting, ``digest`` that of the moves and the check it is fitted to."""
        return run_state(
            self.network,
            self.optimiser,
            self.schedule,
            self.generator,
            self.rows,
            fit_s,
            digest,
        )

    def restore(self, state: dict[str, Any], arrays: dict[str, np.ndarray], digest: str) -> None:
        """Go on from a checkpoint's ``state`` and ``arrays``, refused unless ``digest`` (of
        the moves collected again) is the checkpoint's (``jacobian_state.set_run_state``)."""
        self.rows = set_run_state(
            state,
            arrays,
            self.network,
            self.optimiser,
            self.schedule,
            self.generator,
            digest,
        )
        self.seconds_before = float(state["fit_s"])


def fit_tensors(moves: Moves, template: JacobianNet) -> list[torch.Tensor]:
    """The fit's inputs as float32 tensors: the network's input at each move's midpoint,
    the joint move dq (rad), the feature move ds (px) and the seen mask."""
    midpoint = template.inputs((moves.q0 + moves.q1) / 2.0)
    arrays = (midpoint, moves.q1 - moves.q0, moves.s1 - moves.s0, moves.seen)
    return [torch.from_numpy(a.astype(np.float32)) for a in arrays]


def fit_epoch(
    fitting: Fitting,
    tensors: list[torch.Tensor],
    template: JacobianNet,
    config: JacobianConfig,
    check: tuple[np.ndarray, np.ndarray],
    started: float,
) -> tuple:
    """One epoch of minibatches in a fresh random order; returns its learning-curve row
    (also appended to ``fitting.rows``): epoch, seconds of fitting at its end (this
    session's since ``started``, a ``time.perf_counter`` reading, and those before), the RMS
    pixel residual of its moves, and the median and 90th percentile relative error
    against the exact Jacobians ``check`` (q (M, n), J)."""
    n, k = template.n_joints, template.n_points
    network, optimiser = fitting.network, fitting.optimiser
    scale = template.scale_px_per_rad
    order = torch.randperm(len(tensors[0]), generator=fitting.generator)
    total, weight = 0.0, 0.0
    for index in range(fitting.batches):
        chosen = order[index * config.batch_size : (index + 1) * config.batch_size]
        x, dq, ds, seen = (t[chosen] for t in tensors)
        jacobian = network(x).reshape(-1, 2 * k, n) * scale
        residual = (torch.bmm(jacobian, dq[:, :, None])[:, :, 0] - ds) * seen
        loss = (residual**2).sum() / seen.sum().clamp(min=1.0)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        fitting.schedule.step()
        total += float(loss.detach()) * float(seen.sum())
        weight += float(seen.sum())
    errors = relative_errors(to_numpy(network, template)(check[0]), check[1])
    row = (
        len(fitting.rows) + 1,
        round(fitting.seconds_before + time.perf_counter() - started, 2),
        round(float(np.sqrt(total / max(weight, 1.0))), 5),
        round(float(np.median(errors)), 5),
        round(float(np.percentile(errors, 90)), 5),
    )
    fitting.rows.append(row)
    return row
