"""The viewer's page driven in headless Chromium (Debian's ``chromium`` and
``chromium-driver``, through selenium): play an episode, pause, step, change the
controller and the seed, and read back what the page shows. ``tests/test_viewer_browser``
runs ``tour``; ``python -m pkm_gym.benchmarks.checks.viewer_browser --screenshot FILE.png``
writes the docs' screenshot through the same code and prints the update rates measured
with the page open.

The server and the browser listen and connect on 127.0.0.1 only."""

from __future__ import annotations

import argparse
import re
import shutil
import socket
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import cv2
import numpy as np

WINDOW = (1280, 800)  # the browser's window, px
#: Chromium with no GPU: WebGL through SwiftShader, which Chromium now runs only when
#: asked (https://chromium.googlesource.com/chromium/src/+/main/docs/gpu/swiftshader.md).
CHROMIUM_FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-dev-shm-usage",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    f"--window-size={WINDOW[0]},{WINDOW[1]}",
)
PAGE_S = 120.0  # the longest wait for the page to show what the server sent, s
#: The tour's env options: 0.01 rad steps (default 0.05), an episode long enough (about
#: 150 steps) to be paused mid-way by a page that runs seconds behind on a loaded machine.
SLOW = {"max_step": 0.01}


def chromium_paths() -> tuple[str, str] | None:
    """Chromium and its driver, or None where either is not installed."""
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    return (browser, driver) if browser and driver else None


def free_port() -> int:
    """A port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@contextmanager
def served(make_source: Callable[[], Any]) -> Iterator[Any]:
    """A ``ViewerApp`` of the source ``make_source()`` gives, on a free loopback port,
    stopped (server and loop) on exit; the app's ``url`` is where to open it. The
    source is made, run and closed in the loop's own thread: an EGL context (the env's
    and the image panel's renderers) works in the thread that made it only."""
    import viser

    from pkm_gym.viewer.app import ViewerApp

    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    stop, ready = threading.Event(), threading.Event()
    made: list[Any] = []

    def loop() -> None:
        try:
            made.append(ViewerApp(server, make_source()))
        finally:
            ready.set()
        try:
            made[0].run(stop)
        finally:
            made[0].source.close()

    thread = threading.Thread(target=loop, daemon=True)
    thread.start()
    ready.wait()
    try:
        if not made:
            raise RuntimeError("the viewer's source could not be made (see the thread's error)")
        app = made[0]
        app.url = f"http://127.0.0.1:{server.get_port()}/"
        yield app
    finally:
        stop.set()
        thread.join(timeout=30)
        server.stop()


