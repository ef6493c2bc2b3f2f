"""Minari datasets by name, for ``pkm-gym dataset`` (``benchmarks.dataset``) and the
behaviour cloning that reads them (``controllers.offline``): the id form Minari
requires, where a dataset lives (Minari's local root, ``MINARI_DATASETS_PATH``), and
the metadata key under which pkm-gym records what made it. Minari is imported only
when a function needs it (the ``offline`` extra)."""

from __future__ import annotations

from pathlib import Path

#: The metadata key of what ``pkm-gym dataset`` ran: suite, env, kwargs, controller, seeds.
SOURCE_KEY = "pkm_gym"
#: The dataset id of the docs' example, showing the form Minari requires.
EXAMPLE_NAME = "pkm_gym/puma560-eye-to-hand-3j/pkm-v0"


def check_name(name: str) -> None:
    """ValueError unless ``name`` is a Minari dataset id, ``(namespace/)name-vN``."""
    from minari.dataset.minari_dataset import parse_dataset_id

    try:
        parse_dataset_id(name)
    except (ValueError, TypeError):  # TypeError: no -vN (Minari's int(None))
        raise ValueError(
            f"--out {name!r} is not a Minari dataset id: give (namespace/)name-vN, "
            f"e.g. {EXAMPLE_NAME}"
        ) from None


def dataset_folder(name: str) -> Path:
    """The folder of dataset ``name`` under Minari's local root, as
    ``minari.load_dataset`` finds it (``MINARI_DATASETS_PATH``, default
    ``~/.minari/datasets``); its files are in ``data/``."""
    from minari.storage import get_dataset_path

    check_name(name)
    return Path(get_dataset_path(name))


def datasets_root() -> Path:
    """Minari's local root of datasets: ``MINARI_DATASETS_PATH``, default
    ``~/.minari/datasets`` (created if missing, as Minari does)."""
    from minari.storage import get_dataset_path

    return Path(get_dataset_path())


def holds_dataset(folder: Path) -> bool:
    """Whether ``folder`` holds a Minari dataset (``data/metadata.json``)."""
    return (folder / "data" / "metadata.json").is_file()
