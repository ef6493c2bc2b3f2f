"""The viewer's web page (the view extra: viser): a live ``EpisodeSession`` or a
``LoggedEpisode`` with the arm in 3D (the goal as a ghost, the camera's frustum), the task
camera's image with the features, the RMS error and the phase over the iterations, the
Jacobian estimate against the exact directional derivative, and the controls. One loop
owns the source: it steps the episode at the chosen speed, runs the controls the page
sends (the server's threads queue them: an EGL context, which rendering needs, works in
the one thread that made it) and pushes each new state to the page."""

from __future__ import annotations

import json
import queue
import re
import signal
import threading
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import viser

from pkm_gym.files.nesting import loads_json
from pkm_gym.registry import SCENE_CAMERA
from pkm_gym.viewer.logged import LoggedEpisode, record_label
from pkm_gym.viewer.rerun_log import RerunLog
from pkm_gym.viewer.scene3d import ArmScene
from pkm_gym.viewer.session import EpisodeSession
from pkm_gym.viewer.state import ViewState

HOST = "127.0.0.1"  # loopback only unless --host says otherwise
PORT = 8080
SPEED = 10.0  # env steps per second while playing
MAX_SPEED = 60.0
IDLE_S = 0.02  # how often a paused loop looks for a change, s
JPEG_QUALITY = 85
#: uPlot's x axis as plain numbers (iterations, feature components), not as times.
NUMBERED_X = {"x": {"time": False}}


def pkm_env_ids() -> list[str]:
    """The registered pkm-gym env ids."""
    return sorted(env_id for env_id in gym.registry if env_id.startswith("pkm_gym/"))