class Page:
    """The viewer's page in a headless Chromium of its own; ``close`` ends it."""

    def __init__(self, url: str) -> None:
        from selenium import webdriver
        from selenium.webdriver.chrome.options import Options
        from selenium.webdriver.chrome.service import Service

        paths = chromium_paths()
        if paths is None:
            raise RuntimeError("needs Debian's chromium and chromium-driver (apt-get install)")
        options = Options()
        options.binary_location = paths[0]
        for flag in CHROMIUM_FLAGS:
            options.add_argument(flag)
        self.driver = webdriver.Chrome(options=options, service=Service(paths[1]))
        self.driver.get(url)

    def _xpath(self, path: str) -> Any:
        from selenium.webdriver.common.by import By

        return self.driver.find_element(By.XPATH, path)

    def wait(self, what: str, condition: Callable[[], Any], timeout: float = PAGE_S) -> Any:
        """``condition()`` once it is truthy (errors while the page builds count as
        not yet); TimeoutError naming ``what`` after ``timeout`` s."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                value = condition()
            except Exception:  # noqa: BLE001  (an element not there yet)
                value = None
            if value:
                return value
            time.sleep(0.2)
        raise TimeoutError(f"the page did not show {what} within {timeout:g} s")

    def status(self) -> str:
        """The status lines: label, then iteration, phase and RMS error."""
        return self._xpath("//p[contains(., 'iteration ')]").text

    def iteration(self) -> int:
        match = re.search(r"iteration (\d+)", self.status())
        if match is None:
            raise ValueError(f"no iteration in the status {self.status()!r}")
        return int(match[1])

    def showing(self, iteration: int) -> bool:
        """Whether the page shows ``iteration``, waiting for it."""
        return self.wait(f"iteration {iteration}", lambda: self.iteration() == iteration)

    def click(self, label: str) -> None:
        self._xpath(f"//button[normalize-space()='{label}']").click()

    def tab(self, name: str) -> None:
        self._xpath(f"//*[@role='tab' and normalize-space()='{name}']").click()

    def type_into(self, label: str, text: str) -> None:
        """Replace the text of the input labelled ``label``."""
        from selenium.webdriver.common.keys import Keys

        field = self._xpath(f"//*[normalize-space(text())='{label}']/following::input[1]")
        field.send_keys(Keys.CONTROL, "a")
        field.send_keys(text)

    def camera_image(self) -> str:
        """The task camera image's source (a new one for each frame sent)."""
        return self.driver.execute_script(
            "const i = [...document.images].find(i => i.naturalWidth === 640);"
            "return i ? i.src : null;"
        )

    def close_notifications(self) -> None:
        """Close the notices (the software WebGL one) so that the screenshot shows the scene."""
        from selenium.webdriver.common.by import By

        for button in self.driver.find_elements(
            By.CSS_SELECTOR, ".mantine-Notification-root button"
        ):
            button.click()

    def screenshot(self) -> np.ndarray:
        """The window as RGB uint8 (H, W, 3)."""
        png = np.frombuffer(self.driver.get_screenshot_as_png(), np.uint8)
        return cv2.cvtColor(cv2.imdecode(png, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)

    def close(self) -> None:
        self.driver.quit()


@dataclass(frozen=True)
class Tour:
    """What the tour saw: the server's iteration when paused and a second after the page
    showed it (the same when paused), the page's after one step, whether the camera
    image changed while playing, the status and the session's (controller, seed,
    iteration) after the controller and seed were changed, and the screenshot taken
    after the step."""

    paused: int
    still: int
    stepped: int
    image_changed: bool
    changed_status: str
    changed: tuple[str, int, int]
    screenshot: np.ndarray


def tour(app: Any, page: Page, iterations: int, controller: str, seed: int) -> Tour:
    """Play until the page shows ``iterations``, pause, step once, then type
    ``controller`` and ``seed`` into the Task tab and apply them."""
    page.wait("the first state", page.status)
    first_image = page.wait("the camera image", page.camera_image)
    app.speed = 2.0  # steps/s: slow enough to pause mid-episode
    page.click("Play")
    page.wait(f"iteration {iterations}", lambda: page.iteration() >= iterations)
    page.click("Pause")
    page.wait("the pause", lambda: not app.playing)
    if app.source.done:
        raise RuntimeError("the episode ended before the page paused it: a longer one, please")
    paused = app.state.iteration
    page.showing(paused)
    time.sleep(1.0)
    still = app.state.iteration
    image_changed = page.wait("a new image", lambda: page.camera_image() != first_image)
    page.click("Step")
    page.showing(paused + 1)
    stepped = page.iteration()
    page.close_notifications()
    time.sleep(1.0)  # the 3D view's next frames
    shot = page.screenshot()
    page.tab("Task")
    page.type_into("controller", controller)
    page.type_into("seed", str(seed))
    page.wait(
        "the typed values", lambda: (app.controller.value, app.seed.value) == (controller, seed)
    )
    page.click("Apply")
    label = f"/ {controller} / seed {seed}"
    status = page.wait(label, lambda: label in page.status() and page.status())
    choice = app.source.choice
    return Tour(
        paused,
        still,
        stepped,
        bool(image_changed),
        status,
        (choice.controller, choice.seed, app.state.iteration),
        shot,
    )


def update_rate(app: Any, seconds: float) -> tuple[float, float]:
    """States pushed per second while ``app`` plays as fast as it can for ``seconds``
    (restarting the episode when it ends), and the CPU time this process spent per state
    pushed, ms (all its threads: the loop, the renderer's, the server's). On a loaded
    machine the rate is what the process got; 1000 / CPU ms is what its own work allows
    one core."""

    def play_on() -> None:
        if app.source.done:
            app.source.reset()
        app.playing = True

    app.speed = float("inf")
    start, cpu, updates = time.perf_counter(), time.process_time(), app.updates
    while time.perf_counter() < start + seconds:
        app.do(play_on)
        time.sleep(0.05)
    elapsed, pushed = time.perf_counter() - start, app.updates - updates
    cpu_ms = 1000.0 * (time.process_time() - cpu) / max(pushed, 1)
    app.do(partial(setattr, app, "playing", False))
    return pushed / elapsed, cpu_ms


def main(argv: list[str] | None = None) -> int:
    """Measure the update rate (states pushed a second, with the page open in headless
    Chromium and without a page) for model and image features at 640x480, and write the
    screenshot of the tour."""
    import os

    from pkm_gym.viewer.session import Choice, EpisodeSession

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--screenshot", type=Path, default=None, help="PNG to write")
    parser.add_argument(
        "--seconds", type=float, default=20.0, help="each rate's run, s (0: no rates)"
    )
    args = parser.parse_args(argv)
    print(f"{os.cpu_count()} CPU cores, load average {os.getloadavg()[0]:.2f} at the start")
    for features in ("model", "image") if args.seconds > 0 else ():
        for with_page in (False, True):
            choice = Choice(env_kwargs={"features": features})
            with served(partial(EpisodeSession, choice)) as app:
                page = Page(app.url) if with_page else None
                try:
                    if page is not None:
                        page.wait("the first state", page.status)
                    load = os.getloadavg()[0]
                    rate, cpu_ms = update_rate(app, args.seconds)
                finally:
                    if page is not None:
                        page.close()
            where = "page open in headless Chromium" if with_page else "no page open"
            print(
                f"{features} features, 640x480, {where}: {rate:.1f} updates/s, "
                f"{cpu_ms:.1f} ms CPU per update (load average {load:.2f})"
            )
    if args.screenshot is not None:
        with served(partial(EpisodeSession, Choice(env_kwargs=SLOW, seed=1))) as app:
            page = Page(app.url)
            try:
                shot = tour(app, page, 12, "broyden", 3).screenshot
            finally:
                page.close()
        cv2.imwrite(str(args.screenshot), cv2.cvtColor(shot, cv2.COLOR_RGB2BGR))
        print(f"wrote {args.screenshot}")
    print(f"load average {os.getloadavg()[0]:.2f} at the end")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
