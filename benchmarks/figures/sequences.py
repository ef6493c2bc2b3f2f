"""Figures 3.3 and 3.4: two seeded 6-DOF PUMA 560 positioning tasks under the fixed camera
run by the PKM controller, as frame strips, and the Kalman filter's estimated local
tangents J u against the exact ones along the first."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np

from pkm_gym import controllers

from ..analysis.episode_plots import plot_tangents
from ..analysis.plotting import save_figure
from ..harness.episode import Episode
from .common import FIXED_CAMERA_ENV, FigureCheck, Sampling

STRIP_FILE = "fig_3_3.png"
TANGENT_FILE = "fig_3_4.png"
CONTROLLER = "pkm"
# The tasks of Figure 3.3; privileged info carries the exact Jacobian for Figure 3.4.
SIX_DOF = {"n_joints": 6, "start_within_rad": 1.0, "privileged_info": True}
SEQUENCE_SEEDS = (0, 1)
FRAMES = 6  # frames per strip, evenly spaced from the start to the last step
CROP_MARGIN_PX = 110  # frames are cropped to the features they show plus this margin
TANGENT_FEATURES = ("dx1/du", "dy1/du", "dx2/du")
# "Qualitatively very similar" counts as holding when the median cosine between the
# estimated and exact J u is at least COSINE_LIMIT and each of the three curves
# correlates with its exact one by at least CORRELATION_LIMIT.
COSINE_LIMIT = 0.9
CORRELATION_LIMIT = 0.7


@dataclass(frozen=True)
class Sequence:
    """One seeded task: its episode record (with tangents), final hand pose error
    (m, rad), and the frames (with the step index and RMS error, px, of each), cropped
    to the image features they show."""

    seed: int
    record: dict
    pose_error: np.ndarray
    frames: list[tuple[int, float, np.ndarray]]


def crop_box(points_px: np.ndarray, width: int, height: int) -> tuple[slice, slice]:
    """Rows and columns of a window of the image's aspect ratio around image points
    (k, 2) px, grown by ``CROP_MARGIN_PX`` and kept inside the width x height image."""
    low = points_px.min(axis=0) - CROP_MARGIN_PX
    high = points_px.max(axis=0) + CROP_MARGIN_PX
    image = np.array([width, height], dtype=float)
    span = image * min(float(np.max((high - low) / image)), 1.0)
    start = np.clip((low + high - span) / 2.0, 0.0, image - span)
    (x0, y0), (x1, y1) = start.round().astype(int), (start + span).round().astype(int)
    return slice(y0, y1), slice(x0, x1)


def _episode(env: gym.Env, seed: int) -> Episode:
    return Episode(env, controllers.make(CONTROLLER, env), seed, keep_tangents=True)


def _run_sequence(env: gym.Env, seed: int) -> Sequence:
    """Run the task once to learn its length, then again (bit for bit the same, as the
    env and controller are seeded) rendering ``FRAMES`` evenly spaced steps."""
    first = _episode(env, seed)
    for _ in first.steps():
        pass
    record = first.record()
    wanted = set(np.linspace(0, record["iterations"], FRAMES).round().astype(int).tolist())
    frames, points = [], []
    replay = _episode(env, seed)
    for step, info in enumerate(replay.steps()):
        if step in wanted:
            frames.append((step, float(info["rms_px"]), env.render()))
            points.extend([info["features_px"], info["goal_px"]])
    if replay.record()["errors_px"] != record["errors_px"]:
        raise RuntimeError(f"seed {seed}: the replayed episode differs from the first run")
    rows, columns = crop_box(np.vstack(points), *env.unwrapped.image_size)
    cropped = [(step, error, frame[rows, columns]) for step, error, frame in frames]
    return Sequence(seed, record, np.asarray(first.info["privileged_pose_error"]), cropped)


def _plot_strips(sequences: list[Sequence], path: Path) -> None:
    figure, axes = plt.subplots(
        len(sequences), FRAMES, figsize=(2.7 * FRAMES, 2.35 * len(sequences)), squeeze=False
    )
    for number, (row, sequence) in enumerate(zip(axes, sequences, strict=True), start=1):
        for axis, (step, error, frame) in zip(row, sequence.frames, strict=False):
            axis.imshow(frame)
            axis.set_title(f"step {step}: {error:.1f} px", fontsize=8)
        for axis in row:
            axis.set_xticks([])
            axis.set_yticks([])
        row[0].set_ylabel(f"sequence {number}\nseed {sequence.seed}")
    figure.suptitle(
        "Figure 3.3: two 6-DOF PUMA 560 positioning tasks, same fixed camera, "
        f"{CONTROLLER} controller. Blue: the arm at the goal; circles: features; crosses: "
        "goal features; titles: env step and RMS image error",
        fontsize=9,
    )
    figure.tight_layout()
    save_figure(figure, path)


def _sequence_check(sequences: list[Sequence], success_px: float) -> FigureCheck:
    parts = [
        f"seed {s.seed}: {'solved' if s.record['success'] else 'not solved'} in "
        f"{s.record['iterations']} iterations, final RMS error {s.record['final_px']:.2f} px, "
        f"hand off its goal pose by {1e3 * s.pose_error[0]:.2f} mm and "
        f"{np.degrees(s.pose_error[1]):.2f} deg"
        for s in sequences
    ]
    solved = sum(s.record["success"] for s in sequences)
    return FigureCheck(
        "Figure 3.3",
        STRIP_FILE,
        'Section 3.3: "The six-degree-of-freedom simulated robot performs pose control tasks '
        'between randomly or user-selected initial and goal joint configurations"; Figure '
        "3.3 shows two, with the same camera and different configurations.",
        f"success: RMS image error <= {success_px:g} px; " + "; ".join(parts),
        solved == len(sequences),
        {"solved": float(solved), "tasks": float(len(sequences))},
    )


@dataclass(frozen=True)
class TangentAgreement:
    """Estimated against exact J u along one task: the correlation of each of the three
    curves of Figure 3.4 over the iterations, and the median cosine between the two
    vectors J u (all features), over the steps where the filter had an estimate."""

    correlations: np.ndarray  # (3,)
    median_cosine: float
    steps: int


def tangent_agreement(record: dict) -> TangentAgreement:
    """The agreement measures of an episode record kept with tangents."""
    estimated = np.array(record["tangents"]["estimated"])[:, : len(TANGENT_FEATURES)]
    exact = np.array(record["tangents"]["exact"])[:, : len(TANGENT_FEATURES)]
    correlations = np.array(
        [np.corrcoef(a, b)[0, 1] for a, b in zip(estimated.T, exact.T, strict=True)]
    )
    cosines = [c for c in record["jacobian_cosines"] if c is not None]
    return TangentAgreement(correlations, float(np.median(cosines)), len(exact))


def _agrees(agreement: TangentAgreement) -> bool:
    return agreement.median_cosine >= COSINE_LIMIT and bool(
        np.all(agreement.correlations >= CORRELATION_LIMIT)
    )


def _other_tasks_text(env: gym.Env, sampling: Sampling) -> str:
    """The same measures over the first ``tangent_seeds`` seeded tasks."""
    agreements = []
    for seed in range(sampling.tangent_seeds):
        episode = _episode(env, seed)
        for _ in episode.steps():
            pass
        agreements.append(tangent_agreement(episode.record()))
    cosines = [a.median_cosine for a in agreements]
    correlations = np.concatenate([a.correlations for a in agreements])
    return (
        f"Over seeds 0-{sampling.tangent_seeds - 1}: median cosine per task "
        f"{min(cosines):.3f} to {max(cosines):.3f}; {np.sum(correlations >= CORRELATION_LIMIT)}"
        f" of {correlations.size} curve correlations >= {CORRELATION_LIMIT}, lowest "
        f"{correlations.min():.3f}; {sum(map(_agrees, agreements))} of {len(agreements)} tasks "
        "meet both limits"
    )


def _tangent_check(sequence: Sequence, others: str) -> FigureCheck:
    agreement = tangent_agreement(sequence.record)
    curves = ", ".join(
        f"{name} {value:.3f}"
        for name, value in zip(TANGENT_FEATURES, agreement.correlations, strict=True)
    )
    return FigureCheck(
        "Figure 3.4",
        TANGENT_FILE,
        "Section 3.3: along the first sequence, the Kalman filter's estimated local tangents "
        'dx1/du, dy1/du, dx2/du and the exact ones "are qualitatively very similar". Counted '
        f"as holding at a median cosine >= {COSINE_LIMIT} and every correlation >= "
        f"{CORRELATION_LIMIT}.",
        f"sequence 1 (seed {sequence.seed}), {agreement.steps} steps with an estimate: "
        f"correlation of estimated and exact {curves}; median cosine between estimated and "
        f"exact J u {agreement.median_cosine:.3f}. {others}",
        _agrees(agreement),
        {
            "median_cosine": agreement.median_cosine,
            "min_correlation": float(agreement.correlations.min()),
            "steps": float(agreement.steps),
        },
    )


def figures_3_3_3_4(out_dir: Path, sampling: Sampling) -> list[FigureCheck]:
    """Run and draw the two sequences of Figure 3.3 and the tangents of Figure 3.4."""
    with gym.make(FIXED_CAMERA_ENV, render_mode="rgb_array", **SIX_DOF) as env:
        sequences = [_run_sequence(env, seed) for seed in SEQUENCE_SEEDS]
        others = _other_tasks_text(env, sampling)
        success_px = env.unwrapped.success_px
    _plot_strips(sequences, out_dir / STRIP_FILE)
    first = sequences[0]
    labelled = {
        **first.record,
        "suite": "Figure 3.4: PUMA 560, fixed camera, 6 joints, first sequence",
        "controller": CONTROLLER,
        "seed": first.seed,
    }
    plot_tangents(labelled, out_dir / TANGENT_FILE, features=len(TANGENT_FEATURES))
    return [_sequence_check(sequences, success_px), _tangent_check(first, others)]
