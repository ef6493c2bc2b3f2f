"""Optional extras: what each needs, and the one-line error when it is missing."""

from __future__ import annotations

from importlib.util import find_spec

#: The modules of each extra, and how to install it.
EXTRAS = {
    "rl": (("stable_baselines3", "torch", "safetensors"), 'pip install "pkm-gym[rl]"'),
    "ray": (("ray",), 'pip install "pkm-gym[ray]"'),
    "view": (("viser",), 'pip install "pkm-gym[view]"'),
    "rerun": (("rerun",), 'pip install "pkm-gym[rerun]"'),
    "offline": (("minari", "h5py"), 'pip install "pkm-gym[offline]"'),
    "ur": (("rtde_control", "rtde_receive"), 'pip install "pkm-gym[ur]"'),
}


class MissingExtraError(ImportError):
    """An optional extra this needs is not installed (the message says how to)."""


def extra_of(module: str) -> str | None:
    """The extra that provides the top-level ``module``, if one does."""
    top = module.split(".")[0]
    return next((name for name, (modules, _) in EXTRAS.items() if top in modules), None)


def has_extra(name: str) -> bool:
    """Whether every module of extra ``name`` can be imported."""
    return all(find_spec(module) is not None for module in EXTRAS[name][0])


def require_extra(name: str, what: str) -> None:
    """MissingExtraError naming ``what`` needs extra ``name`` and its install command."""
    if not has_extra(name):
        raise MissingExtraError(f"{what} needs the {name} extra: {EXTRAS[name][1]}")