class ViewerApp:
    """The page of ``source`` on ``server`` (a ``viser.ViserServer``). ``records``: the
    records a logged source may switch between; ``out``: where Save writes its record;
    ``rerun``: a recording every pushed state is also logged to. ``run`` is the loop."""

    def __init__(
        self,
        server: viser.ViserServer,
        source: EpisodeSession | LoggedEpisode,
        records: list[dict[str, Any]] | None = None,
        out: Path = Path("pkm-gym-view"),
        speed: float = SPEED,
        rerun: RerunLog | None = None,
    ) -> None:
        self.server, self.source, self.records = server, source, records
        self.out, self.speed, self.rerun = out, speed, rerun
        self.commands: queue.SimpleQueue[Callable[[], None]] = queue.SimpleQueue()
        self.playing = False
        self.dirty = True  # a state to push
        self.updates = 0  # states pushed
        self.state: ViewState | None = None
        self.message = ""
        self._cosines: list[tuple[int, float]] = []
        self._scene: ArmScene | None = None
        self._scene_model: Any = None
        self._goal_q: np.ndarray | None = None
        self._build_gui()

    # ----- the page ---------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui = self.server.gui
        gui.configure_theme(control_width="large", show_share_button=False)
        self.status = gui.add_markdown("starting")
        self.note = gui.add_markdown("")
        buttons = gui.add_button_group("run", ("Play", "Pause", "Step", "Reset"))
        buttons.on_click(lambda event: self.do(partial(self._button, event.target.value)))
        self.speed_slider = gui.add_slider(
            "steps/s", min=1.0, max=MAX_SPEED, step=1.0, initial_value=self.speed
        )
        self.speed_slider.on_update(lambda _: self.do(self._set_speed))
        tabs = gui.add_tab_group()
        with tabs.add_tab("Episode"):
            self.image = gui.add_image(
                np.zeros((48, 64, 3), np.uint8),
                label="task camera",
                format="jpeg",
                jpeg_quality=JPEG_QUALITY,
            )
            self.error_plot = gui.add_uplot(
                (np.zeros(1), np.zeros(1)),
                ({"label": "iteration"}, {"label": "RMS error, px", "stroke": "red", "width": 2}),
                title="RMS image error",
                scales=NUMBERED_X,
                aspect=2.0,
            )
            self.phase_plot = gui.add_uplot(
                (np.zeros(1), np.zeros(1)),
                ({"label": "iteration"}, {"label": "phase", "stroke": "purple", "width": 2}),
                title="phase",
                scales=NUMBERED_X,
                aspect=3.0,
            )
        with tabs.add_tab("Jacobian"):
            self.jacobian_plot = gui.add_uplot(
                (np.zeros(1), np.zeros(1), np.zeros(1)),
                (
                    {"label": "feature"},
                    {"label": "estimated J u", "stroke": "blue", "width": 2},
                    {"label": "exact J u", "stroke": "black", "width": 1},
                ),
                title="directional derivative J u, px/rad (Figure 3.4)",
                scales=NUMBERED_X,
                aspect=1.5,
            )
            self.cosine_plot = gui.add_uplot(
                (np.zeros(1), np.zeros(1)),
                ({"label": "iteration"}, {"label": "cosine", "stroke": "green", "width": 2}),
                title="cosine of estimated and exact J u",
                scales=NUMBERED_X,
                aspect=2.0,
            )
        if isinstance(self.source, EpisodeSession):
            with tabs.add_tab("Task"):
                self._build_task_gui()
        elif self.records:
            with tabs.add_tab("Record"):
                labels = [record_label(record) for record in self.records]
                self.record_choice = gui.add_dropdown("episode", labels, initial_value=labels[0])
                self.record_choice.on_update(lambda _: self.do(self._pick))

    def _build_task_gui(self) -> None:
        gui, choice = self.server.gui, self.source.choice
        self.env_choice = gui.add_dropdown("env", pkm_env_ids(), initial_value=choice.env_id)
        self.env_kwargs = gui.add_text("env options", json.dumps(dict(choice.env_kwargs)))
        self.controller = gui.add_text("controller", choice.controller)
        self.seed = gui.add_number("seed", choice.seed, min=0, step=1)
        gui.add_button("Apply").on_click(self._on(self._apply))
        gui.add_button("New task").on_click(self._on(self._new_task))
        with gui.add_folder("Goal", expand_by_default=False):
            self.goal_folder = gui.add_folder("joint angles, rad")
            self.goal_sliders: list[Any] = []
            gui.add_button("Goal from the sliders").on_click(self._on(self._goal_from_sliders))
            gui.add_button("Goal from the current pose").on_click(
                self._on(lambda: self.source.goal_from_current())
            )
            gui.add_button("The seed's goal").on_click(self._on(lambda: self.source.set_goal(None)))
        with gui.add_folder("Save", expand_by_default=False):
            self.folder = gui.add_text("folder", str(self.out))
            gui.add_button("Save record").on_click(self._on(self._save))
            gui.add_button("Save video").on_click(self._on(self._save_video))
        self._rebuild_sliders()

    def _rebuild_sliders(self) -> None:
        """One slider per controlled joint, within its limits, at the goal's angle."""
        for slider in self.goal_sliders:
            slider.remove()
        spec = self.source.env.unwrapped.servo_spec
        goal = self.source.episode.info["privileged_q_goal"]
        self.goal_sliders = []
        with self.goal_folder:
            for joint, (low, high) in enumerate(zip(spec.q_low, spec.q_high, strict=True)):
                self.goal_sliders.append(
                    self.server.gui.add_slider(
                        f"q{joint + 1}",
                        min=float(low),
                        max=float(high),
                        step=0.01,
                        initial_value=float(np.clip(goal[joint], low, high)),
                    )
                )

    # ----- controls (run by the loop) ---------------------------------------------------
    def do(self, command: Callable[[], None]) -> None:
        """Queue ``command`` for the loop's next turn (from any thread)."""
        self.commands.put(command)

    def _on(self, change: Callable[[], None]) -> Callable[[Any], None]:
        """A button's callback that queues ``_control(change)``."""
        return lambda _: self.do(partial(self._control, change))

    def _button(self, button: str) -> None:
        if button == "Play":
            self.playing = not self.source.done
        elif button == "Pause":
            self.playing = False
        elif button == "Step":
            self.playing = False
            self.source.step()
        elif button == "Reset":
            self.source.reset()
            self._cosines.clear()
        self.dirty = True

    def _set_speed(self) -> None:
        self.speed = float(np.clip(self.speed_slider.value, 1.0, MAX_SPEED))

    def _control(self, change: Callable[[], None]) -> None:
        """Run ``change``; a ValueError is shown on the page and the session keeps what
        it ran."""
        joints, self.message = self._joints(), ""
        try:
            change()
        except ValueError as error:
            self.message = f"**not changed:** {error}"
        self._cosines.clear()
        self.dirty = True
        if isinstance(self.source, EpisodeSession):
            self._sync_fields(joints)

    def _joints(self) -> int:
        return self.source.env.unwrapped.n_joints if isinstance(self.source, EpisodeSession) else 0

    def _sync_fields(self, joints_before: int) -> None:
        choice = self.source.choice
        self.seed.value = choice.seed
        self.controller.value = choice.controller
        self.env_choice.value = choice.env_id
        self.env_kwargs.value = json.dumps(dict(choice.env_kwargs))
        if self._joints() != joints_before or choice.q_goal is None:
            self._rebuild_sliders()

    def _apply(self) -> None:
        """The task fields as the page holds them: env and options, controller, seed."""
        session = self.source
        kwargs = loads_json(self.env_kwargs.value or "{}", "env options")
        if not isinstance(kwargs, dict):
            raise ValueError(f"env options must be a JSON object, got {self.env_kwargs.value!r}")
        seed = self.seed.value
        if not float(seed).is_integer():
            raise ValueError(f"a seed is an integer >= 0, got {seed!r}")
        choice = session.choice
        if (self.env_choice.value, kwargs) != (choice.env_id, dict(choice.env_kwargs)):
            session.set_env(self.env_choice.value, kwargs)
        if self.controller.value.strip() != session.choice.controller:
            session.set_controller(self.controller.value)
        if int(seed) != session.choice.seed:
            session.set_seed(int(seed))

    def _new_task(self) -> None:
        self.source.new_task()

    def _goal_from_sliders(self) -> None:
        self.source.set_goal([slider.value for slider in self.goal_sliders])

    def _save(self) -> None:
        path = self.source.save(Path(self.folder.value).expanduser())
        self.message = f"saved the record to {path}"

    def _save_video(self) -> None:
        """The episode's video (``pkm-gym video``'s: both cameras, the status line) in
        the folder, from the same seeded task run again; a goal set by hand has no
        seed that gives it, and is refused."""
        from pkm_gym.benchmarks.media.video_episode import record_video

        choice = self.source.choice
        if choice.q_goal is not None:
            raise ValueError("a video runs the seed's task again: not one with a goal set by hand")
        folder = Path(self.folder.value).expanduser()
        folder.mkdir(parents=True, exist_ok=True)
        name = f"{choice.suite.label} {choice.controller} seed {choice.seed}.mp4"
        path = folder / re.sub(r"[^\w.=-]+", "_", name)
        video = record_video(choice.suite, choice.controller, choice.seed, path)["video"]
        self.message = f"saved the video to {path} ({video['frames']} frames)"

    def _pick(self) -> None:
        """Step through the record the page picked."""
        label = self.record_choice.value
        record = next(r for r in self.records if record_label(r) == label)
        self.source.close()
        self.source = LoggedEpisode(record)
        self.playing = False
        self._cosines.clear()
        self.dirty = True

    # ----- the loop -----------------------------------------------------------------------
    def tick(self) -> bool:
        """One turn of the loop: the queued controls, a step while playing, then the
        state pushed where it changed; whether one was pushed."""
        while not self.commands.empty():
            self.commands.get()()
        if self.playing:
            self.playing = self.source.step() and not self.source.done
            self.dirty = True
        if not self.dirty:
            return False
        self.dirty = False
        self._push(self.source.state())
        return True

    def run(self, stop: threading.Event) -> None:
        """Tick until ``stop`` is set: ``speed`` steps a second while playing (fewer
        where a step and its push take longer)."""
        while not stop.is_set():
            start = time.perf_counter()
            self.tick()
            period = 1.0 / self.speed if self.playing else IDLE_S
            stop.wait(max(0.0, period - (time.perf_counter() - start)))

    def _push(self, state: ViewState) -> None:
        self.state = state
        self.updates += 1
        if state.cosine is not None and (
            not self._cosines or self._cosines[-1][0] < state.iteration
        ):
            self._cosines.append((state.iteration, state.cosine))
        iterations = np.arange(len(state.errors_px), dtype=float)
        names = list(dict.fromkeys(state.phases))
        with self.server.atomic():
            self.status.content = f"**{self._label()}**  \n{state.status()}"
            self.note.content = self.message
            if state.image is not None:
                self.image.image = state.image
            self.error_plot.data = (iterations, np.array(state.errors_px))
            phase_index = [names.index(phase) for phase in state.phases]
            self.phase_plot.data = (iterations[1:], np.array(phase_index, dtype=float))
            self.phase_plot.title = "phase: " + ", ".join(
                f"{i} {name}" for i, name in enumerate(names)
            )
            if state.estimated is not None:
                components = np.arange(state.estimated.size, dtype=float)
                self.jacobian_plot.data = (components, state.estimated, state.exact)
            if self._cosines:
                steps, values = zip(*self._cosines, strict=True)
                self.cosine_plot.data = (np.array(steps, float), np.array(values, float))
            self._update_scene()
        if self.rerun is not None:
            self.rerun.log(state, self._label())

    def _label(self) -> str:
        source = self.source
        if isinstance(source, LoggedEpisode):
            return f"replay: {record_label(source.record)}"
        choice = source.choice
        goal = ", goal set by hand" if choice.q_goal is not None else ""
        return f"{choice.suite.label} / {choice.controller} / seed {choice.seed}{goal}"

    def _update_scene(self) -> None:
        source = self.source
        if source.model is None:
            return
        if source.model is not self._scene_model:
            if self._scene is not None:
                self._scene.remove()
            self._scene = ArmScene(
                self.server.scene,
                source.model,
                source.camera_id,
                tuple(source.env.unwrapped.hidden_groups),
            )
            self._scene.set_aspect(*source.env.unwrapped.image_size)
            scene_camera = source.model.camera(SCENE_CAMERA).id
            self._scene.look_from(self.server.initial_camera, source.data, scene_camera)
            self._scene_model, self._goal_q = source.model, None
        goal = source.goal_data
        moved = self._goal_q is None or not np.array_equal(goal.qpos, self._goal_q)
        self._scene.update(source.data, goal if moved else None)
        self._goal_q = goal.qpos.copy()


