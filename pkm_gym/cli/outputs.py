"""What the ``pkm-gym`` commands that write share: the rule for their output files and
folders, the counts in what they print, and a quicker exit."""

from __future__ import annotations

from pathlib import Path


def claim_output(path: Path, option: str, force: bool, folder: bool, run: bool = False) -> None:
    """The rule of every command that writes: ``path`` (given as ``option``) is a new
    file or folder, an empty folder, or, with ``force``, one that holds something; its
    missing folders are then created (``folder``: ``path`` is a folder). ValueError in
    one wording otherwise, before anything is written; ``run``: a bench folder holding
    a run, which ``--resume`` finishes."""
    if not force and path.is_file():
        raise ValueError(f"{option} {path} exists: give a new file, or --force to replace it")
    if not force and path.is_dir() and any(path.iterdir()):
        resume = f"--resume {path} to finish its run, " if run else ""
        raise ValueError(
            f"{option} {path} is not empty: give a new or empty folder, {resume}"
            "or --force to write over it"
        )
    (path if folder else path.parent).mkdir(parents=True, exist_ok=True)


def count(number: int, noun: str) -> str:
    """``"1 episode"``, ``"2 episodes"``: ``number`` and ``noun``, plural unless one."""
    return f"{number} {noun}" if number == 1 else f"{number} {noun}s"


def skip_exit_collection() -> None:
    """Freeze what is alive when the interpreter exits (``gc.freeze``), so that its last
    collections skip it: half a second of a bench run's exit on a loaded 2-core machine."""
    import atexit
    import gc

    atexit.unregister(gc.freeze)
    atexit.register(gc.freeze)