def serve(
    source: EpisodeSession | LoggedEpisode,
    host: str = HOST,
    port: int = PORT,
    records: list[dict[str, Any]] | None = None,
    out: Path = Path("pkm-gym-view"),
    rerun: Path | None = None,
) -> None:
    """Serve the page of ``source`` at http://host:port until Ctrl-C, then stop the
    server, close the source and the recording. Ctrl-C sets the loop's stop event rather
    than raising in whatever the loop is doing (a push to the server's thread among it),
    so the loop ends at its next tick and the server stops from a known state."""
    server = viser.ViserServer(host=host, port=port, verbose=False)
    log, app, stop = None, None, threading.Event()
    previous = _stop_on_ctrl_c(stop)
    try:  # from here on, Ctrl-C (at any point) stops the server and closes what is open
        log = RerunLog(rerun) if rerun is not None else None
        app = ViewerApp(server, source, records, out, rerun=log)
        url = f"http://{host}:{server.get_port()}"
        print(f"pkm-gym view: {url} (Ctrl-C to stop)", flush=True)
        app.run(stop)
    except KeyboardInterrupt:  # off the main thread no handler is set: Ctrl-C raises
        pass
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
        server.stop()
        (source if app is None else app.source).close()
        if log is not None:
            log.close()


def _stop_on_ctrl_c(stop: threading.Event) -> Any:
    """Make SIGINT set ``stop``; the handler it replaces, or None off the main thread
    (where Python cannot set one)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGINT, lambda signum, frame: stop.set())
